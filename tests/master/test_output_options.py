"""What a run records: every k-th communication point (``--output-interval``), variables by pattern
(``--record 'component.prefix_*'``), columns left out (``--leave-out``). The probe FMUs have Real,
Integer and Boolean variables."""

from __future__ import annotations

import csv
import json

import pytest

from master import simulate
from master.cli import EXIT_BAD_INPUT, EXIT_OK


def test_an_output_interval_records_every_kth_row_of_the_full_run(probe_system, tmp_path):
    """The rows of ``--output-interval 0.005`` are rows 0, 5, 10, ... of the run at every step, byte for byte;
    the run still takes every step."""
    full = simulate(probe_system, stop_time=2.0, out_dir=tmp_path / "full")
    sparse = simulate(probe_system, stop_time=2.0, out_dir=tmp_path / "sparse", output_interval=0.005)
    full_lines = (tmp_path / "full" / "results.csv").read_text().splitlines()
    sparse_lines = (tmp_path / "sparse" / "results.csv").read_text().splitlines()
    assert sparse_lines[0] == full_lines[0]
    assert sparse_lines[1:] == full_lines[1::5] and len(sparse_lines) == 1 + 401
    assert sparse.summary["steps"] == full.summary["steps"] == 2000
    assert sparse.summary["end_time_s"] == 2.0 and sparse.summary["recorded_rows"] == 401
    assert sparse.summary["output_interval_s"] == 0.005 and full.summary["output_interval_s"] == 0.001
    assert list(sparse.column("source.count")) == list(range(0, 2001, 5))  # counted every step


def test_an_output_interval_that_does_not_end_on_the_stop_time_records_the_points_on_its_grid(
    probe_system,
):
    result = simulate(probe_system, stop_time=1.0, output_interval=0.3)
    assert list(result.column("source.count")) == [0, 300, 600, 900]
    assert result.summary["steps"] == 1000


@pytest.mark.parametrize(
    ("interval", "expected"),
    [("0.0015", "not a whole multiple of the step size 0.001 s"), ("0", "positive"), ("nan", "positive")],
)
def test_an_output_interval_that_is_no_whole_multiple_of_the_step_is_refused(
    probe_system, run_cli, tmp_path, interval, expected
):
    out = tmp_path / "out"
    process = run_cli(
        "simulate", probe_system, "--stop-time", "1", f"--output-interval={interval}", "--out", out
    )
    assert process.returncode == EXIT_BAD_INPUT, process.stderr
    assert f"{probe_system}: --output-interval" in process.stderr and expected in process.stderr
    assert not out.exists()


def test_record_patterns_take_every_variable_they_match_in_the_fmus_order(probe_system, run_cli, tmp_path):
    out = tmp_path / "out"
    process = run_cli(
        "simulate", probe_system, "--stop-time", "0.01", "--out", out,
        "--record", "sink.last_*", "--record", "source.s*", "--record", "sink.last_value",
    )  # fmt: skip
    assert process.returncode == EXIT_OK, process.stderr
    header = (out / "results.csv").read_text().splitlines()[0]
    assert header == (
        '"time","sink.last_value","sink.last_number","sink.last_switch","source.signal","source.stage"'
    )
    assert json.loads((out / "summary.json").read_text())["recorded_columns"] == 5


def test_a_record_pattern_that_matches_nothing_is_refused(probe_system, run_cli, tmp_path):
    process = run_cli(
        "simulate", probe_system, "--stop-time", "1", "--record", "source.pressure_*", "--out", tmp_path / "o"
    )
    assert process.returncode == EXIT_BAD_INPUT
    expected = "--record source.pressure_*: the pattern matches no Real, Integer or Boolean variable"
    assert expected in process.stderr


def test_leave_out_takes_the_named_and_the_matched_columns_out_of_every_output(
    probe_system, run_cli, tmp_path
):
    """A name leaves out its column, a pattern every column it matches (a column named twice goes once); the
    columns kept are those of the run that records every output, value for value."""
    simulate(probe_system, stop_time=0.01, out_dir=tmp_path / "full")
    process = run_cli(
        "simulate", probe_system, "--stop-time", "0.01", "--out", tmp_path / "out",
        "--leave-out", "source.s*", "--leave-out", "sink.last_value", "--leave-out", "source.signal",
    )  # fmt: skip
    assert process.returncode == EXIT_OK, process.stderr
    full = list(csv.reader((tmp_path / "full" / "results.csv").read_text().splitlines()))
    kept = list(csv.reader((tmp_path / "out" / "results.csv").read_text().splitlines()))
    left_out = {"source.signal", "source.stage", "sink.last_value"}
    assert left_out <= set(full[0])  # the probe FMUs' outputs: source.s* is signal and stage
    indices = [index for index, label in enumerate(full[0]) if label not in left_out]
    assert kept == [[row[index] for index in indices] for row in full] and len(kept) == 12
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["recorded_columns"] == len(indices) - 1


def test_leave_out_takes_columns_out_of_what_record_chose(probe_system):
    result = simulate(
        probe_system, stop_time=0.01, record=("sink.last_*", "source.signal"), leave_out=("sink.last_switch",)
    )
    assert [column.label for column in result.columns] == [
        "sink.last_value",
        "sink.last_number",
        "source.signal",
    ]


@pytest.mark.parametrize(
    ("arguments", "name"),
    [
        (["--leave-out", "source.pressure_*"], "source.pressure_*"),  # a pattern that matches nothing
        (["--leave-out", "source.signl"], "source.signl"),  # a misspelt name
        (["--record", "sink.*", "--leave-out", "source.signal"], "source.signal"),  # a column not recorded
    ],
)
def test_a_leave_out_name_that_matches_no_recorded_column_is_refused(
    probe_system, run_cli, tmp_path, arguments, name
):
    out = tmp_path / "o"
    process = run_cli("simulate", probe_system, "--stop-time", "1", *arguments, "--out", out)
    assert process.returncode == EXIT_BAD_INPUT
    assert f"{probe_system}: --leave-out {name}: matches no recorded column" in process.stderr
    assert not (out / "results.csv").exists()

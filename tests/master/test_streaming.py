"""Results streamed to disk while the run goes on: the same bytes, a readable folder after a kill, one writer.

The runs use the probe FMUs (Real, Integer and Boolean outputs) and the oscillator example; a killed run is
a ``python -m master simulate`` process sent SIGKILL once its results.csv holds rows (no timing is assumed:
the test waits for the rows, then kills).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from master import MasterError, simulate
from master.cli import EXIT_BAD_INPUT
from master.observer import BLOCK_BYTES, Recorder, read_results, wait_until_no_writer

from .conftest import ROOT, WAIT_S, wait_for_rows

STEP = 1e-3  # [s]


def cross_check_csv(labels: list[str], values: np.ndarray, integer_columns: set[int]) -> str:
    """The FMI cross-check CSV of rows in memory, written independently of the master's writer."""
    lines = [",".join(f'"{name}"' for name in ["time", *labels])]
    for row in values.tolist():
        lines.append(",".join(repr(int(v)) if i in integer_columns else repr(v) for i, v in enumerate(row)))
    return "\n".join(lines) + "\n"


def test_streamed_results_are_the_rows_in_memory_byte_for_byte(probe_system, tmp_path):
    """A run with an output folder writes exactly the CSV of the same run kept in memory, and reads it back
    bit for bit; Integer and Boolean columns are written as integers."""
    in_memory = simulate(probe_system, stop_time=3.0, coupling="jacobi")
    streamed = simulate(probe_system, stop_time=3.0, coupling="jacobi", out_dir=tmp_path / "out")
    assert in_memory.status == streamed.status == "completed"
    assert streamed.rows_in_memory is None  # nothing was kept: the rows were streamed
    labels = [c.label for c in in_memory.columns]
    integer_columns = {i + 1 for i, c in enumerate(in_memory.columns) if c.type_name != "Real"}
    assert len(integer_columns) >= 2  # the probes have Integer and Boolean outputs
    expected = cross_check_csv(labels, in_memory.values, integer_columns)
    assert (tmp_path / "out" / "results.csv").read_text() == expected
    assert in_memory.values.shape == (3001, len(labels) + 1)
    assert np.array_equal(streamed.values, in_memory.values)  # read back from the file, bit for bit
    assert np.array_equal(streamed.column("source.count"), np.arange(3001))
    assert streamed.summary["steps"] == 3000 and streamed.summary["status"] == "completed"


def test_a_few_columns_read_back_are_those_of_the_whole_file(probe_system, tmp_path):
    """read_columns (and read_results with labels) reads only the columns named, in their order, bit for bit
    the whole file's; a label not recorded is left out, and the row count needs no other column."""
    streamed = simulate(probe_system, stop_time=0.5, coupling="jacobi", out_dir=tmp_path / "out")
    whole = read_results(tmp_path / "out" / "results.csv")
    picked = read_results(tmp_path / "out" / "results.csv", ["source.count", "time", "sink.last_value"])
    assert picked.labels == ["source.count", "time", "sink.last_value"] and picked.values.shape == (501, 3)
    for index, label in enumerate(picked.labels):
        assert np.array_equal(picked.values[:, index], whole.values[:, whole.labels.index(label)])
    with pytest.raises(MasterError, match=r"has no column source\.nothing"):
        read_results(tmp_path / "out" / "results.csv", ["time", "source.nothing"])
    streamed.read_columns(["time", "source.signal", "source.nothing"])
    assert sorted(streamed.columns_read) == ["source.signal", "time"] and streamed.row_count == 501
    assert streamed.rows_in_memory is None  # nothing else was read
    signal = whole.values[:, whole.labels.index("source.signal")]
    assert np.array_equal(streamed.column("source.signal"), signal)
    assert np.array_equal(streamed.column("source.count"), np.arange(501))  # not read yet: the whole file
    with pytest.raises(KeyError):
        streamed.column("source.nothing")


def test_the_block_in_memory_does_not_grow_with_the_run(probe_system, tmp_path):
    """With a stream, a recorder keeps one block of at most BLOCK_BYTES, whatever the number of steps."""
    columns = simulate(probe_system, stop_time=0.01).columns

    class Unused:  # a stream is only called when rows are handed over, which this test never does
        pass

    for steps in (10, 10**6, 10**9):
        recorder = Recorder(columns, steps + 1, Unused())  # type: ignore[arg-type]
        assert recorder.data.nbytes <= BLOCK_BYTES
        assert recorder.data.shape[1] == len(columns) + 1
    assert Recorder(columns, 1001).data.shape == (1001, len(columns) + 1)  # in memory: every row


def test_a_reader_ignores_a_torn_last_line(tmp_path):
    path = tmp_path / "results.csv"
    path.write_text('"time","a.x","a.n"\n0.0,1.5,3\n0.001,2.5,4\n0.002,3.')
    read = read_results(path)
    assert read.labels == ["time", "a.x", "a.n"] and read.torn_line_ignored
    assert np.array_equal(read.values, [[0.0, 1.5, 3.0], [0.001, 2.5, 4.0]])
    path.write_text('"time","a.x"\n')
    read = read_results(path)
    assert read.values.shape == (0, 2) and not read.torn_line_ignored
    path.write_text('"time","a.x"\n0.0,1')
    read = read_results(path)
    assert read.values.shape == (0, 2) and read.torn_line_ignored
    for text, problem in (("", "is empty"), ('"time","a', "has no complete header line")):
        path.write_text(text)
        with pytest.raises(MasterError, match=problem):
            read_results(path)


def start_master(*arguments: object) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "master", "simulate", *map(str, arguments)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_a_run_killed_by_sigkill_leaves_its_rows_and_a_summary_that_it_did_not_finish(example_fmus, tmp_path):
    """SIGKILL cannot be caught: what is on disk is what the writer process had been handed.

    The folder holds the rows up to shortly before the kill, every one whole and equal to the same run's
    rows computed in memory, and summary.json still says ``running`` (a run that ended would say
    completed, failed or interrupted).
    """
    out = tmp_path / "killed"
    master = start_master(example_fmus["ssp"], "--stop-time", 1000, "--out", out)
    try:
        wait_for_rows(master, out / "results.csv", 2000)
        os.kill(master.pid, signal.SIGKILL)
        master.communicate(timeout=WAIT_S)
    finally:
        if master.poll() is None:
            master.kill()
    assert master.returncode == -signal.SIGKILL
    wait_until_no_writer(out / "results.csv")
    read = read_results(out / "results.csv")
    rows = len(read.values)
    assert rows > 2000
    assert np.array_equal(read.values[:, 0], np.arange(rows) * STEP)  # t_k = k h, no row missing or torn
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "running"
    assert summary["stop_time_s"] == 1000.0 and 0 <= summary["steps"] <= rows - 1
    reference = simulate(example_fmus["ssp"], stop_time=(rows - 1) * STEP)
    assert np.array_equal(read.values, reference.values)
    assert read.labels == ["time", *(c.label for c in reference.columns)]
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]


def test_a_second_run_into_the_folder_of_a_running_one_is_refused(example_fmus, tmp_path):
    out = tmp_path / "shared"
    first = start_master(example_fmus["ssp"], "--stop-time", 1000, "--out", out)
    try:
        wait_for_rows(first, out / "results.csv", 10)
        command = [sys.executable, "-m", "master", "simulate", example_fmus["ssp"], "--stop-time", "1"]
        second = subprocess.run(
            [*map(str, command), "--out", str(out)],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=WAIT_S,
        )
        assert second.returncode == EXIT_BAD_INPUT, second.stderr
        assert str(out / "results.csv") in second.stderr
        assert "another run is writing into this file" in second.stderr
        assert first.poll() is None  # the first run goes on
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=WAIT_S)
    finally:
        if first.poll() is None:
            first.kill()
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"

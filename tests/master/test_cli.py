"""The command line as a user runs it: outputs, options, bad input and interruptions.

Every case runs ``python -m master simulate`` in a subprocess and checks the exit code, the message (which
must name the file, the component and the variable), and the files written.
"""

from __future__ import annotations

import csv
import hashlib
import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from master.cli import EXIT_BAD_INPUT, EXIT_BROKEN_PIPE, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK

from .conftest import PROBE_CONNECTIONS, ROOT, rewrite_model_description, wait_for_rows, with_type_definitions


def read_results(folder):
    with open(folder / "results.csv", newline="") as stream:
        rows = list(csv.reader(stream))
    return rows[0], np.array(rows[1:], dtype=float)


def test_simulate_writes_results_and_summary(example_fmus, run_cli, tmp_path):
    out = tmp_path / "out"
    process = run_cli("simulate", example_fmus["ssp"], "--stop-time", "1", "--out", out, "--plot")
    assert process.returncode == EXIT_OK, process.stderr
    header, values = read_results(out)
    assert header == ["time", "controller.force", "plant.position", "plant.velocity"]
    assert values.shape == (1001, 4)
    assert (out / "results.csv").read_text().startswith('"time","controller.force"')
    summary = json.loads((out / "summary.json").read_text())
    for key in ("stop_time_s", "steps", "wall_time_s", "realtime_factor"):
        assert key in summary
    assert summary["steps"] == 1000 and summary["stop_time_s"] == 1.0 and summary["status"] == "completed"
    assert summary["realtime_factor"] > 0
    assert sorted(p.name for p in out.glob("*.png")) == ["controller.png", "plant.png"]
    assert "real-time factor" in process.stdout


def test_reruns_are_bit_identical(example_fmus, run_cli, tmp_path):
    digests = []
    for run in range(2):
        out = tmp_path / f"run{run}"
        assert (
            run_cli("simulate", example_fmus["ssp"], "--stop-time", "2", "--out", out).returncode == EXIT_OK
        )
        digests.append(hashlib.sha256((out / "results.csv").read_bytes()).hexdigest())
    assert digests[0] == digests[1]


def test_set_record_and_bare_ssd_with_fmus_beside_it(example_fmus, write_system, run_cli, tmp_path):
    system = write_system(
        {"controller": example_fmus["controller"], "plant": example_fmus["plant"]},
        [
            ("plant.position", "controller.position"),
            ("plant.velocity", "controller.velocity"),
            ("controller.force", "plant.force"),
        ],
    )
    out = tmp_path / "out"
    process = run_cli(
        "simulate",
        system,
        "--stop-time",
        "20",
        "--out",
        out,
        "--set",
        "controller.gain_p=100",
        "--set",
        "controller.position_reference=0.03",
        "--record",
        "plant.position",
        "--record",
        "controller.gain_p",
    )
    assert process.returncode == EXIT_OK, process.stderr
    header, values = read_results(out)
    assert header == ["time", "plant.position", "controller.gain_p"]
    assert np.all(values[:, 2] == 100.0)
    # static balance k x = kp (r - x): x = 100 * 0.03 / (100 + 100)
    assert values[-1, 1] == pytest.approx(0.015, abs=1e-6)


def test_replacing_a_component_with_fmu(example_fmus, probe_fmus, run_cli, tmp_path):
    """--fmu swaps in another FMU; its variables must then match the connections, or the error says which."""
    out = tmp_path / "out"
    process = run_cli(
        "simulate",
        example_fmus["ssp"],
        "--stop-time",
        "0.1",
        "--out",
        out,
        "--fmu",
        f"plant={probe_fmus['sink']}",
    )
    assert process.returncode == EXIT_BAD_INPUT
    assert "plant.position" in process.stderr and "no such variable" in process.stderr
    process = run_cli(
        "simulate",
        example_fmus["ssp"],
        "--stop-time",
        "0.1",
        "--out",
        out,
        "--fmu",
        f"plant={example_fmus['plant']}",
        "--set",
        "plant.stiffness=400",
    )
    assert process.returncode == EXIT_OK, process.stderr


def test_integer_and_boolean_connections(probe_fmus, write_system, run_cli, tmp_path):
    system = write_system({"source": probe_fmus["source"], "sink": probe_fmus["sink"]}, PROBE_CONNECTIONS)
    out = tmp_path / "out"
    assert run_cli("simulate", system, "--stop-time", "0.01", "--out", out).returncode == EXIT_OK
    header, values = read_results(out)
    column = {name: values[:, i] for i, name in enumerate(header)}
    # Gauss-Seidel in SSD order (source, sink): the sink sees the source's outputs of the same step.
    np.testing.assert_array_equal(column["sink.last_number"], np.arange(11))
    np.testing.assert_array_equal(column["sink.last_switch"], np.arange(11) % 2)
    assert "1,1" in (out / "results.csv").read_text().splitlines()[2]  # integers written as integers


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_integer_and_boolean_inputs_that_hold_for_several_steps(
    probe_fmus, write_system, run_cli, tmp_path, coupling
):
    """The master skips setting Integer and Boolean inputs while they keep their values: every change must
    still arrive, in the step it is due."""
    connections = [("source.stage", "sink.number"), ("source.held", "sink.switch")]
    system = write_system({"source": probe_fmus["source"], "sink": probe_fmus["sink"]}, connections)
    out = tmp_path / "out"
    arguments = ["simulate", system, "--stop-time", "0.03", "--coupling", coupling, "--out", out]
    assert run_cli(*arguments).returncode == EXIT_OK
    header, values = read_results(out)
    column = {name: values[:, i] for i, name in enumerate(header)}
    count = np.arange(31)
    seen = count if coupling == "gauss-seidel" else np.maximum(count - 1, 0)  # Jacobi: one step behind
    np.testing.assert_array_equal(column["source.stage"], count // 4)
    np.testing.assert_array_equal(column["sink.last_number"], seen // 4)
    np.testing.assert_array_equal(column["sink.last_switch"], (seen // 3) % 2)


@pytest.mark.parametrize(
    ("arguments", "expected"),
    [
        (["missing.ssp"], ["missing.ssp", "does not exist"]),
        (["{ssp}", "--step-size", "0"], ["step size must be positive"]),
        (["{ssp}", "--step-size=-1e-3"], ["step size must be positive"]),
        (["{ssp}", "--stop-time", "nan"], ["stop time"]),
        (["{ssp}", "--set", "plant.nonexistent=1"], ["plant.nonexistent", "no such variable", ".fmu"]),
        (["{ssp}", "--set", "plant.stifness=1"], ["plant.stifness", "did you mean stiffness?"]),
        (["{ssp}", "--set", "nothing.mass=1"], ["no component named 'nothing'"]),
        (["{ssp}", "--set", "plant.mass=heavy"], ["plant.mass", "'heavy' is not a real number"]),
        (["{ssp}", "--set", "plant.position=1"], ["plant.position", "cannot be set"]),
        (["{ssp}", "--record", "plant.speed"], ["plant.speed", "no such variable"]),
        (["{ssp}", "--fmu", "plant=missing.fmu"], ["missing.fmu", "plant", "does not exist"]),
        (["{ssp}", "--order", "plant"], ["--order must name every component"]),
    ],
)
def test_bad_command_line_input(example_fmus, run_cli, tmp_path, arguments, expected):
    arguments = [a.replace("{ssp}", str(example_fmus["ssp"])) for a in arguments]
    process = (
        run_cli("simulate", *arguments, "--stop-time", "0.1", "--out", tmp_path / "out")
        if "--stop-time" not in arguments
        else run_cli("simulate", *arguments, "--out", tmp_path / "out")
    )
    assert process.returncode == EXIT_BAD_INPUT, process.stderr
    assert process.stderr.startswith("error: ")
    for text in expected:
        assert text in process.stderr
    assert "Traceback" not in process.stderr


@pytest.mark.parametrize(
    ("connections", "expected"),
    [
        (
            [("source.signal", "nowhere.value")],
            ["system.ssd", "nowhere.value", "no component named 'nowhere'"],
        ),
        ([("source.signal", "sink.missing")], ["system.ssd", "sink.missing", "no such variable"]),
        (
            [("source.signal", "sink.switch")],
            ["system.ssd", "sink.switch", "type mismatch, Real output to Boolean"],
        ),
        ([("source.flag", "sink.number")], ["sink.number", "type mismatch, Boolean output to Integer"]),
        ([("sink.value", "source.feedback")], ["sink.value", "must be an output, but it is a input"]),
        ([("source.signal", "sink.last_value")], ["sink.last_value", "must be an input, but it is a output"]),
        ([("source.signal", "sink.value"), ("source.echo", "sink.value")], ["sink.value", "fed by two"]),
    ],
)
def test_bad_connections(probe_fmus, write_system, run_cli, tmp_path, connections, expected):
    system = write_system({"source": probe_fmus["source"], "sink": probe_fmus["sink"]}, connections)
    process = run_cli("simulate", system, "--stop-time", "0.1", "--out", tmp_path / "out")
    assert process.returncode == EXIT_BAD_INPUT, process.stderr
    for text in expected:
        assert text in process.stderr
    assert "Traceback" not in process.stderr


def test_unconnected_input_is_a_warning(probe_fmus, write_system, run_cli, tmp_path):
    system = write_system({"source": probe_fmus["source"], "sink": probe_fmus["sink"]}, PROBE_CONNECTIONS[:3])
    process = run_cli("simulate", system, "--stop-time", "0.01", "--out", tmp_path / "out")
    assert process.returncode == EXIT_OK
    assert "warning:" in process.stderr and "source.feedback: input is not connected" in process.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert any("source.feedback" in w for w in summary["warnings"])


def test_bad_system_files(example_fmus, run_cli, tmp_path):
    not_zip = tmp_path / "broken.ssp"
    not_zip.write_text("this is not a zip archive")
    process = run_cli("simulate", not_zip, "--stop-time", "1", "--out", tmp_path / "out")
    assert (
        process.returncode == EXIT_BAD_INPUT
        and "broken.ssp" in process.stderr
        and "not a readable" in process.stderr
    )
    malformed = tmp_path / "malformed.ssd"
    malformed.write_text("<ssd:SystemStructureDescription")
    process = run_cli("simulate", malformed, "--stop-time", "1", "--out", tmp_path / "out")
    assert (
        process.returncode == EXIT_BAD_INPUT and "malformed.ssd" in process.stderr and "XML" in process.stderr
    )
    wrong_schema = tmp_path / "wrong.ssd"
    wrong_schema.write_text(
        '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/'
        'SystemStructureDescription" version="1.0" name="x"><ssd:Nonsense/>'
        "</ssd:SystemStructureDescription>"
    )
    process = run_cli("simulate", wrong_schema, "--stop-time", "1", "--out", tmp_path / "out")
    assert (
        process.returncode == EXIT_BAD_INPUT
        and "SSP 1.0 schema" in process.stderr
        and "line 1" in process.stderr
    )
    not_fmu = tmp_path / "fake.fmu"
    not_fmu.write_bytes(b"not an fmu")
    process = run_cli(
        "simulate",
        example_fmus["ssp"],
        "--stop-time",
        "1",
        "--out",
        tmp_path / "out",
        "--fmu",
        f"plant={not_fmu}",
    )
    assert process.returncode == EXIT_BAD_INPUT
    assert "fake.fmu" in process.stderr and "plant" in process.stderr and "not a zip" in process.stderr


@pytest.mark.parametrize(("mode", "status_name"), [(1, "fmi2Discard"), (2, "fmi2Fatal")])
def test_fmu_failing_mid_run_keeps_the_results_so_far(
    probe_fmus, write_system, run_cli, tmp_path, mode, status_name
):
    system = write_system(
        {"source": probe_fmus["source"], "sink": probe_fmus["sink"]},
        PROBE_CONNECTIONS,
        parameters={"source": {"fail_at_time": 0.25, "fail_mode": mode}},
    )
    out = tmp_path / "out"
    process = run_cli("simulate", system, "--stop-time", "1", "--out", out)
    assert process.returncode == EXIT_FAILED, process.stderr
    assert "source" in process.stderr and status_name in process.stderr and "t = 0.25" in process.stderr
    if mode == 1:
        assert "probe refuses the step at t = 0.25" in process.stderr  # the FMU's own log message is quoted
    _, values = read_results(out)
    assert values[-1, 0] == pytest.approx(0.25) and len(values) == 251
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["failed_at_time_s"] == pytest.approx(0.25)
    assert summary["error"]["component"] == "source" and summary["steps"] == 250
    assert not list(out.glob(".*tmp"))


@pytest.mark.parametrize("signal_number", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_writes_partial_results(example_fmus, tmp_path, signal_number):
    out = tmp_path / "out"
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "master",
            "simulate",
            str(example_fmus["ssp"]),
            "--stop-time",
            "100000",
            "--realtime",
            "--out",
            str(out),
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    first_line = process.stderr.readline()  # printed before the first step (real-time paced: it will not end)
    assert first_line.startswith("simulating "), first_line
    # Wait for rows on disk, not for a wall time: on a loaded machine 0.5 s once held a single step.
    wait_for_rows(process, out / "results.csv", 20)
    process.send_signal(signal_number)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == EXIT_INTERRUPTED, stderr
    header, values = read_results(out)
    assert header[0] == "time" and len(values) > 10
    np.testing.assert_allclose(np.diff(values[:, 0]), 1e-3, rtol=1e-9)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == len(values) - 1


def test_realtime_paces_to_the_wall_clock(example_fmus, run_cli, tmp_path):
    started = time.perf_counter()
    process = run_cli("simulate", example_fmus["ssp"], "--stop-time", "1.5", "--realtime", "--out", tmp_path)
    assert process.returncode == EXIT_OK
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["wall_time_s"] >= 1.5  # it cannot finish before the simulated time has passed
    assert time.perf_counter() - started >= 1.5
    assert summary["realtime_overruns"] >= 0 and "real-time overruns" in process.stdout


def test_a_reader_that_goes_away_ends_the_master_quietly_with_141():
    """`python -m master list | head -1`: no traceback, exit code 128 + SIGPIPE as a shell reports it."""
    process = subprocess.Popen(
        [sys.executable, "-m", "master", "list"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    process.stdout.close()  # before the master prints its first line (its start takes far longer)
    _, error = process.communicate(timeout=120)
    assert process.returncode == EXIT_BROKEN_PIPE, error
    assert b"Traceback" not in error


@pytest.mark.parametrize(
    ("command", "defaults"),
    [
        ("simulate", ("the SSD's stop time", "0.001 s", "gauss-seidel")),
        ("run", ("the scenario's", "the scenario's", "the scenario's")),
    ],
)
def test_help_names_each_option_default_once(command, defaults):
    process = subprocess.run(
        [sys.executable, "-m", "master", command, "--help"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        env={"COLUMNS": "400", "PATH": "/usr/bin:/bin"},
    )
    entries: dict[str, str] = {}  # option -> its whole help text (argparse wraps it onto further lines)
    option = None
    for line in process.stdout.splitlines():
        if line.startswith("  -"):
            option = line.split()[0].rstrip(",")
            entries[option] = line
        elif option is not None and line.startswith("     "):
            entries[option] += " " + line.strip()
        else:
            option = None
    for option, default in zip(("--stop-time", "--step-size", "--coupling"), defaults, strict=True):
        text = " ".join(entries[option].split())
        assert text.count("default") == 1 and f"default: {default}" in text, text


def with_enumeration(fmu: Path, folder: Path) -> Path:
    """ProbeSource.fmu with its Integer parameter fail_mode declared an FMI 2.0 Enumeration (1 discard,
    2 raise): FMI 2.0 sets an enumeration through fmi2SetInteger, which the FMU's code serves as before."""

    def edit(description: str) -> str:
        description = with_type_definitions(
            description,
            '<SimpleType name="FailMode"><Enumeration><Item name="discard" value="1"/>'
            '<Item name="raise" value="2"/></Enumeration></SimpleType>',
        )
        description, count = re.subn(
            r'(<ScalarVariable name="fail_mode"[^>]*>\s*)<Integer ',
            r'\1<Enumeration declaredType="FailMode" ',
            description,
        )
        assert count == 1
        return description

    return rewrite_model_description(fmu, folder / "EnumerationSource.fmu", edit)


def test_set_of_an_enumeration(probe_fmus, write_system, run_cli, tmp_path):
    """--set gives an FMI 2.0 Enumeration its item's value; a name instead is refused, naming the variable."""
    source = with_enumeration(probe_fmus["source"], tmp_path)
    system = write_system({"source": source, "sink": probe_fmus["sink"]}, PROBE_CONNECTIONS)
    arguments = ("simulate", system, "--stop-time", "0.5", "--set", "source.fail_at_time=0.25")
    process = run_cli(*arguments, "--set", "source.fail_mode=2", "--out", tmp_path / "raise")
    assert process.returncode == EXIT_FAILED and "fmi2Fatal" in process.stderr, process.stderr  # 2: raise
    process = run_cli(*arguments, "--set", "source.fail_mode=1", "--out", tmp_path / "discard")
    assert process.returncode == EXIT_FAILED and "fmi2Discard" in process.stderr, process.stderr
    process = run_cli(*arguments, "--set", "source.fail_mode=raise", "--out", tmp_path / "name")
    assert process.returncode == EXIT_BAD_INPUT, process.stderr
    assert "fail_mode" in process.stderr and "'raise' is not an integer" in process.stderr

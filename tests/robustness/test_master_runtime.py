"""The master during a run: a component that fails, Ctrl-C and SIGTERM, and bit-identical reruns.

The master's half of docs/reliability.md. Every run here is a real ``python -m master simulate`` process (or
the real ``master.simulate`` API) on real pythonfmu FMUs: the oscillator example of build.py, and the test
FMUs of tests/robustness/fmus (MasterFaultProbe fails on request: fmi2Discard, an exception, NaN or infinity,
in a step or in initialisation; MasterWideSource has 64 outputs, so that results.csv takes a while to write).

Whatever ends a run, results.csv must be a valid CSV of every completed step (each row complete, each field a
number, times exactly ``k h``), byte for byte the first rows of the same run left to complete, and
summary.json must say why and where the run ended. tests/master/test_cli.py already checks a failing source
component (fmi2Discard and fmi2Fatal), one SIGINT and one SIGTERM at a fixed moment, and two Gauss-Seidel
runs in separate processes giving the same bytes; these tests add the rest.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import random
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from master import simulate
from master.cli import EXIT_FAILED, EXIT_INTERRUPTED
from master.ssp_writer import system_structure_xml
from tests.robustness.fresh_build import build_in_fresh_process

ROOT = Path(__file__).resolve().parent.parent.parent
TEST_FMUS = Path(__file__).resolve().parent / "fmus"
STEP = 1e-3


@pytest.fixture(scope="module")
def master_runtime_systems(
    example_fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Path]:
    """Bare .ssd systems of the test FMUs, with the FMUs beside them.

    ``fault``: two MasterFaultProbe components, ``first`` and ``second``, in a loop (first.y -> second.u,
    second.y -> first.u). ``wide``: MasterWideSource feeding one MasterFaultProbe.
    """
    folder = tmp_path_factory.mktemp("master-runtime")
    probe, wide = build_in_fresh_process(
        [TEST_FMUS / "master_fault_probe.py", TEST_FMUS / "master_wide_source.py"], folder
    )
    fault = folder / "fault.ssd"
    fault.write_text(
        system_structure_xml(
            "fault",
            {"first": probe.name, "second": probe.name},
            [("first.y", "second.u"), ("second.y", "first.u")],
        )
    )
    wide_system = folder / "wide.ssd"
    wide_system.write_text(
        system_structure_xml("wide", {"wide": wide.name, "probe": probe.name}, [("wide.out_00", "probe.u")])
    )
    return {"fault": fault, "wide": wide_system, "oscillator": example_fmus["ssp"]}


def read_valid_csv(path: Path, step_size: float = STEP) -> tuple[list[str], list[list[float]]]:
    """Read results.csv and check it is a complete FMI cross-check CSV; return the header and the rows.

    Checked: a quoted header starting with ``time``; a newline after the last row; every row as long as the
    header and every field a finite number; the times exactly ``k h``, so increasing by the step.
    """
    text = path.read_text(encoding="utf-8")
    assert text.endswith("\n"), "the last row is incomplete"
    lines = text.split("\n")[:-1]
    assert lines[0].startswith('"time",'), lines[0]
    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    values = []
    for k, row in enumerate(body):
        assert len(row) == len(header), f"row {k} has {len(row)} fields for {len(header)} columns"
        numbers = [float(field) for field in row]
        assert all(math.isfinite(number) for number in numbers), f"row {k}: {row}"
        assert numbers[0] == k * step_size, f"row {k} is at t = {numbers[0]!r}, not {k * step_size!r}"
        values.append(numbers)
    return header, values


def assert_no_temporary_files(folder: Path) -> None:
    assert not [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


def first_failing_step(fail_at_time: float, step_size: float = STEP) -> int:
    """The step the probe fails in: the first that starts at or after ``fail_at_time``."""
    return next(k for k in range(10**7) if k * step_size >= fail_at_time)


# ---------------------------------------------------------------------------------------------------------
# A component that fails during the run

FAILURES = {
    # case: (component, fail_mode, fail_at_time, coupling, texts the error message holds, variable named)
    "NaN output, gauss-seidel": ("first", 3, 0.1, "gauss-seidel", ["first.y", "is nan"], "y"),
    "infinite output, jacobi": ("second", 4, 0.05, "jacobi", ["second.y", "is inf"], "y"),
    "fmi2Discard of the second component": (
        "second",
        1,
        0.02,
        "gauss-seidel",
        ["second", "fmi2Discard", "fault probe refuses the step at t = 0.02"],
        None,
    ),
    "exception in the first step, jacobi": ("first", 2, 0.0, "jacobi", ["first", "fmi2Fatal"], None),
}


@pytest.mark.parametrize("case", list(FAILURES))
def test_a_component_failing_mid_run_ends_it_with_exit_code_1_and_valid_partial_results(
    case: str, master_runtime_systems: dict[str, Path], run_cli, tmp_path: Path
) -> None:
    component, mode, fail_at_time, coupling, texts, variable = FAILURES[case]
    out = tmp_path / "out"
    process = run_cli(
        "simulate",
        master_runtime_systems["fault"],
        "--stop-time",
        "0.5",
        "--coupling",
        coupling,
        "--set",
        f"{component}.fail_at_time={fail_at_time}",
        "--set",
        f"{component}.fail_mode={mode}",
        "--out",
        out,
    )
    assert process.returncode == EXIT_FAILED, process.stderr  # not 134 or 139: the process did not abort
    (error_line,) = [line for line in process.stderr.splitlines() if line.startswith("error: ")]
    for text in texts:
        assert text in error_line, error_line
    step = first_failing_step(fail_at_time)
    assert f"at t = {step * STEP!r} s" in error_line
    header, rows = read_valid_csv(out / "results.csv")
    assert header == ["time", "first.y", "first.count", "second.y", "second.count"]
    assert len(rows) == step + 1  # row k is t_k: every step before the failing one
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert summary["failed_at_time_s"] == step * STEP and summary["failed_at_step"] == step
    assert summary["steps"] == step and summary["end_time_s"] == step * STEP
    assert summary["error"]["component"] == component and summary["error"]["variable"] == variable
    assert summary["error"]["file"].endswith("MasterFaultProbe.fmu")
    assert_no_temporary_files(out)


@pytest.mark.parametrize(("mode", "variable"), [(5, None), (6, "y")], ids=["exception", "NaN output"])
def test_a_component_failing_in_initialisation_ends_the_run_with_exit_code_1(
    mode: int, variable: str | None, master_runtime_systems: dict[str, Path], run_cli, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    arguments = ["--stop-time", "0.1", "--set", f"second.fail_mode={mode}", "--out", out]
    process = run_cli("simulate", master_runtime_systems["fault"], *arguments)
    assert process.returncode == EXIT_FAILED, process.stderr
    assert "second" in process.stderr and "initialisation failed" in process.stderr
    header, rows = read_valid_csv(out / "results.csv")
    assert header[0] == "time" and rows == []
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["steps"] == 0
    assert summary["failed_at_time_s"] == 0.0 and summary["failed_at_step"] is None
    assert summary["error"]["component"] == "second" and summary["error"]["variable"] == variable


def test_the_results_of_a_failed_run_are_the_first_rows_of_the_complete_run(
    master_runtime_systems: dict[str, Path], tmp_path: Path
) -> None:
    """Through the API: the same system, once left to complete and once failing at t = 0.1 s."""
    complete = simulate(master_runtime_systems["fault"], stop_time=0.2, out_dir=tmp_path / "complete")
    failed = simulate(
        master_runtime_systems["fault"],
        stop_time=0.2,
        parameters={"second.fail_at_time": 0.1, "second.fail_mode": 1},
        out_dir=tmp_path / "failed",
    )
    assert complete.status == "completed" and failed.status == "failed"
    complete_lines = (tmp_path / "complete" / "results.csv").read_text().splitlines()
    failed_lines = (tmp_path / "failed" / "results.csv").read_text().splitlines()
    assert len(failed_lines) == 1 + 101 and failed_lines == complete_lines[: len(failed_lines)]


def test_result_files_are_readable_as_the_umask_says(example_fmus: dict[str, Path], tmp_path: Path) -> None:
    """They used to be created 0600 (tempfile.mkstemp) and renamed into place."""
    simulate(example_fmus["ssp"], stop_time=0.01, out_dir=tmp_path, progress=False)
    umask = os.umask(0)
    os.umask(umask)
    for name in ("results.csv", "summary.json"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o666 & ~umask, name


# ---------------------------------------------------------------------------------------------------------
# Ctrl-C and SIGTERM


@pytest.fixture(scope="module")
def master_oscillator_reference(
    master_runtime_systems: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> list[str]:
    """The lines of results.csv of a complete 5 s oscillator run, through the API."""
    out = tmp_path_factory.mktemp("master-reference")
    result = simulate(master_runtime_systems["oscillator"], stop_time=5.0, out_dir=out, progress=False)
    assert result.status == "completed"
    return (out / "results.csv").read_text().splitlines()


class MasterProcess:
    """``python -m master simulate ...`` started in the background; killed if a test leaves it running."""

    def __init__(self, arguments: list[str]) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-m", "master", "simulate", *map(str, arguments)],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def wait_for_the_first_step(self) -> None:
        line = self.process.stderr.readline()  # printed when stepping begins
        assert line.startswith("simulating "), line

    def finish(self) -> tuple[int, str]:
        _, stderr = self.process.communicate(timeout=120)
        return self.process.returncode, stderr

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.communicate()


def check_interrupted_run(out: Path, signal_name: str, reference: list[str]) -> dict:
    """The checks every interrupted run must pass; returns the summary."""
    _, rows = read_valid_csv(out / "results.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["interrupted_by"] == signal_name
    assert summary["steps"] == len(rows) - 1 and summary["end_time_s"] == rows[-1][0]
    lines = (out / "results.csv").read_text().splitlines()
    shared = min(len(lines), len(reference))
    assert lines[:shared] == reference[:shared]  # the rows of the same run left to complete
    assert_no_temporary_files(out)
    return summary


# [s] simulated: a run no machine finishes within the 2 s the signal may wait (1e6 steps; the oscillator
# system steps at about 20 us, so 60 s, this test's first choice, once ended before a 1.3 s signal)
INTERRUPTED_RUN_STOP_TIME = 1000.0


def interrupt_during_stepping(
    system: Path, out: Path, signal_number: int, delay: float, realtime: bool, reference: list[str]
) -> None:
    stop_time = str(INTERRUPTED_RUN_STOP_TIME)
    arguments = [system, "--stop-time", stop_time, "--out", out, *(["--realtime"] if realtime else [])]
    master = MasterProcess(arguments)
    try:
        master.wait_for_the_first_step()
        time.sleep(delay)
        master.process.send_signal(signal_number)
        returncode, stderr = master.finish()
    finally:
        master.close()
    assert returncode == EXIT_INTERRUPTED, stderr
    assert "interrupted: the results computed so far are written" in stderr
    summary = check_interrupted_run(out, signal.Signals(signal_number).name, reference)
    assert summary["steps"] < round(INTERRUPTED_RUN_STOP_TIME / STEP)  # it was stopped, it did not finish


MOMENTS = random.Random(20_250_909)  # seeded: the same moments in every run of the suite
DEFAULT_INTERRUPTS = [
    (signal.SIGINT, MOMENTS.uniform(0.0, 1.0), False),
    (signal.SIGTERM, MOMENTS.uniform(0.0, 1.0), True),
]
MORE_INTERRUPTS = [
    (signal.SIGTERM if i % 2 else signal.SIGINT, 0.0 if i == 0 else MOMENTS.uniform(0.0, 2.0), i % 3 == 2)
    for i in range(10)
]


def interrupt_id(case: tuple[int, float, bool]) -> str:
    signal_number, delay, realtime = case
    return f"{signal.Signals(signal_number).name}-{delay:.3f}s{'-realtime' if realtime else ''}"


INTERRUPT_CASES = [
    *DEFAULT_INTERRUPTS,
    *(pytest.param(case, marks=pytest.mark.slow, id=interrupt_id(case)) for case in MORE_INTERRUPTS),
]


@pytest.mark.parametrize("case", INTERRUPT_CASES, ids=interrupt_id)
def test_an_interrupt_during_the_steps_writes_the_results_so_far(
    case: tuple[int, float, bool],
    master_runtime_systems: dict[str, Path],
    master_oscillator_reference: list[str],
    tmp_path: Path,
) -> None:
    """Two moments by default; ten more (seeded) in the slow suite."""
    signal_number, delay, realtime = case
    interrupt_during_stepping(
        master_runtime_systems["oscillator"],
        tmp_path,
        signal_number,
        delay,
        realtime,
        master_oscillator_reference,
    )


def interrupt_while_writing(system: Path, out: Path, signal_number: int, stop_time: str) -> tuple[int, str]:
    """Run to the end with --plot, then send the signal while the run writes its last files.

    The rows reach results.csv while the run goes on; once every row is there, the steps are done and the
    master is finishing its files (the figures take a second or more). The process is stopped (SIGSTOP) as
    soon as every row is in results.csv; summary.json still says ``running`` there, which proves the signal
    arrives before the run's last summary; it arrives when the process continues (SIGCONT). Returns the
    exit code and the standard error.
    """
    rows = round(float(stop_time) / STEP) + 1
    master = MasterProcess([system, "--stop-time", stop_time, "--out", out, "--plot"])
    try:
        master.wait_for_the_first_step()
        deadline = time.monotonic() + 120
        results = out / "results.csv"
        while not (results.is_file() and results.read_bytes().count(b"\n") == rows + 1):
            assert master.process.poll() is None, "the run ended before its rows were seen"
            assert time.monotonic() < deadline
            time.sleep(0.0005)
        master.process.send_signal(signal.SIGSTOP)
        status = json.loads((out / "summary.json").read_text())["status"]
        assert status == "running", "missed the end of the run: its last summary was written already"
        master.process.send_signal(signal_number)
        master.process.send_signal(signal.SIGCONT)
        return master.finish()
    finally:
        master.close()


@pytest.mark.parametrize(
    ("signal_number", "stop_time"),
    [(signal.SIGTERM, 4), pytest.param(signal.SIGINT, 12, marks=pytest.mark.slow)],
    ids=["SIGTERM", "SIGINT-longer-run"],
)
def test_an_interrupt_while_the_last_files_are_written_lets_them_be_finished(
    signal_number: int,
    stop_time: int,
    master_runtime_systems: dict[str, Path],
    tmp_path: Path,
) -> None:
    """The interrupt must not lose results.csv or summary.json once every step is done."""
    returncode, stderr = interrupt_while_writing(
        master_runtime_systems["wide"], tmp_path, signal_number, str(stop_time)
    )
    assert returncode == EXIT_INTERRUPTED, stderr
    header, rows = read_valid_csv(tmp_path / "results.csv")
    steps = round(stop_time / STEP)
    assert len(header) == 1 + 65 + 2 and len(rows) == steps + 1  # every step: the run had completed
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == steps
    assert summary["interrupted_by"] == signal.Signals(signal_number).name
    assert summary["interrupted_while"] == "writing the results"
    assert_no_temporary_files(tmp_path)


# ---------------------------------------------------------------------------------------------------------
# Reruns


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize(
    "coupling",
    ["jacobi", pytest.param("gauss-seidel", marks=pytest.mark.slow)],  # tests/master checks two G-S processes
)
def test_reruns_are_bit_identical_across_processes_fmu_caches_and_the_api(
    coupling: str, master_runtime_systems: dict[str, Path], tmp_path: Path
) -> None:
    """A run with a cold FMU cache (unpacked afresh), one with the suite's warm cache, and one in this process
    through the API give the same results.csv, byte for byte."""
    system = master_runtime_systems["oscillator"]
    digests = {}
    for label, cache in (("cold cache", tmp_path / "cold-cache"), ("warm cache", None)):
        environment = dict(os.environ)
        if cache is not None:
            environment["CRANE_COSIM_CACHE"] = str(cache)
        out = tmp_path / label.replace(" ", "-")
        command = [sys.executable, "-m", "master", "simulate", str(system), "--stop-time", "2"]
        process = subprocess.run(
            [*command, "--coupling", coupling, "--out", str(out)],
            cwd=ROOT,
            env=environment,
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert process.returncode == 0, process.stderr
        digests[label] = sha256(out / "results.csv")
    assert (tmp_path / "cold-cache" / "fmus").is_dir()  # the cold run did unpack its own FMUs
    simulate(system, stop_time=2.0, coupling=coupling, out_dir=tmp_path / "api", progress=False)
    digests["api"] = sha256(tmp_path / "api" / "results.csv")
    assert len(set(digests.values())) == 1, digests

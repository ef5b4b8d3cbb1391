"""Checkpoints and resume: a run killed by SIGKILL and resumed gives the bytes of a run never stopped.

The crane system (its FMUs serialize their state) is built by build.py into a temporary folder, in a
process of its own (building imports the FMUs' packages, which a test process must not hold when it loads
FMUs). The kill comes at a seeded random row once results.csv holds it: the run is paced to the wall clock
(``--realtime``) so that it cannot end before the kill on any machine, and the test waits for the rows, not
for a time. The oscillator example's FMUs cannot serialize their state: they are refused for checkpoints.
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from master.checkpoint import read_checkpoint
from master.cli import EXIT_BAD_INPUT, EXIT_OK
from master.observer import wait_until_no_writer

from .conftest import ROOT, WAIT_S

STEP = 1e-3  # [s]
STOP_TIME = 8.0  # [s] simulated


@pytest.fixture(scope="module")
def crane_system(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("crane-build")
    built = subprocess.run(
        [sys.executable, "build.py", "--out", str(folder)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert built.returncode == 0, built.stdout + built.stderr
    return folder / "crane.ssp"


def master_command(*arguments: object) -> list[str]:
    return [sys.executable, "-m", "master", "simulate", *map(str, arguments), "--no-progress"]


def run_master(*arguments: object) -> subprocess.CompletedProcess:
    return subprocess.run(
        master_command(*arguments), cwd=ROOT, capture_output=True, text=True, timeout=WAIT_S, check=False
    )


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def kill_when_rows(arguments: list[object], out: Path, rows: int) -> None:
    """Start the run, wait until results.csv holds ``rows`` rows and a checkpoint exists, SIGKILL it."""
    process = subprocess.Popen(
        master_command(*arguments), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + WAIT_S
        results = out / "results.csv"
        while not (
            (out / "checkpoint.json").is_file()
            and results.is_file()
            and results.read_bytes().count(b"\n") > rows
        ):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "the rows did not appear"
            time.sleep(0.01)
        os.kill(process.pid, signal.SIGKILL)
        process.communicate(timeout=WAIT_S)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == -signal.SIGKILL  # it was killed, it did not end by itself


@pytest.mark.parametrize(("seed", "results_format"), [(1, "csv"), (2, "parquet")])
def test_a_run_killed_at_a_random_row_and_resumed_is_bit_identical(
    crane_system, tmp_path, seed, results_format
):
    """With ``--format parquet`` the results.parquet of the resumed run is bit-identical too."""
    reference = tmp_path / "uninterrupted"
    options = ["--stop-time", STOP_TIME, "--format", results_format]
    completed = run_master(crane_system, *options, "--out", reference)
    assert completed.returncode == EXIT_OK, completed.stderr

    out = tmp_path / "killed"
    kill_row = random.Random(seed).randrange(1500, 6000)
    arguments = [crane_system, *options, "--checkpoint-interval", 0.5, "--out", out]
    kill_when_rows([*arguments, "--realtime"], out, kill_row)
    wait_until_no_writer(out / "results.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "running"  # the killed run says it did not finish
    checkpoint = read_checkpoint(out)
    assert checkpoint.step % 500 == 0 and 500 <= checkpoint.step < round(STOP_TIME / STEP)
    assert checkpoint.rows == checkpoint.step + 1
    assert (out / "results.csv").stat().st_size >= checkpoint.results_bytes
    assert digest(out / "results.csv") != digest(reference / "results.csv")  # it did not finish

    resumed = run_master(crane_system, "--resume", out)  # the other options come from the checkpoint
    assert resumed.returncode == EXIT_OK, resumed.stderr
    assert f"resumed at t = {checkpoint.time:g} s" in resumed.stderr
    assert digest(out / "results.csv") == digest(reference / "results.csv")
    if results_format == "parquet":
        assert digest(out / "results.parquet") == digest(reference / "results.parquet")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == round(STOP_TIME / STEP)
    assert summary["resumed_at_step"] == checkpoint.step
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]

    again = run_master(crane_system, "--resume", out)
    assert again.returncode == EXIT_BAD_INPUT and "nothing to resume: the run completed" in again.stderr


def test_resuming_with_other_options_or_without_a_checkpoint_is_refused(crane_system, tmp_path):
    out = tmp_path / "run"
    first = run_master(crane_system, "--stop-time", 1, "--checkpoint-interval", 0.25, "--out", out)
    assert first.returncode == EXIT_OK, first.stderr
    (out / "summary.json").unlink()  # as if the run had been killed before its first summary
    before = digest(out / "results.csv")
    other = run_master(crane_system, "--resume", out, "--set", "mechanics.ballast_mass=300")
    assert other.returncode == EXIT_BAD_INPUT
    assert "checkpoint.json: cannot resume with parameters" in other.stderr
    assert digest(out / "results.csv") == before  # nothing was written
    longer = run_master(crane_system, "--resume", out, "--stop-time", 2)
    assert longer.returncode == EXIT_BAD_INPUT and "cannot resume with stop_time_s = 2.0" in longer.stderr

    empty = tmp_path / "empty"
    empty.mkdir()
    none = run_master(crane_system, "--resume", empty)
    assert none.returncode == EXIT_BAD_INPUT
    assert f"{empty}: nothing to resume: no checkpoint.json" in none.stderr


def test_fmus_that_cannot_serialize_their_state_are_refused_for_checkpoints(example_fmus, tmp_path):
    out = tmp_path / "out"
    refused = run_master(example_fmus["ssp"], "--stop-time", 1, "--checkpoint-interval", 0.1, "--out", out)
    assert refused.returncode == EXIT_BAD_INPUT, refused.stderr
    assert "canSerializeFMUstate" in refused.stderr
    assert "controller (" in refused.stderr and "plant (" in refused.stderr  # both components named
    assert not out.exists()  # refused before anything was written


@pytest.mark.parametrize("interval", ["0.0015", "0", "-1", "nan"])
def test_a_checkpoint_interval_that_is_no_whole_multiple_of_the_step_is_refused(
    example_fmus, tmp_path, interval
):
    refused = run_master(
        example_fmus["ssp"], "--stop-time", 1, f"--checkpoint-interval={interval}", "--out", tmp_path / "o"
    )
    assert refused.returncode == EXIT_BAD_INPUT, refused.stderr
    assert "--checkpoint-interval" in refused.stderr

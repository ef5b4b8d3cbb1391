"""The same .ssp file in libcosim and ecos (real other masters, Jacobi coupling) gives our master's Jacobi
results: every output at every step, to 1e-12 relative (measured: identical to the last bit or within a few
units of the last place)."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from master import simulate

HERE = Path(__file__).resolve().parent


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as stream:
        rows = list(csv.reader(stream))
    return rows[0], np.array(rows[1:], dtype=float)


def run_other_master(tool: str, system: Path, stop_time: float, out: Path) -> tuple[list[str], np.ndarray]:
    process = subprocess.run(
        [
            sys.executable,
            str(HERE / "other_masters.py"),
            tool,
            str(system),
            str(stop_time),
            "0.001",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert process.returncode == 0, process.stderr[-3000:]
    return read_csv(out)


def assert_same_results(
    ours: tuple[list[str], np.ndarray], theirs: tuple[list[str], np.ndarray], rtol: float
):
    our_header, our_values = ours
    their_header, their_values = theirs
    columns = [our_header.index(name) for name in their_header]
    ours_aligned = our_values[1:, columns]  # their first row is t = h
    assert ours_aligned.shape == their_values.shape
    scale = np.maximum(np.max(np.abs(ours_aligned), axis=0), 1e-300)
    deviation = np.max(np.abs(ours_aligned - their_values), axis=0) / scale
    assert np.all(deviation <= rtol), dict(zip(their_header, deviation, strict=True))


@pytest.mark.parametrize("tool", ["libcosim", "ecos"])
def test_oscillator_agrees_with_other_masters(example_fmus, tool, tmp_path):
    result = simulate(
        example_fmus["ssp"], stop_time=5.0, coupling="jacobi", out_dir=tmp_path / "ours", progress=False
    )
    assert result.status == "completed"
    ours = read_csv(tmp_path / "ours" / "results.csv")
    theirs = run_other_master(tool, example_fmus["ssp"], 5.0, tmp_path / f"{tool}.csv")
    assert_same_results(ours, theirs, rtol=1e-12)
    # and the bound parameter (r = 0.05 m) reached the other tool: the loop settles near k x = kp (r - x)
    assert theirs[1][-1, theirs[0].index("plant.position")] == pytest.approx(50 * 0.05 / 150, abs=1e-4)

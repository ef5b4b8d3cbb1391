"""build/crane-fmi3.ssp, the crane of FMI 3.0 FMUs, gives the results of build/crane.ssp bit for bit.

Both editions run the same physics through the same boundary (fmu_support.py), and the master moves the
same float64, int32 and Boolean values between them, so results.csv of the benchmark scenario's first 20 s
(the trajectory, the hold with the POCVs closed and their reopening) is identical byte for byte: all FMI 3.0
against all FMI 2.0 in Gauss-Seidel, and mixed (two FMI 3.0 components swapped into crane.ssp with ``--fmu``)
against all FMI 2.0 in Jacobi.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from master.observer import read_results

pytestmark = pytest.mark.duration(seconds=30)  # a scheduling hint (tests/conftest.py)

STOP_TIME = "20"  # [s] simulated


def run_benchmark(run_cli, out, *arguments) -> str:
    """``python -m master run benchmark --stop-time 20 ARGUMENTS --out OUT``; the SHA-256 of results.csv."""
    process = run_cli(
        "run", "benchmark", "--stop-time", STOP_TIME, *arguments, "--out", out, "--no-progress", timeout=900
    )
    assert process.returncode == 0, process.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == 20_000, summary
    return hashlib.sha256((out / "results.csv").read_bytes()).hexdigest()


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_the_fmi3_crane_and_a_mixed_crane_give_the_fmi2_results_bit_for_bit(
    project_build, run_cli, tmp_path, coupling
):
    fmi2 = ["--system", project_build / "crane.ssp", "--coupling", coupling]
    if coupling == "gauss-seidel":
        other = ["--system", project_build / "crane-fmi3.ssp", "--coupling", coupling]
    else:
        other = [
            *fmi2,
            "--fmu",
            f"mechanics={project_build / 'fmi3' / 'CraneMechanics.fmu'}",
            "--fmu",
            f"controller={project_build / 'fmi3' / 'CraneController.fmu'}",
        ]
    reference = run_benchmark(run_cli, tmp_path / "fmi2", *fmi2)
    assert run_benchmark(run_cli, tmp_path / "other", *other) == reference
    results = read_results(tmp_path / "other" / "results.csv")
    pocv = results.values[:, results.labels.index("controller.pocv_open")]
    assert pocv.min() == 0.0 and pocv[-1] == 1.0, "the run held the load and reopened"
    assert np.ptp(results.values[:, results.labels.index("mechanics.boom_angle")]) > 0.3, "the boom moved"

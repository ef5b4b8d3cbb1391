"""build/crane-fmi3.ssp, the crane of FMI 3.0 FMUs, gives the results of build/crane.ssp bit for bit.

Both editions run the same physics through the same boundary (fmu_support.py), and the master moves the
same float64, int32 and Boolean values between them, so the benchmark scenario's results.csv is identical
byte for byte: all FMI 3.0, all FMI 2.0, and mixed (one FMI 3.0 component swapped in with ``--fmu``), in
both couplings.
"""

from __future__ import annotations

import hashlib
import json

import pytest

pytestmark = pytest.mark.duration(seconds=60)  # a scheduling hint (tests/conftest.py)


def run_benchmark(run_cli, out, *arguments) -> str:
    """``python -m master run benchmark ARGUMENTS --out OUT``; the SHA-256 of its results.csv."""
    process = run_cli("run", "benchmark", *arguments, "--out", out, "--no-progress", timeout=900)
    assert process.returncode == 0, process.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == 27_000, summary
    return hashlib.sha256((out / "results.csv").read_bytes()).hexdigest()


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_the_fmi3_crane_and_a_mixed_crane_give_the_fmi2_results_bit_for_bit(
    project_build, run_cli, tmp_path, coupling
):
    fmi2, fmi3 = project_build / "crane.ssp", project_build / "crane-fmi3.ssp"
    swapped = "hydraulics" if coupling == "gauss-seidel" else "controller"
    model = {"hydraulics": "CraneHydraulics", "controller": "CraneController"}[swapped]
    digests = {
        "2.0": run_benchmark(run_cli, tmp_path / "fmi2", "--system", fmi2, "--coupling", coupling),
        "3.0": run_benchmark(run_cli, tmp_path / "fmi3", "--system", fmi3, "--coupling", coupling),
        "mixed": run_benchmark(
            run_cli,
            tmp_path / "mixed",
            "--system",
            fmi2,
            "--coupling",
            coupling,
            "--fmu",
            f"{swapped}={project_build / 'fmi3' / f'{model}.fmu'}",
        ),
    }
    assert digests["3.0"] == digests["2.0"] and digests["mixed"] == digests["2.0"], digests

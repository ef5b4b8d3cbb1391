"""The crane system of the project's build, and each scenario run at most once per test run."""

from __future__ import annotations

import pickle

import pytest

from crane_scenarios.runner import run_scenario
from tests.shared_run import exclusive_lock, run_folder


@pytest.fixture(scope="session")
def crane_system(project_build):
    """The crane.ssp of the project's build (tests/conftest.py; the FMUs unpack into the shared cache)."""
    return project_build / "crane.ssp"


@pytest.fixture(scope="session")
def scenario_run(crane_system, tmp_path_factory):
    """``scenario_run(name)``: (result, metrics) of the scenario, run once per test run through the master.

    The parallel workers share the runs: the first to ask for a scenario runs it under a lock of that name
    and leaves (result, metrics) pickled in the run's temporary folder (floats bit for bit); the others read
    the pickle.
    """
    runs = {}
    shared = run_folder(tmp_path_factory) / "scenario-runs"
    shared.mkdir(exist_ok=True)

    def run(name: str):
        if name not in runs:
            stored = shared / f"{name}.pickle"
            with exclusive_lock(shared / f"{name}.lock"):
                if stored.is_file():
                    result, metrics = pickle.loads(stored.read_bytes())
                else:
                    result, metrics, _ = run_scenario(name, system=crane_system, progress=False)
                    assert result.status == "completed", result.error
                    result.values  # noqa: B018  (the rows into memory, before pickling)
                    partial = stored.with_suffix(".partial")
                    partial.write_bytes(pickle.dumps((result, metrics)))
                    partial.rename(stored)
            runs[name] = (result, metrics)
        return runs[name]

    return run


@pytest.fixture
def run_cli_main(crane_system, run_cli):
    """Run ``python -m master ARGS``; a ``run`` gets the session's crane system with --system."""

    def run(*arguments: str):
        if arguments[0] == "run":
            arguments = (*arguments, "--system", str(crane_system))
        return run_cli(*arguments, timeout=300)

    return run

"""The crane system built once per session, and each scenario run at most once per session."""

from __future__ import annotations

import pytest

from crane_scenarios.runner import run_scenario


@pytest.fixture(scope="session")
def crane_system(project_build):
    """The crane.ssp of the project's build (tests/conftest.py; the FMUs unpack into the shared cache)."""
    return project_build / "crane.ssp"


@pytest.fixture(scope="session")
def scenario_run(crane_system):
    """``scenario_run(name)``: (result, metrics) of the scenario, run once per session through the master."""
    runs = {}

    def run(name: str):
        if name not in runs:
            result, metrics, _ = run_scenario(name, system=crane_system, progress=False)
            assert result.status == "completed", result.error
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

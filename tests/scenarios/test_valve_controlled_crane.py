"""The valve-controlled crane: CraneValveHydraulics swapped for the hydraulics with ``--fmu`` (slow).

Tolerance: the energy balance within 1e-7 of the energy moved (measured 1.3e-9 on the benchmark, 5.6e-5 J
of 42 767 J: the integrators' accuracy).
"""

from __future__ import annotations

import json

import pytest

from crane_scenarios.valve_comparison import CASES, COMPARISON_CONTROLLER, comparison_row, markdown_tables
from tests.shared_run import ROOT

pytestmark = pytest.mark.slow


def settings(parameters: dict) -> list[str]:
    """``--set`` arguments for the comparison's controller and ``parameters`` (a Boolean as true/false)."""
    values = {**COMPARISON_CONTROLLER, **parameters}
    return [
        argument
        for name, value in values.items()
        for argument in ("--set", f"{name}={str(value).lower() if isinstance(value, bool) else repr(value)}")
    ]


def test_the_valve_controlled_fmu_runs_the_benchmark_through_the_command_line(
    run_cli_main, crane_fmu, tmp_path
):
    """``python -m master run benchmark --fmu hydraulics=CraneValveHydraulics.fmu`` with the comparison's
    controller (the flow gain estimate off): the benchmark unchanged, its hard demands met, the energy
    balance closed with the proportional valve's throttling among the losses; docs/valve-control.md's
    benchmark rows are this run's and the pump-controlled benchmark's."""
    fmu = crane_fmu("valve_hydraulics")
    valve = tmp_path / "valve"
    done = run_cli_main(
        "run", "benchmark", "--fmu", f"hydraulics={fmu}", *settings({}), "--out", str(valve), "--no-progress"
    )
    assert done.returncode == 0, done.stderr
    assert "loss: proportional valve, throttling" in done.stdout
    summary = json.loads((valve / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["demands_met"] is True, summary["failed_demands"]
    balance = summary["energy_balance"]
    moved = balance["electrical_drawn_J"] + balance["electrical_fed_back_J"]
    assert abs(balance["residual_J"]) <= 1e-7 * moved
    assert balance["losses_J"]["proportional_valve"] > 0.1 * moved
    assert summary["energy_loss_proportional_valve_J"] == balance["losses_J"]["proportional_valve"]
    pump = tmp_path / "pump"
    done = run_cli_main("run", "benchmark", *settings({}), "--out", str(pump), "--no-progress")
    assert done.returncode == 0, done.stderr
    pump_summary = json.loads((pump / "summary.json").read_text())
    rows = [comparison_row(CASES[0], pump_summary), comparison_row(CASES[1], summary)]
    assert [row["case"] for row in rows] == ["benchmark-pump", "benchmark-valve-140bar"]
    page = (ROOT / "docs" / "valve-control.md").read_text(encoding="utf-8")
    benchmark_rows = [line for line in markdown_tables(rows).splitlines() if line.startswith("| benchmark")]
    assert len(benchmark_rows) == 4  # two runs in each table
    for line in benchmark_rows:
        assert line in page, line


def test_the_load_sensing_valve_crane_runs_the_benchmark_and_its_rows_are_the_page_s(
    run_cli_main, crane_fmu, tmp_path
):
    """The valve-controlled crane with its load-sensing supply (valve_comparison.LOAD_SENSING): the
    benchmark's hard demands met, the energy balance within 1e-7 of the energy moved (measured 2.3e-9), and
    docs/valve-control.md's rows for it this run's."""
    case = next(case for case in CASES if case.name == "benchmark-valve-load-sensing")
    fmu = crane_fmu("valve_hydraulics")
    done = run_cli_main(
        "run",
        "benchmark",
        "--fmu",
        f"hydraulics={fmu}",
        *settings(case.parameters),
        "--out",
        str(tmp_path),
        "--no-progress",
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["demands_met"] is True, summary["failed_demands"]
    balance = summary["energy_balance"]
    moved = balance["electrical_drawn_J"] + balance["electrical_fed_back_J"]
    assert abs(balance["residual_J"]) <= 1e-7 * moved
    page = (ROOT / "docs" / "valve-control.md").read_text(encoding="utf-8")
    rows = [line for line in markdown_tables([comparison_row(case, summary)]).splitlines() if "load" in line]
    assert len(rows) == 2
    for line in rows:
        assert line in page, line

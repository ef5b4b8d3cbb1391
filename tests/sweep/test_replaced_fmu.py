"""A sweep file's ``[fmu]`` table: every run with another FMU in a component's place (as ``--fmu``), its
parameters checked against that FMU's model description; the valve-controlled crane over its supply
pressure."""

from __future__ import annotations

import csv

import pytest

from crane_scenarios.sweep import load_sweep, run_sweep_file
from master.errors import MasterError

PRESSURE = "hydraulics.supply_pressure"


def _valve_sweep(valve_fmu, pressures=(130.0e5, 170.0e5), stop_time=6.0) -> str:
    return f"""
description = "valve-controlled crane over the supply pressure"
scenario = "benchmark"
stop_time = {stop_time}

[fmu]
hydraulics = "{valve_fmu}"

[grid]
"{PRESSURE}" = {list(pressures)}
"""


def test_the_runs_take_the_replacement_and_its_parameters(crane_system, crane_fmu, write_sweep):
    valve = crane_fmu("valve_hydraulics")
    sweep = load_sweep(write_sweep(_valve_sweep(valve)), system=crane_system)
    assert [run.values[PRESSURE] for run in sweep.runs] == [130.0e5, 170.0e5]
    for run in sweep.runs:
        assert "--fmu" in run.arguments
        assert f"hydraulics={valve.resolve()}" in run.arguments
    # the system's own hydraulics has no supply pressure: without [fmu] the name is refused
    text = _valve_sweep(valve).replace(f'[fmu]\nhydraulics = "{valve}"\n', "")
    with pytest.raises(MasterError, match="supply_pressure"):
        load_sweep(write_sweep(text, "without.toml"), system=crane_system)


def test_a_bad_fmu_table_is_a_file_error(crane_system, crane_fmu, write_sweep):
    valve = crane_fmu("valve_hydraulics")
    with pytest.raises(MasterError, match=r"\[fmu\] hydraulics = .*no such file"):
        load_sweep(write_sweep(_valve_sweep(valve.with_name("missing.fmu"))), system=crane_system)
    text = _valve_sweep(valve).replace("hydraulics = ", "pump = ")
    with pytest.raises(MasterError, match="pump: no such component"):
        load_sweep(write_sweep(text, "component.toml"), system=crane_system)


def test_the_valve_controlled_crane_over_its_supply_pressure(
    crane_system, crane_fmu, dask_scheduler, write_sweep, tmp_path
):
    """Two runs of 6 s (the lift starts at 4.06 s): the higher supply pressure burns more in the valve."""
    out = tmp_path / "sweep"
    report, _ = run_sweep_file(
        write_sweep(_valve_sweep(crane_fmu("valve_hydraulics"))),
        out,
        scheduler=dask_scheduler,
        system=crane_system,
        progress=False,
    )
    assert report.count("ok") == 2
    with open(out / "sweep.csv", newline="", encoding="utf-8") as stream:
        rows = sorted(csv.DictReader(stream), key=lambda row: float(row[PRESSURE]))
    low, high = (float(row["energy_loss_proportional_valve_J"]) for row in rows)
    assert 0.0 < low < high
    for row in rows:
        moved = float(row["energy_drawn_J"]) + float(row["energy_fed_back_J"])
        assert abs(float(row["energy_residual_J"])) <= 1e-6 * moved

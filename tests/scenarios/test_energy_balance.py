"""The energy balance of whole runs (crane_scenarios/energy_balance.py, docs/validation.md "Energy balance").

Tolerances: the balance closes within 1e-7 of the energy moved (measured: 3.6e-9 on the benchmark, 7.3e-5 J
of 20 155 J with the converter's no-load loss, the pump's pressure-dependent friction and the rotor's
inertia; 7.6e-11 on the open-loop validation; 4.8e-9 on static-hold-low-pc: the integrators' accuracy;
1e-7 is 2.0e-3 J on the benchmark, so that an error of a few mJ in a loss shows); the
coupling's power-bond residual of the default Gauss-Seidel run at 1 ms within 1e-6 of the cylinder's work
(measured 1e-5 J of 1689 J). During the benchmark's static hold the load's energy changes only by the work
of the sealed cylinder (within 1 mJ, its friction) and by under 1 % of what the drive draws meanwhile; what
the pump's shaft gives then goes to the leakage, the pump lines' valves and the energy the circuit stores,
within 1e-5 of it (measured 1.5e-6, 2.7e-5 J of 17.7 J).
"""

from __future__ import annotations

import numpy as np
import pytest

from crane_scenarios.energy_balance import BALANCE_COLUMNS, energy_balance
from crane_scenarios.runner import energy_table

RELATIVE_TOLERANCE = 1e-7
"""The balance's residual as a share of the energy moved (drawn plus fed back)."""
HOLD_TOLERANCE = 1e-5
"""The hold's balance of the pump lines as a share of the shaft's energy meanwhile."""


def _balance(result):
    balance = energy_balance(result.column)
    assert balance is not None
    assert result.summary["energy_balance"]["residual_J"] == pytest.approx(balance.residual, rel=1e-9)
    return balance


@pytest.mark.parametrize("name", ["benchmark", "open-loop-validation"])
def test_the_balance_closes(scenario_run, name):
    result, _ = scenario_run(name)
    balance = _balance(result)
    assert balance.moved > 1000.0
    assert abs(balance.residual) <= RELATIVE_TOLERANCE * balance.moved
    for name_, loss in balance.losses.items():
        assert loss >= -1e-9, name_
    # the electrical energy covers the losses: the drive is the only source
    assert balance.drawn - balance.fed_back > 0.5 * sum(balance.losses.values())


def test_the_gauss_seidel_coupling_creates_almost_no_energy(scenario_run):
    result, _ = scenario_run("benchmark")
    balance = _balance(result)
    assert balance.cylinder_mechanical > 1000.0  # the boom is lifted and lowered
    assert abs(balance.bond) <= 1e-6 * balance.cylinder_mechanical


def test_the_run_prints_its_energy_table(scenario_run):
    result, _ = scenario_run("benchmark")
    rows = dict(energy_table(result.summary))
    assert rows["electrical energy drawn by the drive"].endswith(" J")
    assert "loss: pump, volumetric (leakage)" in rows and "stored: accumulator" in rows
    assert "coupling: power-bond residual (created)" in rows and "balance residual" in rows


def test_all_balance_columns_are_recorded(scenario_run):
    result, _ = scenario_run("benchmark")
    recorded = {column.label for column in result.columns}
    assert set(BALANCE_COLUMNS) <= recorded


def test_while_the_pocvs_hold_the_loads_energy_stays_and_the_motor_feeds_the_pump_line(scenario_run):
    result, _ = scenario_run("benchmark")
    pocv_open = result.column("controller.pocv_open")
    closing = int(np.flatnonzero(pocv_open < 0.5)[0])
    reopening = closing + int(np.flatnonzero(pocv_open[closing:] > 0.5)[0])
    first, last = closing + 500, reopening - 1  # the 3/2 valve has closed (0.5 s) until the reopening

    def change(label: str) -> float:
        values = result.column(label)
        return float(values[last] - values[first])

    assert result.column("hydraulics.spool_position")[first] < 1e-6
    drawn = change("hydraulics.electrical_energy_input") - change("hydraulics.electrical_energy_recovered")
    load = change("mechanics.kinetic_energy") + change("mechanics.potential_energy")
    assert drawn > 50.0  # the pressure controller keeps the pump line up against its leakage
    assert change("hydraulics.pocv_throttling_energy") == 0.0  # nothing passes the POCVs
    # only the sealed cylinder works on the boom, less what its creep loses at the pivot and in the dampers
    # (friction 1.8e-3 J over the hold; the rest measured 2.8e-11 J)
    boom_losses = change("mechanics.friction_energy") + change("mechanics.damping_energy")
    assert abs(load - (change("mechanics.cylinder_mechanical_energy") - boom_losses)) < 1e-9
    assert abs(load) < 1e-2 * drawn
    shaft = change("hydraulics.motor_energy_delivered") - change("hydraulics.motor_energy_recovered")
    line_losses = sum(
        change(f"hydraulics.{name}")
        for name in (
            "pump_leakage_energy",
            "check_valve_throttling_energy",
            "relief_valve_throttling_energy",
            "orifice_throttling_energy",
            "directional_valve_throttling_energy",
        )
    )
    stored = change("hydraulics.oil_compression_energy") + change("hydraulics.accumulator_energy")
    # the sealed chambers give their work to the piston, the rod's and the seals' friction's: what they store
    # changes by -(F_rod + F_s) xdot + P_swept
    piston_work = change("hydraulics.cylinder_hydraulic_energy") + change("hydraulics.seal_friction_energy")
    chambers = -piston_work + change("hydraulics.swept_compression_energy")
    assert shaft > 5.0
    assert abs(shaft - line_losses - (stored - chambers)) <= HOLD_TOLERANCE * shaft
    assert change("hydraulics.pump_leakage_energy") > 0.5 * shaft  # mostly the leakage


@pytest.mark.slow
@pytest.mark.parametrize("name", ["static-hold-low-pc"])
def test_the_balance_closes_over_a_static_hold(scenario_run, name):
    result, _ = scenario_run(name)
    balance = _balance(result)
    assert abs(balance.residual) <= RELATIVE_TOLERANCE * balance.moved

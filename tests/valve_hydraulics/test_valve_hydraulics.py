"""The valve-controlled crane's hydraulics (fmus/hydraulics/proportional_valve.py and
fmus/valve_hydraulics): the valve's flow equation, its supply's energy, the model's balance (the
FMU in the crane: tests/scenarios/test_valve_controlled_crane.py).

Tolerances: the flows and powers are closed forms, checked to 1e-12 relative; the hydraulics' own energy
balance over a move closes to 3e-7 of the energy drawn (measured 6.0e-8 lifting, 2.0e-9 lowering: the
integrator's quadrature).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.hydraulics import circuit, energy_audit
from fmus.hydraulics.energy_audit import AUDIT_NAMES, STORED_ENERGY_NAMES
from fmus.hydraulics.parameters import VALVE_CONTROLLED, parameter_array, parameter_index
from fmus.hydraulics.proportional_valve import (
    MINIMUM_COMPENSATED_DROP,
    metering_flows,
    supply_powers,
)
from fmus.hydraulics.simulation import VALVE_OUTPUT_NAMES, InitialState, ValveHydraulicsModel
from fmus.hydraulics.valves import series_orifice_flow

BAR = 1.0e5
PARAMETERS = parameter_array({"line_supply": VALVE_CONTROLLED})


def value(name: str) -> float:
    """The default of a parameter of the valve-controlled crane."""
    return float(PARAMETERS[parameter_index(name)])


SUPPLY = value("supply_pressure")
COEFFICIENT_A = value("proportional_valve_flow_coefficient")
COEFFICIENT_B = COEFFICIENT_A * value("proportional_valve_area_ratio")
LAMINAR = value("valve_laminar_resistance")
DISPLACEMENT = value("pump_displacement")


def test_the_metering_edge_passes_the_demand_while_it_can():
    line_A, line_B, tank, speed = 80.0 * BAR, 30.0 * BAR, 3.0 * BAR, 100.0
    a, _, _, b, _, _, _, opening, throttling, supply = metering_flows(line_A, line_B, tank, speed, PARAMETERS)
    demand = DISPLACEMENT * speed
    assert a == demand  # the electronics' opening u = Q_d / Q_full passes the demand exactly
    full = series_orifice_flow(SUPPLY - line_A, COEFFICIENT_A, LAMINAR)[0]
    assert opening == pytest.approx(demand / full, rel=1e-12)
    # the rod side meters out through the same opening
    assert b == pytest.approx(
        -opening * series_orifice_flow(line_B - tank, COEFFICIENT_B, LAMINAR)[0], rel=1e-12
    )
    assert supply == a
    assert throttling == pytest.approx(a * (SUPPLY - line_A) + (-b) * (line_B - tank), rel=1e-12)


def test_fully_open_the_edge_passes_what_its_pressure_drop_allows():
    line_A, line_B, tank, speed = 125.0 * BAR, 31.0 * BAR, 3.0 * BAR, 300.0
    a, _, _, b, _, _, _, opening, _, _ = metering_flows(line_A, line_B, tank, speed, PARAMETERS)
    assert opening == 1.0
    assert a == series_orifice_flow(SUPPLY - line_A, COEFFICIENT_A, LAMINAR)[0]
    assert 0.0 < a < DISPLACEMENT * speed
    assert b == -series_orifice_flow(line_B - tank, COEFFICIENT_B, LAMINAR)[0]


def test_lowering_meters_the_piston_side_out_and_fills_the_rod_side_from_the_supply():
    line_A, line_B, tank, speed = 60.0 * BAR, 12.0 * BAR, 3.0 * BAR, -250.0
    a, _, _, b, _, _, _, opening, throttling, supply = metering_flows(line_A, line_B, tank, speed, PARAMETERS)
    assert a == DISPLACEMENT * speed  # out of line A: the demand
    assert opening < 0.0
    assert b == pytest.approx(
        -opening * series_orifice_flow(SUPPLY - line_B, COEFFICIENT_B, LAMINAR)[0], rel=1e-12
    )
    assert supply == b
    assert throttling == pytest.approx(-a * (line_A - tank) + b * (SUPPLY - line_B), rel=1e-12)


def test_no_demand_closes_every_edge_and_the_supply_never_takes_oil_back():
    assert metering_flows(80.0 * BAR, 30.0 * BAR, 3.0 * BAR, 0.0, PARAMETERS) == (0.0,) * 10
    # line A above the supply: the P port's check valve holds, and the opening is the one that would pass
    # the demand at the smallest compensated drop; line B meters out through it
    line_A, line_B, tank, speed = SUPPLY + 5.0 * BAR, 30.0 * BAR, 3.0 * BAR, 50.0
    a, _, _, b, _, _, _, opening, throttling, supply = metering_flows(line_A, line_B, tank, speed, PARAMETERS)
    reference = series_orifice_flow(MINIMUM_COMPENSATED_DROP, COEFFICIENT_A, LAMINAR)[0]
    assert opening == pytest.approx(DISPLACEMENT * speed / reference, rel=1e-12) and 0.0 < opening < 1.0
    assert a == 0.0 and supply == 0.0
    out = series_orifice_flow(line_B - tank, COEFFICIENT_B, LAMINAR)[0]
    assert b == pytest.approx(-opening * out, rel=1e-12)
    assert throttling == pytest.approx(opening * out * (line_B - tank), rel=1e-12)


@pytest.mark.parametrize("line_A", [3.0 * BAR, 3.5 * BAR, SUPPLY])
def test_the_opening_goes_to_zero_with_the_demand_whatever_the_pressures(line_A):
    """No jump of the spool when the demand changes sign, even with no drop across edge A."""
    for speed in (1e-3, -1e-3):
        opening = metering_flows(line_A, 30.0 * BAR, 3.0 * BAR, speed, PARAMETERS)[7]
        assert abs(opening) < 1e-5


def standby_power(tank: float, supply: float = SUPPLY) -> float:
    """[W] the supply's electrical power delivering no flow at the supply pressure [Pa], written out from
    the docstrings' equations."""
    p = value

    rise = supply - tank
    speed = p("supply_pump_speed")
    multiplier = p("pump_leakage_multiplier")
    leakage = (
        (p("pump_internal_leakage_coefficient") + p("pump_external_leakage_coefficient")) * multiplier * rise
    )
    torque = (
        leakage * rise / speed
        + p("pump_viscous_friction_coefficient") * speed
        + p("pump_coulomb_friction_torque") * math.tanh(speed)
        # the pressure presses the sliding pairs at zero stroke too: C_f times K_V at full displacement
        + p("pump_pressure_friction_coefficient") * p("pump_displacement") * rise * math.tanh(speed)
    )
    motor = (
        torque * speed
        + p("motor_copper_loss_coefficient") * torque**2
        + p("motor_iron_loss_coefficient") * speed**2
        + p("motor_friction_torque") * speed
    )
    return motor / p("converter_efficiency") + p("converter_no_load_power")


def test_supply_powers_follow_the_pressure_compensated_pump():
    tank = 3.0 * BAR
    torque, friction, pressure_friction, leakage = supply_powers(2.0e-4, tank, PARAMETERS)
    speed = value("supply_pump_speed")
    assert torque * speed == pytest.approx(
        2.0e-4 * (SUPPLY - tank) + friction + pressure_friction + leakage, rel=1e-12
    )


def _output(model, name: str) -> float:
    return float(model.outputs[VALVE_OUTPUT_NAMES.index(name)])


def test_at_rest_the_circuit_stays_put_and_the_supply_draws_its_standby_power():
    model = ValveHydraulicsModel(initial=InitialState(pressure_pump_B=3.0e5, pressure_B=3.0e5))
    start = model.state[: circuit.STATE_COUNT].copy()
    for _ in range(500):
        model.step(1.0e-3, 0.0, True, 0.25, 0.0)
    assert np.max(np.abs(model.state[: circuit.PRESSURE_COUNT] - start[: circuit.PRESSURE_COUNT])) < 1.0  # Pa
    tank = float(model.state[circuit.PRESSURE_ACCUMULATOR])
    assert _output(model, "electrical_energy_input") == pytest.approx(0.5 * standby_power(tank), rel=1e-9)
    assert _output(model, "proportional_valve_throttling_energy") == 0.0
    assert _output(model, "proportional_valve_opening") == 0.0


@pytest.mark.parametrize("reference", [120.0, -120.0])
def test_the_hydraulics_energy_balance_closes_over_a_move(reference):
    """Drawn = drive, pump and valve losses + the cylinder's work + the change of the stored energy - the
    swept compression energy (energy_audit.py's balance, the proportional valve among the losses); and a
    valve-controlled drive recovers nothing, lowering included."""
    model = ValveHydraulicsModel(initial=InitialState(pressure_pump_B=3.0e5, pressure_B=3.0e5))
    stored_start = sum(_output(model, name) for name in STORED_ENERGY_NAMES)
    position, velocity = 0.25, 0.0
    for _ in range(300):
        model.step(1.0e-3, reference, True, position, velocity)
        position += velocity * 1.0e-3
        # the piston moves with the flow into chamber A, as a stiff load would let it
        velocity = _output(model, "motor_speed") * DISPLACEMENT / 0.0033
    audit = {name: _output(model, name) for name in AUDIT_NAMES}
    losses = (
        sum(
            audit[name]
            for name in AUDIT_NAMES
            if name.endswith(
                ("loss_energy", "load_energy", "friction_energy", "leakage_energy", "throttling_energy")
            )
        )
        + _output(model, "proportional_valve_throttling_energy")
        + audit["brake_resistor_energy"]
    )
    stored_change = (
        sum(_output(model, name) for name in STORED_ENERGY_NAMES)
        - stored_start
        + audit["rotor_kinetic_energy"]
    )
    residual = (
        audit["electrical_energy_input"]
        - audit["electrical_energy_recovered"]
        - losses
        - audit["cylinder_hydraulic_energy"]
        - stored_change
        + audit["swept_compression_energy"]
    )
    assert abs(audit["cylinder_hydraulic_energy"]) > 10.0  # the piston moved under load
    assert _output(model, "proportional_valve_throttling_energy") > 10.0
    assert abs(residual) <= 3e-7 * audit["electrical_energy_input"]
    assert audit["electrical_energy_recovered"] == 0.0 and audit["brake_resistor_energy"] == 0.0
    # the supply's drive pays the pump crane's drive terms: the no-load loss P_0 over the 0.3 s, the
    # pressure-dependent friction at p_S; its rotor turns at constant speed
    assert audit["converter_no_load_energy"] == pytest.approx(
        value("converter_no_load_power") * 0.3, rel=1e-9
    )
    assert audit["pump_pressure_friction_energy"] > 0.0
    assert audit["rotor_kinetic_energy"] == 0.0
    # every integral the valve crane books is counted above
    assert energy_audit.AUDIT_COUNT == len(AUDIT_NAMES) + 1

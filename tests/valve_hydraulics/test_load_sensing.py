"""The valve-controlled crane's load-sensing supply (fmus/hydraulics/load_sensing.py): p_S follows the load
pressure plus the margin, idles at its standby, stops at its cut-off, lags by tau_LS; the energy balance
closes and every loss grows, never shrinks.

Tolerances: in steady state p_S reaches its set point, less the lag's steady error r h / (e^(h / tau) - 1)
behind a set point ramping by r h a step, to 1 Pa (after 40 time constants the start's remainder is e^-40
of 50 bar, 2e-10 Pa; measured 1e-8 Pa lifting, 1.2e-3 Pa lowering, where the tank's pressure ramps and
the lag is 545 Pa); the lag against its closed form to 1e-9 relative (rounding over 200 steps); the energy
balance over a lift and a descent (the energy moved is the energy drawn, 1051 J; nothing is fed back) to
3e-7 of it, the constant-pressure crane's tolerance (measured 8.7e-8: the integrator's quadrature over
steps whose piston velocity jumps, as the constant-pressure crane's 6.0e-8).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.hydraulics import circuit
from fmus.hydraulics.energy_audit import AUDIT_NAMES, STORED_ENERGY_NAMES
from fmus.hydraulics.parameters import LOAD_SENSING_SUPPLY, default_parameters
from fmus.hydraulics.simulation import (
    SUPPLY_PRESSURE_NOW,
    VALVE_OUTPUT_NAMES,
    HydraulicsInputError,
    InitialState,
    ValveHydraulicsModel,
)
from tests.valve_hydraulics.test_valve_hydraulics import standby_power

BAR = 1.0e5
STEP = 1.0e-3
DEFAULTS = default_parameters()
MARGIN = DEFAULTS["load_sensing_margin"]
TIME_CONSTANT = DEFAULTS["load_sensing_time_constant"]
PISTON_AREA = DEFAULTS["piston_area"]
DISPLACEMENT = DEFAULTS["pump_displacement"]
LOSS_NAMES = tuple(
    name
    for name in (*AUDIT_NAMES, "proportional_valve_throttling_energy")
    if name.endswith(("loss_energy", "load_energy", "friction_energy", "leakage_energy", "throttling_energy"))
    or name == "brake_resistor_energy"
)


def load_sensing_model(**parameters: float) -> ValveHydraulicsModel:
    """The valve-controlled crane with a load-sensing supply, at rest with the load on chamber A."""
    return ValveHydraulicsModel(
        {"supply_mode": LOAD_SENSING_SUPPLY, **parameters},
        initial=InitialState(pressure_pump_B=3.0e5, pressure_B=3.0e5),
    )


def _output(model: ValveHydraulicsModel, name: str) -> float:
    return float(model.outputs[VALVE_OUTPUT_NAMES.index(name)])


def move(model: ValveHydraulicsModel, references, position: float = 0.25):
    """Step with each speed reference [rad/s] in turn, the piston following the flow into chamber A as a
    stiff load would let it; yield the count of steps done after each."""
    velocity = 0.0
    for count, reference in enumerate(references, start=1):
        model.step(STEP, reference, True, position, velocity)
        position += velocity * STEP
        velocity = _output(model, "motor_speed") * DISPLACEMENT / PISTON_AREA
        yield count


def test_at_rest_the_supply_idles_at_its_standby_a_margin_above_the_tank():
    model = load_sensing_model()
    tank = float(model.state[circuit.PRESSURE_ACCUMULATOR])
    assert model.supply_pressure == tank + MARGIN  # the spool centred: the load-sense port sees the tank
    assert _output(model, "pressure_supply") == tank + MARGIN  # the start's output, before any step
    for _ in range(500):
        model.step(STEP, 0.0, True, 0.25, 0.0)
    tank = float(model.state[circuit.PRESSURE_ACCUMULATOR])
    assert model.supply_pressure == pytest.approx(tank + MARGIN, abs=1.0)
    # the standby power: the constant-pressure supply's equations at p_S = p_T + dp_LS (23 bar, not 140)
    standby = standby_power(tank, tank + MARGIN)
    assert _output(model, "electrical_energy_input") == pytest.approx(0.5 * standby, rel=1e-9)
    assert standby < 0.99 * standby_power(tank)


def steady_lag_error(set_points: list[float]) -> float:
    """[Pa] how far the lag stays behind a set point that ramps as over the last 0.1 s: for p_set rising by
    r h a step, p_set - p_S settles at r h / (e^(h / tau) - 1) (about r tau)."""
    rate_per_step = (set_points[-1] - set_points[-101]) / 100.0
    return rate_per_step / math.expm1(STEP / TIME_CONSTANT)


def follow(references, position: float, meter_in_line: int) -> tuple[ValveHydraulicsModel, float, float]:
    """Run the references; return the model, the set point p_LS + dp_LS at the end and the lag's steady
    error, with p_LS the higher of the meter-in line's pressure and the tank's."""
    model = load_sensing_model()
    set_points = []
    for _ in move(model, references, position):
        y = model.state
        set_points.append(max(y[meter_in_line], y[circuit.PRESSURE_ACCUMULATOR]) + MARGIN)
    return model, set_points[-1], steady_lag_error(set_points)


@pytest.mark.parametrize("reference", [60.0, 150.0, 200.0])
def test_lifting_the_supply_holds_line_A_plus_the_margin(reference):
    """Line A is the meter-in line and the load pressure; 2 s is 40 time constants. (200 rad/s asks 19 l/min
    of the 23 l/min edge A passes fully open at the 20 bar margin.)"""
    model, set_point, lag = follow([reference] * 2000, 0.02, circuit.PRESSURE_PUMP_A)
    assert _output(model, "proportional_valve_opening") > 0.05  # the load-sense port fully connected
    assert model.state[circuit.PRESSURE_PUMP_A] > 40.0 * BAR  # the load's pressure, well above the standby
    assert abs(lag) < 10.0  # line A steady
    assert model.supply_pressure == pytest.approx(set_point - lag, abs=1.0)


def test_lowering_the_supply_holds_the_higher_of_line_B_and_the_tank_plus_the_margin():
    """The overrunning load drives the piston down, the rod side fills through the anti-cavitation check
    valves, and the tank (the accumulator) fills slowly: the set point ramps, and p_S lags it by r tau."""
    model, set_point, lag = follow([-150.0] * 2000, 0.25, circuit.PRESSURE_PUMP_B)
    assert _output(model, "proportional_valve_opening") < -0.05
    assert 100.0 < lag < 2000.0  # the tank's pressure rising, by 0.2-4 bar/s
    assert model.supply_pressure == pytest.approx(set_point - lag, abs=1.0)


def test_the_cut_off_caps_the_supply_pressure():
    cut_off = 60.0 * BAR  # below line A's 53 bar plus the 20 bar margin
    model = load_sensing_model(supply_pressure=cut_off)
    for _ in move(model, [150.0] * 2000, 0.02):
        pass
    assert model.state[circuit.PRESSURE_PUMP_A] + MARGIN > cut_off
    assert model.supply_pressure == pytest.approx(cut_off, abs=1.0e-6)


def test_the_supply_pressure_lags_its_set_point_by_the_time_constant():
    model = load_sensing_model()
    standby = model.supply_pressure
    model.state[SUPPLY_PRESSURE_NOW] = 100.0 * BAR  # as if the load had just been released
    for count in range(1, 201):
        model.step(STEP, 0.0, True, 0.25, 0.0)
        expected = standby + (100.0 * BAR - standby) * math.exp(-count * STEP / TIME_CONSTANT)
        assert model.supply_pressure == pytest.approx(expected, rel=1e-9)
        assert _output(model, "pressure_supply") == pytest.approx(expected, rel=1e-9)  # the FMU's output


def test_the_constant_pressure_supply_holds_its_pressure():
    model = ValveHydraulicsModel(initial=InitialState(pressure_pump_B=3.0e5, pressure_B=3.0e5))
    for _ in move(model, [150.0] * 100):
        assert model.supply_pressure == DEFAULTS["supply_pressure"]
        assert _output(model, "pressure_supply") == DEFAULTS["supply_pressure"]


def test_the_energy_balance_closes_and_every_loss_only_grows():
    """Over a lift and a descent: drawn = the losses + the cylinder's work + the stored change - the swept
    compression energy (as the constant-pressure crane's, tests/valve_hydraulics/test_valve_hydraulics.py),
    with p_S moving between steps; each loss's integral never falls within a step (every loss power >= 0)."""
    model = load_sensing_model()
    stored_start = sum(_output(model, name) for name in STORED_ENERGY_NAMES)
    previous = np.array([_output(model, name) for name in LOSS_NAMES])
    smallest_increase = np.inf
    pressures = []
    for count in move(model, [150.0] * 400 + [-150.0] * 400):
        if count == 400:
            lift_work = _output(model, "cylinder_hydraulic_energy")
        losses = np.array([_output(model, name) for name in LOSS_NAMES])
        smallest_increase = min(smallest_increase, float(np.min(losses - previous)))
        previous = losses
        pressures.append(model.supply_pressure)
    audit = {name: _output(model, name) for name in (*AUDIT_NAMES, *LOSS_NAMES)}
    stored_change = sum(_output(model, name) for name in STORED_ENERGY_NAMES) - stored_start
    residual = (
        audit["electrical_energy_input"]
        - audit["electrical_energy_recovered"]
        - sum(audit[name] for name in LOSS_NAMES)
        - audit["cylinder_hydraulic_energy"]
        - stored_change
        - audit["rotor_kinetic_energy"]
        + audit["swept_compression_energy"]
    )
    assert "converter_no_load_energy" in LOSS_NAMES and "pump_pressure_friction_energy" in LOSS_NAMES
    assert np.ptp(pressures) > 10.0 * BAR  # the supply pressure moved in the run
    assert lift_work > 10.0 and audit["cylinder_hydraulic_energy"] < lift_work - 5.0  # moved under load
    assert abs(residual) <= 3e-7 * audit["electrical_energy_input"]
    assert smallest_increase >= 0.0
    assert audit["electrical_energy_recovered"] == 0.0


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("supply_mode", 0.5, "supply_mode = 0.5 must be 0 (constant pressure) or 1 (load sensing)"),
        ("load_sensing_margin", 60.0e5, "load_sensing_margin = 6000000.0 is outside its allowed range"),
        ("load_sensing_time_constant", 0.0, "load_sensing_time_constant = 0.0 is outside its allowed range"),
    ],
)
def test_a_bad_supply_parameter_is_refused_by_name(name, value, message):
    with pytest.raises(HydraulicsInputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        ValveHydraulicsModel({name: value})

"""The energy audit of the hydraulics (docs/hydraulics.md, "Energy audit"): the balance from the supply to
the piston closes, the stored energies are the integrals of p dm, and the pump's leakage loss is K_L dp^2.

Tolerances: the balance within 1e-7 of the energy drawn on a driven cycle (measured 1.8e-8, 2.4e-5 J of
1322 J, the integrator's accuracy; 1.5e-8 at eta_p = 0.9); the drive's chain, an identity at every stage,
to 1e-9; the stored energies' slopes within 1e-6 of p C by central differences; the leakage loss of one
1 ms step within 1 % of h K_L dp^2 (the line's pressure falls by well under 1 % in it).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.hydraulics import pump
from fmus.hydraulics.accumulator import (
    accumulator_capacitance,
    accumulator_stored_energy,
    accumulator_stored_oil,
)
from fmus.hydraulics.chambers import compression_energy_density, oil_capacitance, oil_compression
from fmus.hydraulics.equilibrium import equilibrium_state
from fmus.hydraulics.parameters import parameter_array, parameter_index
from fmus.hydraulics.simulation import OUTPUT_NAMES, HydraulicsModel, InitialState

HOLDING_FORCE = 23370.0  # [N] the crane's rest force at theta1 = -0.3 rad
START_POSITION = 0.25  # [m]
STEP = 1.0e-3  # [s]


def _driven_cycle_trace(overrides: dict[str, float] | None = None, duration: float = 1.5) -> np.ndarray:
    """Every output after each 1 ms step of a cycle (rows; the first the start): the motor speed a sine of
    200 rad/s over 1.5 s, half lifting and half lowering the holding force, the piston moving with 98 % of
    the flow the pump passes, K_V omega eta_p while it lifts and K_V omega (2 - eta_p) while the load drives
    it as a motor (so that the pressures swing), the POCVs open."""
    parameters = parameter_array(overrides)
    efficiency = float(parameters[parameter_index("pump_volumetric_efficiency")])
    model = HydraulicsModel(
        overrides, equilibrium_state(parameters, HOLDING_FORCE, START_POSITION, 3.0e5, True)
    )
    rows = [model.outputs.copy()]
    position = START_POSITION
    for k in range(round(duration / STEP)):
        reference = 200.0 * math.sin(2.0 * math.pi * k * STEP / 1.5)
        passed = efficiency if reference >= 0.0 else 2.0 - efficiency
        velocity = 0.98 * passed * 1.6e-6 * reference / 0.0033
        model.step(STEP, reference, True, position, velocity)
        position += velocity * STEP
        rows.append(model.outputs.copy())
    return np.array(rows)


def _driven_cycle(overrides: dict[str, float] | None = None, duration: float = 1.5) -> dict[str, float]:
    """Changes of every output over the cycle of :func:`_driven_cycle_trace`."""
    trace = _driven_cycle_trace(overrides, duration)
    return dict(zip(OUTPUT_NAMES, (trace[-1] - trace[0]).tolist(), strict=True))


def _circuit_residual(change: dict[str, float]) -> float:
    """K_V dp omega less every loss (the seals' too), the rod's work and the stored energy's change, plus
    P_swept."""
    shaft = change["motor_energy_delivered"] - change["motor_energy_recovered"]
    throttling = sum(value for name, value in change.items() if name.endswith("_throttling_energy"))
    return (
        shaft
        - change["pump_leakage_energy"]
        - throttling
        - change["cylinder_hydraulic_energy"]
        - change["seal_friction_energy"]
        + change["swept_compression_energy"]
        - change["oil_compression_energy"]
        - change["accumulator_energy"]
    )


@pytest.fixture(scope="module")
def cycle():
    return _driven_cycle()


def test_the_circuits_balance_closes_on_a_driven_cycle(cycle):
    drawn = cycle["electrical_energy_input"]
    assert drawn > 1000.0 and cycle["electrical_energy_recovered"] > 0.3 * drawn  # it drives and brakes
    assert abs(cycle["oil_compression_energy"]) > 10.0  # the pressures swing: the stored energy counts
    assert abs(_circuit_residual(cycle)) <= 1e-7 * drawn


def test_the_drive_passes_the_shaft_power_plus_its_losses(cycle):
    shaft = cycle["motor_energy_delivered"] - cycle["motor_energy_recovered"]
    supply = (
        cycle["electrical_energy_input"]
        - cycle["electrical_energy_recovered"]
        - cycle["brake_resistor_energy"]
    )
    losses = (
        cycle["motor_loss_energy"]
        + cycle["converter_loss_energy"]
        + cycle["converter_no_load_energy"]
        + cycle["pump_friction_energy"]
        + cycle["pump_pressure_friction_energy"]
    )
    rotor = cycle["rotor_kinetic_energy"]  # what accelerated the rotor, less what its braking gave back
    assert supply == pytest.approx(shaft + losses + rotor, rel=1e-9, abs=1e-9)
    assert cycle["converter_no_load_energy"] == pytest.approx(30.0 * 1.5, rel=1e-12)  # P_0 over 1.5 s
    for name in (
        "motor_loss_energy",
        "converter_loss_energy",
        "pump_friction_energy",
        "pump_pressure_friction_energy",
        "pump_leakage_energy",
    ):
        assert cycle[name] > 0.0, name


def test_the_rotors_kinetic_energy_is_half_J_omega_squared():
    """The integral of J_rotor alpha omega at the stages against J_rotor omega^2 / 2 after every step of the
    driven cycle: within 0.5 % of the largest kinetic energy (measured 0.37 %, 0.22 J of 60 J: the two-stage
    quadrature over the drive's 754 rad/s response inside each 1 ms step), and without a rotor nothing."""
    trace = _driven_cycle_trace()
    column = {name: trace[:, position] for position, name in enumerate(OUTPUT_NAMES)}
    kinetic = 0.5 * 3.0e-3 * column["motor_speed"] ** 2
    assert kinetic.max() == pytest.approx(0.5 * 3.0e-3 * 200.0**2, rel=1e-3)
    booked = column["rotor_kinetic_energy"] - column["rotor_kinetic_energy"][0]
    assert np.max(np.abs(booked - kinetic)) <= 5e-3 * kinetic.max()
    without = _driven_cycle({"drive_rotor_inertia": 0.0}, duration=0.3)
    assert without["rotor_kinetic_energy"] == 0.0


def test_without_regeneration_the_braking_energy_goes_to_the_brake_resistor(cycle):
    burnt = _driven_cycle({"drive_regeneration_share": 0.0})
    assert burnt["electrical_energy_recovered"] == 0.0
    assert burnt["brake_resistor_energy"] == pytest.approx(cycle["electrical_energy_recovered"], rel=1e-12)
    assert burnt["electrical_energy_input"] == cycle["electrical_energy_input"]  # the motion is the same


@pytest.mark.parametrize(
    "gamma", [1.4, 1.0]
)  # the closed form (and Gauss-Legendre above the cap); isothermal
@pytest.mark.parametrize("pressure", [-0.5e5, 2.0e5, 30.0e5, 75.0e5, 150.0e5, 250.0e5])
def test_the_stored_energies_are_the_integrals_of_p_dm(pressure, gamma):
    parameters = parameter_array({"gas_adiabatic_exponent": gamma})
    delta = 1.0  # [Pa]

    def slope(function):
        return (function(pressure + delta, parameters) - function(pressure - delta, parameters)) / (2 * delta)

    capacitance = oil_capacitance(1.0, pressure, parameters)[0]
    assert slope(oil_compression) == pytest.approx(capacitance, rel=1e-6)
    assert slope(compression_energy_density) == pytest.approx(pressure * capacitance, rel=1e-6, abs=1e-9)
    accumulator = accumulator_capacitance(pressure, parameters)[0]
    assert slope(accumulator_stored_oil) == pytest.approx(accumulator, rel=1e-6)
    assert slope(accumulator_stored_energy) == pytest.approx(pressure * accumulator, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("multiplier", [1.0, 2.5, 6.35])
def test_the_leakage_loss_grows_with_the_multiplier_as_K_L_dp_squared(multiplier):
    """POCVs closed, motor at rest, 100 bar in pump line A: the pump's loss is its leakage, K_L dp^2."""
    overrides = {"pump_leakage_multiplier": multiplier}
    parameters = parameter_array(overrides)
    line, low = 100.0e5, 3.0e5
    initial = InitialState(120.0e5, low, line, low, low, low, 0.0, 0.0)  # the POCVs hold p_A above the line
    model = HydraulicsModel(overrides, initial)
    model.step(STEP, 0.0, False, 0.25, 0.0)
    internal = pump.internal_leakage_coefficient(parameters)
    external = pump.external_leakage_coefficient(parameters)
    assert internal == pytest.approx(multiplier * 2.03e-13) and external == pytest.approx(
        multiplier * 3.96e-14
    )
    expected = STEP * (internal + external) * (line - low) ** 2
    assert model.output("pump_leakage_energy") == pytest.approx(expected, rel=1e-2)
    # nothing else moves: no shaft power, no throttling, no cylinder work; the line's stored energy pays
    assert model.output("motor_energy_delivered") == 0.0 == model.output("motor_energy_recovered")
    # the motor at rest still holds the pump's torque: the drive draws its copper losses and the converter
    # its no-load loss
    holding = (
        model.output("motor_loss_energy")
        + model.output("converter_loss_energy")
        + model.output("converter_no_load_energy")
    )
    assert model.output("converter_no_load_energy") == pytest.approx(30.0 * STEP, rel=1e-12)
    assert model.output("electrical_energy_input") == pytest.approx(holding, rel=1e-12)
    assert model.output("pocv_throttling_energy") == 0.0
    assert model.output("cylinder_hydraulic_energy") == 0.0


def test_the_audit_does_not_feed_back_into_the_circuit():
    """Changing every loss parameter leaves the pressures and the motion bit for bit."""
    nominal = _driven_cycle(duration=0.3)
    lossy = _driven_cycle(
        {
            "pump_viscous_friction_coefficient": 0.01,
            "pump_coulomb_friction_torque": 2.0,
            "motor_copper_loss_coefficient": 3.0,
            "motor_iron_loss_coefficient": 1e-3,
            "motor_friction_torque": 0.2,
            "converter_efficiency": 0.9,
            "drive_regeneration_share": 0.5,
            "converter_no_load_power": 200.0,
            "pump_pressure_friction_coefficient": 0.1,
            "drive_rotor_inertia": 0.02,
        },
        duration=0.3,
    )
    for name in ("cylinder_force", "pressure_A", "pressure_pump_A", "pressure_accumulator", "motor_speed"):
        assert np.float64(lossy[name]).tobytes() == np.float64(nominal[name]).tobytes(), name
    assert lossy["electrical_energy_input"] > nominal["electrical_energy_input"]


def test_below_unit_volumetric_efficiency_the_pump_loses_energy_as_a_motor_too():
    """eta_p = 0.9 on the driven cycle: while the load drives the pump as a motor (omega < 0 against
    p_PA > p_PB) the volumetric loss is (1 - eta_p) K_V |omega| (p_PA - p_PB) >= 0 as while it pumps, so
    the leakage energy never falls from one step to the next, and the balance still closes."""
    trace = _driven_cycle_trace({"pump_volumetric_efficiency": 0.9})
    column = {name: trace[:, position] for position, name in enumerate(OUTPUT_NAMES)}
    speed = column["motor_speed"]
    difference = column["pressure_pump_A"] - column["pressure_pump_B"]
    motoring = (speed < -50.0) & (difference > 20.0e5)
    assert motoring.sum() > 300  # the load drove the pump for over 0.3 s
    increments = np.diff(column["pump_leakage_energy"])
    assert increments.min() >= 0.0
    # while motoring, each step's leakage is at least the volumetric loss written out (the laminar
    # leakage adds to it): 0.1 K_V |omega| dp at the step's end values, within the 1 % the speed and
    # pressure change over 1 ms
    steps = np.flatnonzero(motoring[1:]) + 1
    volumetric = 0.1 * 1.6e-6 * np.abs(speed[steps]) * difference[steps] * STEP
    assert np.all(increments[steps - 1] >= 0.99 * volumetric)
    change = dict(zip(OUTPUT_NAMES, (trace[-1] - trace[0]).tolist(), strict=True))
    assert abs(_circuit_residual(change)) <= 1e-7 * change["electrical_energy_input"]

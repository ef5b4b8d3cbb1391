"""The loss models of the energy audit checked against equations written out here, not taken from the code
(docs/hydraulics.md, "Energy audit"): a loss that closes the balance by construction cannot show an error in
the balance's residual, so each is held to its own physics.

* The drive (electric_drive.py) at operating points in all four quadrants (motoring and generating, both
  speed signs): the motor's copper, iron and friction losses, the converter's loss and the power at the
  drive input from the motor and converter equations, each loss >= 0, and the braking power split by the
  regeneration share. Exact to rounding: rel 1e-12.
* The pump (pump.py) in all four quadrants through the audit (energy_audit.accumulate_audit): its friction
  loss B_p omega^2 + T_c,p |omega| and its volumetric loss as the shaft's hydraulic power K_V dp omega less
  the hydraulic power its ports deliver with the flows of section 4.2.1 and eq 6.14 (K_V omega eta_p while
  pumping, K_V omega (2 - eta_p) while the load drives it as a motor); the valve-controlled crane's supply
  pump likewise (its shaft power is the delivered power plus its losses, the pressure-dependent friction at
  its full displacement among them), and its drive through the audit with the same terms as the pump
  crane's (the no-load loss, the rotor, at the supply's constant speed J_rotor alpha = 0). rel 1e-12.
* Over random states (a seeded generator: the same 4000 states every run) of both cranes with every loss
  parameter drawn from its declared range: every loss rate of the audit is >= 0 (the seals' friction too,
  with the piston moving and within the seals' band).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.hydraulics.circuit import STATE_COUNT
from fmus.hydraulics.electric_drive import drive_powers, no_load_power, supply_split
from fmus.hydraulics.energy_audit import (
    AUDIT_COUNT,
    AUDIT_NAMES,
    VALVE_AUDIT_NAMES,
    accumulate_audit,
)
from fmus.hydraulics.parameters import (
    PARAMETERS,
    VALVE_CONTROL_PARAMETERS,
    parameter_array,
)
from fmus.hydraulics.proportional_valve import supply_powers, valve_operating_point

BAR = 1.0e5
DRIVE = {  # away from the defaults, so that a coefficient applied to the wrong term shows
    "motor_copper_loss_coefficient": 1.3,
    "motor_iron_loss_coefficient": 4.0e-4,
    "motor_friction_torque": 0.07,
    "converter_efficiency": 0.9,
    "drive_regeneration_share": 0.6,
    "converter_no_load_power": 45.0,
}
PUMP = {
    "pump_volumetric_efficiency": 0.9,
    "pump_viscous_friction_coefficient": 2.0e-3,
    "pump_coulomb_friction_torque": 0.7,
    "pump_internal_leakage_coefficient": 3.0e-13,
    "pump_external_leakage_coefficient": 5.0e-14,
    "pump_leakage_multiplier": 1.5,
    "pump_pressure_friction_coefficient": 0.03,
    "drive_rotor_inertia": 4.0e-3,
}
AUDIT = {name: position for position, name in enumerate((*AUDIT_NAMES, *VALVE_AUDIT_NAMES))}
LOSSES = (
    "brake_resistor_energy",
    "motor_loss_energy",
    "converter_loss_energy",
    "pump_friction_energy",
    "pump_leakage_energy",
    "pocv_throttling_energy",
    "check_valve_throttling_energy",
    "relief_valve_throttling_energy",
    "orifice_throttling_energy",
    "directional_valve_throttling_energy",
    "proportional_valve_throttling_energy",
    "seal_friction_energy",
    "converter_no_load_energy",
    "pump_pressure_friction_energy",
)
"""The audit's loss integrals: each one's rate must be >= 0 at every state."""


def expected_drive(
    torque: float, speed: float, values: dict[str, float], no_load: float = 0.0
) -> dict[str, float]:
    """The drive's powers [W] for the shaft torque [N m] at the speed [rad/s], from the motor's loss
    separation (copper ~ T^2, iron ~ omega^2, bearing friction ~ |omega|), a converter that passes eta_c
    of what goes through it in either direction, and its no-load loss ``no_load`` [W] drawn besides (paid
    from the braking power first)."""
    motor_loss = (
        values["motor_copper_loss_coefficient"] * torque**2
        + values["motor_iron_loss_coefficient"] * speed**2
        + values["motor_friction_torque"] * abs(speed)
    )
    mechanical = torque * speed  # > 0: the motor drives the pump
    efficiency = values["converter_efficiency"]
    if mechanical + motor_loss >= 0.0:  # the converter feeds the motor from the supply
        terminals = mechanical + motor_loss
        converter_input = terminals / efficiency
        converter_loss = converter_input - terminals
    else:  # the motor generates: it gives |T omega| less its losses to the converter
        terminals = -mechanical - motor_loss
        converter_input = -efficiency * terminals
        converter_loss = terminals + converter_input
    supply = converter_input + no_load
    drawn = max(supply, 0.0)
    braking = max(-supply, 0.0)
    fed_back = values["drive_regeneration_share"] * braking
    burnt = braking - fed_back
    return {
        "drawn": drawn,
        "fed_back": fed_back,
        "burnt": burnt,
        "motor_loss": motor_loss,
        "converter_loss": converter_loss,
    }


@pytest.mark.parametrize(
    "torque, speed",
    [
        (10.0, 200.0),  # motoring, forward (lifting)
        (-10.0, 200.0),  # generating, forward
        (-10.0, -200.0),  # motoring, backward
        (10.0, -200.0),  # generating, backward (lowering: the load drives the pump)
        (11.5, 0.0),  # holding: copper losses only
        (-0.05, 25.0),  # generating less than the motor loses: the converter feeds the difference
    ],
)
def test_the_drive_follows_the_motor_and_converter_equations(torque, speed):
    parameters = parameter_array(DRIVE)
    supply, motor_loss, converter_loss = drive_powers(torque, speed, parameters)
    drawn, fed_back, burnt = supply_split(supply, parameters)
    expected = expected_drive(torque, speed, DRIVE)
    assert motor_loss == pytest.approx(expected["motor_loss"], rel=1e-12)
    assert converter_loss == pytest.approx(expected["converter_loss"], rel=1e-12)
    assert drawn == pytest.approx(expected["drawn"], rel=1e-12)
    assert fed_back == pytest.approx(expected["fed_back"], rel=1e-12)
    assert burnt == pytest.approx(expected["burnt"], rel=1e-12)
    for value in (motor_loss, converter_loss, drawn, fed_back, burnt):
        assert value >= 0.0


def _pump_state(speed: float, pressure_pump_A: float, pressure_pump_B: float) -> np.ndarray:
    """A state of the circuit with the given pump lines (the chambers 5 bar above them, the accumulator and
    the pilot volume at 2 bar, the 3/2 spool closed)."""
    y = np.zeros(STATE_COUNT)
    y[:6] = (
        pressure_pump_A + 5 * BAR,
        pressure_pump_B + 5 * BAR,
        pressure_pump_A,
        pressure_pump_B,
        2 * BAR,
        2 * BAR,
    )
    return y


@pytest.mark.parametrize(
    "speed, pressure_pump_A, pressure_pump_B",
    [
        (200.0, 80 * BAR, 3 * BAR),  # pumping into line A (lifting)
        (-200.0, 80 * BAR, 3 * BAR),  # the load drives the pump as a motor (lowering)
        (-200.0, 3 * BAR, 30 * BAR),  # pumping into line B
        (200.0, 3 * BAR, 30 * BAR),  # driven as a motor from line B
    ],
)
def test_the_pump_loses_its_friction_and_volumetric_losses_in_every_quadrant(
    speed, pressure_pump_A, pressure_pump_B
):
    values = {**DRIVE, **PUMP}
    parameters = parameter_array(values)
    y = _pump_state(speed, pressure_pump_A, pressure_pump_B)
    audit = np.zeros(AUDIT_COUNT)
    acceleration = -4000.0  # [rad/s^2] the rotor slowing down (speeding up when omega < 0)
    accumulate_audit(audit, 1.0, y, speed, acceleration, 0.0, parameters)

    displacement = 1.6e-6
    efficiency = values["pump_volumetric_efficiency"]
    difference = pressure_pump_A - pressure_pump_B
    accumulator = y[4]
    # |omega| = 200 rad/s: tanh(omega / 1 rad/s) is 1 to rounding
    friction = values["pump_viscous_friction_coefficient"] * speed**2 + values[
        "pump_coulomb_friction_torque"
    ] * abs(speed)
    # the pressure presses the sliding pairs: C_f times the ideal torque K_V |dp|, against the motion
    pressure_friction = (
        values["pump_pressure_friction_coefficient"] * displacement * abs(difference) * abs(speed)
    )
    pumping = speed * difference > 0.0
    passed = displacement * speed * (efficiency if pumping else 2.0 - efficiency)  # B -> A through the pump
    internal = values["pump_internal_leakage_coefficient"] * values["pump_leakage_multiplier"] * difference
    external_A = (
        values["pump_external_leakage_coefficient"]
        * values["pump_leakage_multiplier"]
        * (pressure_pump_A - accumulator)
    )
    external_B = (
        values["pump_external_leakage_coefficient"]
        * values["pump_leakage_multiplier"]
        * (pressure_pump_B - accumulator)
    )
    delivered = (
        (passed - internal - external_A) * pressure_pump_A
        + (-passed + internal - external_B) * pressure_pump_B
        + (external_A + external_B) * accumulator
    )
    volumetric = displacement * difference * speed - delivered
    assert audit[AUDIT["pump_friction_energy"]] == pytest.approx(friction, rel=1e-12)
    assert audit[AUDIT["pump_leakage_energy"]] == pytest.approx(volumetric, rel=1e-12)
    assert audit[AUDIT["pump_pressure_friction_energy"]] == pytest.approx(pressure_friction, rel=1e-12)
    assert friction > 0.0 and volumetric > 0.0 and pressure_friction > 0.0

    # the rotor's kinetic energy changes by J_rotor alpha omega
    inertia = values["drive_rotor_inertia"] * acceleration
    assert audit[AUDIT["rotor_kinetic_energy"]] == pytest.approx(inertia * speed, rel=1e-12)
    # the drive turns the pump's whole shaft torque, K_V dp plus both friction torques, and accelerates the
    # rotor: J_rotor alpha
    torque = displacement * difference + (friction + pressure_friction) / speed + inertia
    expected = expected_drive(torque, speed, values, values["converter_no_load_power"])
    assert audit[AUDIT["motor_loss_energy"]] == pytest.approx(expected["motor_loss"], rel=1e-12)
    assert audit[AUDIT["converter_loss_energy"]] == pytest.approx(expected["converter_loss"], rel=1e-12)
    assert audit[AUDIT["electrical_energy_input"]] == pytest.approx(expected["drawn"], rel=1e-12, abs=0.0)
    assert audit[AUDIT["electrical_energy_recovered"]] == pytest.approx(expected["fed_back"], rel=1e-12)
    assert audit[AUDIT["brake_resistor_energy"]] == pytest.approx(expected["burnt"], rel=1e-12)
    assert audit[AUDIT["converter_no_load_energy"]] == values["converter_no_load_power"]


@pytest.mark.parametrize(
    "speed, difference",
    [
        (0.5, 150 * BAR),  # the hold: a creeping pump against the load's pressure
        (-0.5, 150 * BAR),  # creeping backwards against it
        (2.0, -40 * BAR),  # building up pressure in line B
        (0.0, 150 * BAR),  # at rest: no motion, no loss
    ],
)
def test_the_pressure_dependent_friction_does_not_fall_with_the_speed(speed, difference):
    """C_f K_V |dp| tanh(omega / 1 rad/s) |omega|, written out at low speed (where tanh is not 1)."""
    values = {**DRIVE, **PUMP}
    parameters = parameter_array(values)
    y = _pump_state(speed, 3 * BAR + max(difference, 0.0), 3 * BAR + max(-difference, 0.0))
    audit = np.zeros(AUDIT_COUNT)
    accumulate_audit(audit, 1.0, y, speed, 0.0, 0.0, parameters)
    torque = values["pump_pressure_friction_coefficient"] * 1.6e-6 * abs(difference) * math.tanh(speed / 1.0)
    expected = torque * speed
    assert audit[AUDIT["pump_pressure_friction_energy"]] == pytest.approx(expected, rel=1e-12, abs=0.0)
    assert audit[AUDIT["pump_pressure_friction_energy"]] >= 0.0
    if speed != 0.0:
        # at low speed it is of the size of the speed-independent T_c,p, far above the viscous part
        coulomb = values["pump_coulomb_friction_torque"] * abs(math.tanh(speed))
        viscous = values["pump_viscous_friction_coefficient"] * abs(speed)
        assert abs(torque) > 0.2 * coulomb and abs(torque) > 10.0 * viscous


@pytest.mark.parametrize(
    "torque, speed",
    [
        (0.0, 0.0),  # at rest, no torque: the no-load loss alone is drawn
        (10.0, 200.0),  # motoring: drawn on top of the converter's input
        (-10.0, 200.0),  # generating 2 kW: paid from the braking power
        (-0.5, 50.0),  # generating less than the no-load loss: the supply makes up the rest
    ],
)
def test_the_enabled_converter_draws_its_no_load_loss_besides(torque, speed):
    parameters = parameter_array(DRIVE)
    no_load = DRIVE["converter_no_load_power"]
    supply = drive_powers(torque, speed, parameters)[0] + no_load_power(parameters)
    drawn, fed_back, burnt = supply_split(supply, parameters)
    expected = expected_drive(torque, speed, DRIVE, no_load)
    assert no_load_power(parameters) == no_load
    assert drawn == pytest.approx(expected["drawn"], rel=1e-12, abs=1e-12)
    assert fed_back == pytest.approx(expected["fed_back"], rel=1e-12, abs=1e-12)
    assert burnt == pytest.approx(expected["burnt"], rel=1e-12, abs=1e-12)
    without = expected_drive(torque, speed, DRIVE)
    # the no-load loss is drawn in full or taken from the braking power in full
    assert (drawn - without["drawn"]) - (fed_back + burnt - without["fed_back"] - without["burnt"]) == (
        pytest.approx(no_load, rel=1e-12)
    )


@pytest.mark.parametrize("supply_flow", [0.0, 1.0e-4, 4.0e-4])  # at zero stroke, 6 and 24 l/min
def test_the_supply_pump_needs_the_delivered_power_plus_its_losses(supply_flow):
    values = {**PUMP, "line_supply": 1.0, "supply_pressure": 160 * BAR}
    parameters = parameter_array(values)
    tank = 2 * BAR
    torque, friction, pressure_friction, volumetric = supply_powers(supply_flow, tank, parameters)
    speed = 3000.0 * 2.0 * math.pi / 60.0
    rise = values["supply_pressure"] - tank
    leakage = (
        (values["pump_internal_leakage_coefficient"] + values["pump_external_leakage_coefficient"])
        * values["pump_leakage_multiplier"]
        * rise
    )
    expected_friction = (
        values["pump_viscous_friction_coefficient"] * speed**2
        + values["pump_coulomb_friction_torque"] * speed
    )
    # C_f K_V |p_S - p_T| omega_S: the full displacement's, at zero stroke too (tanh(314) is 1 to rounding)
    expected_pressure_friction = values["pump_pressure_friction_coefficient"] * 1.6e-6 * rise * speed
    assert friction == pytest.approx(expected_friction, rel=1e-12)
    assert pressure_friction == pytest.approx(expected_pressure_friction, rel=1e-12)
    assert volumetric == pytest.approx(leakage * rise, rel=1e-12)
    assert torque * speed == pytest.approx(
        supply_flow * rise + expected_friction + expected_pressure_friction + leakage * rise, rel=1e-12
    )
    assert friction > 0.0 and volumetric > 0.0 and pressure_friction > 0.0


@pytest.mark.parametrize(
    "speed, pressure_pump_A, pressure_pump_B, supply_pressure",
    [
        (0.0, 80 * BAR, 3 * BAR, 140 * BAR),  # holding: no demand, the supply at its standby flow
        (200.0, 80 * BAR, 3 * BAR, 140 * BAR),  # lifting from the 140 bar supply
        (-200.0, 80 * BAR, 3 * BAR, 140 * BAR),  # lowering: the supply fills the rod side
        (150.0, 80 * BAR, 3 * BAR, 100 * BAR),  # lifting from a load-sensing supply 20 bar above line A
    ],
)
def test_the_supply_drive_pays_the_pump_cranes_drive_terms(
    speed, pressure_pump_A, pressure_pump_B, supply_pressure
):
    """The valve-controlled crane's supply through the audit: the drive turns the supply pump's torque
    (delivered and leaked flow times p_S - p_T over omega_S, both friction torques) at the constant omega_S
    and draws its no-load loss besides; the rotor needs no torque at constant speed."""
    values = {**DRIVE, **PUMP, "line_supply": 1.0, "supply_pressure": supply_pressure}
    parameters = parameter_array(values)
    y = _pump_state(speed, pressure_pump_A, pressure_pump_B)
    audit = np.zeros(AUDIT_COUNT)
    accumulate_audit(audit, 1.0, y, speed, -4000.0, 0.0, parameters)

    tank = y[4]
    supply_flow = valve_operating_point(pressure_pump_A, pressure_pump_B, tank, speed, parameters)[2]
    supply_speed = 3000.0 * 2.0 * math.pi / 60.0
    rise = supply_pressure - tank
    leakage = (
        (values["pump_internal_leakage_coefficient"] + values["pump_external_leakage_coefficient"])
        * values["pump_leakage_multiplier"]
        * rise
    )
    friction = (
        values["pump_viscous_friction_coefficient"] * supply_speed + values["pump_coulomb_friction_torque"]
    )
    pressure_friction = values["pump_pressure_friction_coefficient"] * 1.6e-6 * rise
    torque = (supply_flow + leakage) * rise / supply_speed + friction + pressure_friction
    expected = expected_drive(torque, supply_speed, values, values["converter_no_load_power"])
    assert audit[AUDIT["converter_no_load_energy"]] == values["converter_no_load_power"]
    assert audit[AUDIT["pump_friction_energy"]] == pytest.approx(friction * supply_speed, rel=1e-12)
    assert audit[AUDIT["pump_pressure_friction_energy"]] == pytest.approx(
        pressure_friction * supply_speed, rel=1e-12
    )
    assert audit[AUDIT["pump_leakage_energy"]] == pytest.approx(leakage * rise, rel=1e-12)
    assert audit[AUDIT["rotor_kinetic_energy"]] == 0.0  # whatever the flow demand's acceleration
    assert audit[AUDIT["motor_loss_energy"]] == pytest.approx(expected["motor_loss"], rel=1e-12)
    assert audit[AUDIT["converter_loss_energy"]] == pytest.approx(expected["converter_loss"], rel=1e-12)
    assert audit[AUDIT["electrical_energy_input"]] == pytest.approx(expected["drawn"], rel=1e-12)
    assert audit[AUDIT["electrical_energy_recovered"]] == 0.0 and audit[AUDIT["brake_resistor_energy"]] == 0.0
    assert (supply_flow > 0.0) == (speed != 0.0)


LOSS_PARAMETERS = (
    "pump_volumetric_efficiency",
    "pump_internal_leakage_coefficient",
    "pump_external_leakage_coefficient",
    "pump_leakage_multiplier",
    "pump_viscous_friction_coefficient",
    "pump_coulomb_friction_torque",
    "motor_copper_loss_coefficient",
    "motor_iron_loss_coefficient",
    "motor_friction_torque",
    "converter_efficiency",
    "drive_regeneration_share",
    "seal_friction_preload",
    "seal_friction_coefficient_A",
    "seal_friction_coefficient_B",
    "seal_friction_threshold_velocity",
    "converter_no_load_power",
    "pump_pressure_friction_coefficient",
    "drive_rotor_inertia",
)
SPECS = {spec.name: spec for spec in (*PARAMETERS, *VALVE_CONTROL_PARAMETERS)}


@pytest.mark.parametrize("line_supply", [0.0, 1.0])  # the pump-controlled crane, the valve-controlled one
def test_every_loss_rate_is_non_negative_at_random_states(line_supply):
    """4000 states: pressures from the cavitation floor to 300 bar at each node, the spool anywhere, the
    speed within +-3000 rpm, the piston within +-0.2 m/s and within the seals' band, and every loss parameter
    (and the supply pressure) uniform in its declared range."""
    generator = np.random.default_rng(34)
    speed_limit = SPECS["motor_speed_limit"].default
    acceleration_limit = SPECS["motor_acceleration_limit"].default
    for _ in range(2000):
        values = {
            name: generator.uniform(SPECS[name].minimum, SPECS[name].maximum) for name in LOSS_PARAMETERS
        }
        values["line_supply"] = line_supply
        if line_supply:
            values["supply_pressure"] = generator.uniform(
                SPECS["supply_pressure"].minimum, SPECS["supply_pressure"].maximum
            )
        parameters = parameter_array(values)
        y = np.empty(STATE_COUNT)
        y[:6] = generator.uniform(-1 * BAR, 300 * BAR, size=6)
        y[6] = generator.uniform(0.0, 1.0)
        band = values["seal_friction_threshold_velocity"]
        velocities = (generator.uniform(-0.2, 0.2), generator.uniform(-band, band))
        for speed, velocity in zip(
            (generator.uniform(-speed_limit, speed_limit), 0.0), velocities, strict=True
        ):
            audit = np.zeros(AUDIT_COUNT)
            acceleration = generator.uniform(-acceleration_limit, acceleration_limit)
            accumulate_audit(audit, 1.0, y, speed, acceleration, velocity, parameters)
            for name in LOSSES:
                assert audit[AUDIT[name]] >= 0.0, (name, values, y.tolist(), speed)
            if line_supply:  # the supply's drive pays its no-load loss; its rotor turns at constant speed
                assert audit[AUDIT["converter_no_load_energy"]] == values["converter_no_load_power"]
                assert audit[AUDIT["rotor_kinetic_energy"]] == 0.0
            assert audit[AUDIT["electrical_energy_input"]] >= 0.0
            assert audit[AUDIT["electrical_energy_recovered"]] >= 0.0

"""Where the energy goes: the power of every loss of the drive, the pump and the valves, integrated.

From the supply to the piston the power passes through the drive (electric_drive.py), the pump's shaft, its
hydro-mechanical and volumetric losses (pump.py), the oil volumes, which store compression energy
(chambers.py, accumulator.py), and the valves, which throttle it (circuit.throttling_powers), to the piston:

    P_in = P_0 + P_motor,loss + P_converter,loss + J_rotor alpha omega + (T_loss + T_loss,p) omega
           + K_V (p_PA - p_PB) omega
    K_V (p_PA - p_PB) omega = P_leakage + P_throttling + F_s xdot + F_rod xdot + dE/dt - P_swept

with the converter's no-load loss P_0 (electric_drive.py), the power J_rotor alpha omega = d/dt (J_rotor
omega^2 / 2) that accelerates the rotor (motor.py; its integral, the rotor's kinetic energy, is a stored
energy of the balance) and the pump's pressure-dependent friction T_loss,p (pump.py); the pump's volumetric
loss P_leakage = Q_v (p_PA - p_PB) + Q_int (p_PA - p_PB) + sum_i Q_ext,i (p_i - p_acc) (Q_v the loss flow of
eta_p, pump.volumetric_loss_flow; each term >= 0), F_cyl = p_A A_p - p_B A_r (eq 4.28) = F_s + F_rod split
into the seals' friction F_s (seal_friction.py, F_s xdot >= 0) and the force on the rod F_rod that the
mechanics receive, E the energy stored by compression in the oil volumes and the accumulator (a function of
the pressures and the piston position) and P_swept = (e(p_A) A_p - e(p_B) A_r) xdot the compression energy
of the oil the piston sweeps (e the energy density of chambers.compression_energy_density). The last term
follows from the continuity equation 4.23 in volume flows: a chamber that grows fills with oil at its
pressure's compression, which no flow brought.

The integrals below are quadratures with the integrator's own weights (integrator.py), accumulated as model
states that do not feed back into the circuit: each identity above holds at every stage to rounding, and
the balance against the change of the stored energy closes to the integrator's accuracy. The rotor's
kinetic energy is such an integral too, of J_rotor alpha omega at the stages where the circuit sees the
motor: J_rotor omega^2 / 2 itself differs from it by the quadrature's error over the motor's fast
oscillation (omega_n = 754 rad/s against 1 ms sub-steps; tests/hydraulics/test_energy_audit.py measures
it). Energies in J.
"""

from __future__ import annotations

from numba import njit

from . import pump
from .accumulator import accumulator_stored_energy
from .chambers import chamber_volume_A, chamber_volume_B, compression_energy_density
from .circuit import (
    PRESSURE_A,
    PRESSURE_ACCUMULATOR,
    PRESSURE_B,
    PRESSURE_PILOT,
    PRESSURE_PUMP_A,
    PRESSURE_PUMP_B,
    throttling_powers,
)
from .electric_drive import drive_powers, no_load_power, supply_split
from .motor import inertia_torque
from .parameters import (
    LINE_SUPPLY,
    PILOT_VOLUME,
    PISTON_AREA,
    PUMP_LINE_VOLUME_A,
    PUMP_LINE_VOLUME_B,
    ROD_SIDE_AREA,
    SUPPLY_PUMP_SPEED,
    VALVE_CONTROLLED,
)
from .proportional_valve import supply_powers, valve_operating_point
from .seal_friction import rod_force, seal_friction_power

__all__ = [
    "AUDIT_COUNT",
    "AUDIT_NAMES",
    "STORED_ENERGY_NAMES",
    "VALVE_AUDIT_NAMES",
    "accumulate_audit",
    "position_jump_energy",
    "stored_energies",
    "swept_energy_rate",
]

ELECTRICAL_INPUT = 0  # [J] drawn from the supply (P_dc > 0)
ELECTRICAL_RECOVERED = 1  # [J] braking power fed back to the supply
BRAKE_RESISTOR = 2  # [J] braking power burnt in the brake resistor
MOTOR_LOSS = 3  # [J] copper, iron and friction losses of the motor
CONVERTER_LOSS = 4  # [J] losses of the frequency converter
PUMP_FRICTION = 5  # [J] hydro-mechanical losses of the pump, T_loss omega
PUMP_LEAKAGE = 6  # [J] volumetric losses of the pump
POCV_THROTTLING = 7  # [J] in the POCVs no. 10
CHECK_VALVE_THROTTLING = 8  # [J] in the check valves no. 5
RELIEF_VALVE_THROTTLING = 9  # [J] in the relief valves no. 12
ORIFICE_THROTTLING = 10  # [J] in the orifice (POCV no. 4, filter, cooler)
DIRECTIONAL_VALVE_THROTTLING = 11  # [J] in the 3/2 valve no. 11
CYLINDER_WORK = 12  # [J] F_rod xdot: what the hydraulics gives the rod, with its input velocity
SWEPT_COMPRESSION = 13  # [J] P_swept, with the steps' jumps of the input position
SEAL_FRICTION = 14  # [J] F_s xdot: in the cylinder's seals
CONVERTER_NO_LOAD = 15  # [J] the converter's no-load loss P_0
PUMP_PRESSURE_FRICTION = 16  # [J] the pump's pressure-dependent friction, T_loss,p omega
ROTOR_KINETIC = 17  # [J] J_rotor alpha omega: the rotor's kinetic energy, as the quadrature sees it
PROPORTIONAL_VALVE_THROTTLING = 18  # [J] in the proportional valve's edges (the valve-controlled crane)
AUDIT_COUNT = 19
AUDIT_NAMES = (
    "electrical_energy_input",
    "electrical_energy_recovered",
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
    "cylinder_hydraulic_energy",
    "swept_compression_energy",
    "seal_friction_energy",
    "converter_no_load_energy",
    "pump_pressure_friction_energy",
    "rotor_kinetic_energy",
)
"""The outputs of the audit's first 18 integrals (both cranes)."""
VALVE_AUDIT_NAMES = ("proportional_valve_throttling_energy",)
"""The valve-controlled crane's further output (the last integral)."""
STORED_ENERGY_NAMES = ("oil_compression_energy", "accumulator_energy")


SUPPLY_PUMP_ACCELERATION = 0.0
"""[rad/s^2] of the valve-controlled crane's supply pump, which turns at its constant speed omega_S."""


@njit(cache=True)
def swept_energy_rate(y, parameters):
    """e(p_A) A_p - e(p_B) A_r [J/m]: the compression energy swept per metre of piston travel."""
    return (
        compression_energy_density(y[PRESSURE_A], parameters) * parameters[PISTON_AREA]
        - compression_energy_density(y[PRESSURE_B], parameters) * parameters[ROD_SIDE_AREA]
    )


@njit(cache=True)
def position_jump_energy(y, previous_position, position, parameters):
    """Compression energy [J] the chambers gain when the piston position jumps from ``previous_position``
    (where the last step left it) to the input ``position`` [m] at constant pressures."""
    return swept_energy_rate(y, parameters) * (position - previous_position)


@njit(cache=True)
def accumulate_audit(audit, weight, y, motor_speed, motor_acceleration, velocity, parameters):
    """Add ``weight`` [s] times the powers at the state y, the motor speed omega and acceleration alpha and
    the piston velocity xdot."""
    if parameters[LINE_SUPPLY] == VALVE_CONTROLLED:
        _accumulate_valve_supply(audit, weight, y, motor_speed, parameters)
    else:
        pressure_difference = y[PRESSURE_PUMP_A] - y[PRESSURE_PUMP_B]
        friction = pump.friction_torque(motor_speed, parameters)
        pressure_friction = pump.pressure_friction_torque(motor_speed, pressure_difference, parameters)
        ideal = pump.pump_torque(y[PRESSURE_PUMP_A], y[PRESSURE_PUMP_B], parameters)
        inertia = inertia_torque(motor_acceleration, parameters)
        torque = ideal + friction + pressure_friction + inertia
        no_load = no_load_power(parameters)
        _accumulate_drive(audit, weight, torque, motor_speed, no_load, parameters)
        audit[CONVERTER_NO_LOAD] += weight * no_load
        audit[PUMP_FRICTION] += weight * friction * motor_speed
        audit[PUMP_PRESSURE_FRICTION] += weight * pressure_friction * motor_speed
        audit[ROTOR_KINETIC] += weight * inertia * motor_speed
        external = pump.external_leakage_coefficient(parameters)
        volumetric = pump.volumetric_loss_flow(motor_speed, pressure_difference, parameters)[0]
        leakage = (
            volumetric * pressure_difference
            + pump.internal_leakage_coefficient(parameters) * pressure_difference * pressure_difference
            + external * (y[PRESSURE_PUMP_A] - y[PRESSURE_ACCUMULATOR]) ** 2
            + external * (y[PRESSURE_PUMP_B] - y[PRESSURE_ACCUMULATOR]) ** 2
        )
        audit[PUMP_LEAKAGE] += weight * leakage
    pocv, check, relief, orifice, directional = throttling_powers(y, parameters)
    audit[POCV_THROTTLING] += weight * pocv
    audit[CHECK_VALVE_THROTTLING] += weight * check
    audit[RELIEF_VALVE_THROTTLING] += weight * relief
    audit[ORIFICE_THROTTLING] += weight * orifice
    audit[DIRECTIONAL_VALVE_THROTTLING] += weight * directional
    audit[CYLINDER_WORK] += weight * rod_force(velocity, y[PRESSURE_A], y[PRESSURE_B], parameters) * velocity
    audit[SEAL_FRICTION] += weight * seal_friction_power(velocity, y[PRESSURE_A], y[PRESSURE_B], parameters)
    audit[SWEPT_COMPRESSION] += weight * swept_energy_rate(y, parameters) * velocity


@njit(cache=True)
def _accumulate_drive(audit, weight, torque, speed, no_load, parameters):
    """The drive's terms (electric_drive.py) for the shaft torque [N m] at the speed [rad/s], with the
    converter's no-load loss ``no_load`` [W] drawn besides (booked by the caller)."""
    supply, motor_loss, converter_loss = drive_powers(torque, speed, parameters)
    drawn, fed_back, burnt = supply_split(supply + no_load, parameters)
    audit[ELECTRICAL_INPUT] += weight * drawn
    audit[ELECTRICAL_RECOVERED] += weight * fed_back
    audit[BRAKE_RESISTOR] += weight * burnt
    audit[MOTOR_LOSS] += weight * motor_loss
    audit[CONVERTER_LOSS] += weight * converter_loss


@njit(cache=True)
def _accumulate_valve_supply(audit, weight, y, motor_speed, parameters):
    """The valve-controlled crane's supply (proportional_valve.py): the drive of the supply pump at its
    constant speed with the same terms as the pump crane's drive (the converter's no-load loss, the rotor's
    J_rotor alpha, zero at the constant speed), the pump's losses, and the throttling in the proportional
    valve's edges. With
    Q_S (p_S - p_T) = P_valve + the power the P edges' flows bring into the lines, the balance of the module
    docstring holds with the valve's throttling among the losses."""
    _, throttling, supply_flow = valve_operating_point(
        y[PRESSURE_PUMP_A], y[PRESSURE_PUMP_B], y[PRESSURE_ACCUMULATOR], motor_speed, parameters
    )
    torque, friction_loss, pressure_friction_loss, leakage_loss = supply_powers(
        supply_flow, y[PRESSURE_ACCUMULATOR], parameters
    )
    speed = parameters[SUPPLY_PUMP_SPEED]
    inertia = inertia_torque(SUPPLY_PUMP_ACCELERATION, parameters)
    no_load = no_load_power(parameters)
    _accumulate_drive(audit, weight, torque + inertia, speed, no_load, parameters)
    audit[CONVERTER_NO_LOAD] += weight * no_load
    audit[PUMP_FRICTION] += weight * friction_loss
    audit[PUMP_PRESSURE_FRICTION] += weight * pressure_friction_loss
    audit[ROTOR_KINETIC] += weight * inertia * speed
    audit[PUMP_LEAKAGE] += weight * leakage_loss
    audit[PROPORTIONAL_VALVE_THROTTLING] += weight * throttling


@njit(cache=True)
def stored_energies(y, position, parameters):
    """(oil volumes, accumulator) [J]: the compression energy of chambers A and B at the piston position
    [m], both pump lines and the pilot volume, and the accumulator's (gas and oil)."""
    oil = (
        chamber_volume_A(position, parameters) * compression_energy_density(y[PRESSURE_A], parameters)
        + chamber_volume_B(position, parameters) * compression_energy_density(y[PRESSURE_B], parameters)
        + (parameters[PUMP_LINE_VOLUME_A] - parameters[PILOT_VOLUME])
        * compression_energy_density(y[PRESSURE_PUMP_A], parameters)
        + parameters[PUMP_LINE_VOLUME_B] * compression_energy_density(y[PRESSURE_PUMP_B], parameters)
        + parameters[PILOT_VOLUME] * compression_energy_density(y[PRESSURE_PILOT], parameters)
    )
    return oil, accumulator_stored_energy(y[PRESSURE_ACCUMULATOR], parameters)

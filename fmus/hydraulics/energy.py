"""Power and energy: what the motor delivers or recovers, and the hydraulic power into each chamber.

Recovering energy is why a pump-controlled drive exists (thesis section 2.2): when the load drives the
cylinder down, the pump runs as a motor and the electric motor brakes. The shaft power is the pump torque
K_V (p_PA - p_PB) times the speed; positive means the motor drives the pump. The hydraulic power into a
chamber is its gauge pressure times the oil flow into it through its port.
"""

from __future__ import annotations

from numba import njit

from . import pump
from .circuit import (
    PRESSURE_A,
    PRESSURE_ACCUMULATOR,
    PRESSURE_B,
    PRESSURE_PUMP_A,
    PRESSURE_PUMP_B,
    chamber_port_flows,
)
from .parameters import LINE_SUPPLY, SUPPLY_PUMP_SPEED, VALVE_CONTROLLED
from .proportional_valve import supply_powers, valve_operating_point

__all__ = [
    "ENERGY_CHAMBER_A",
    "ENERGY_CHAMBER_B",
    "ENERGY_COUNT",
    "ENERGY_DELIVERED",
    "ENERGY_NAMES",
    "ENERGY_RECOVERED",
    "powers",
]

ENERGY_DELIVERED = 0  # [J] integral of the positive shaft power (the motor drives the pump)
ENERGY_RECOVERED = 1  # [J] integral of the negative shaft power, counted positive (the pump drives the motor)
ENERGY_CHAMBER_A = 2  # [J] integral of the hydraulic power into chamber A (negative: out of it)
ENERGY_CHAMBER_B = 3  # [J] integral of the hydraulic power into chamber B
ENERGY_COUNT = 4
ENERGY_NAMES = (
    "motor_energy_delivered",
    "motor_energy_recovered",
    "hydraulic_energy_A",
    "hydraulic_energy_B",
)


@njit(cache=True)
def powers(y, motor_speed, parameters):
    """Shaft power [W] (K_V (p_PA - p_PB) omega; in the valve-controlled crane the supply pump's, its
    delivered and leaked flow times p_S - p_T) and the hydraulic powers [W] into chambers A and B."""
    if parameters[LINE_SUPPLY] == VALVE_CONTROLLED:  # the supply pump's (proportional_valve.py)
        supply_flow = valve_operating_point(
            y[PRESSURE_PUMP_A], y[PRESSURE_PUMP_B], y[PRESSURE_ACCUMULATOR], motor_speed, parameters
        )[2]
        torque, friction_loss, pressure_friction_loss, _ = supply_powers(
            supply_flow, y[PRESSURE_ACCUMULATOR], parameters
        )
        # without friction, as the pump's
        shaft = torque * parameters[SUPPLY_PUMP_SPEED] - friction_loss - pressure_friction_loss
    else:
        shaft = pump.pump_torque(y[PRESSURE_PUMP_A], y[PRESSURE_PUMP_B], parameters) * motor_speed
    flow_A, flow_B = chamber_port_flows(y, parameters)
    return shaft, y[PRESSURE_A] * flow_A, y[PRESSURE_B] * flow_B


@njit(cache=True)
def accumulate_energies(energies, weight, y, motor_speed, parameters):
    """Add ``weight`` [s] times the powers at (y, omega) to the energy integrals [J]."""
    shaft, power_A, power_B = powers(y, motor_speed, parameters)
    if shaft > 0.0:
        energies[ENERGY_DELIVERED] += weight * shaft
    else:
        energies[ENERGY_RECOVERED] -= weight * shaft
    energies[ENERGY_CHAMBER_A] += weight * power_A
    energies[ENERGY_CHAMBER_B] += weight * power_B

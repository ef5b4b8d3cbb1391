"""Servo motor and frequency converter as an energy converter: the electrical power at the drive input.

The thesis models the drive as an ideal speed control (motor.py, eq 4.1-4.3): the motor delivers whatever
shaft torque T the pump needs at the speed omega, and that motion does not change here. What the drive draws
from its supply for it follows from the losses between the supply and the shaft (after the loss separation
of IEC 60034-2-1; Mohan, Undeland and Robbins, "Power Electronics", on motor drives):

    P_shaft = T omega
    P_motor,loss = k_cu T^2 + k_fe omega^2 + T_fr |omega|      copper (~ current^2 ~ torque^2), iron, friction
    P_motor = P_shaft + P_motor,loss                             electrical power at the motor terminals
    P_dc = P_motor / eta_c  (P_motor >= 0),   P_dc = eta_c P_motor  (P_motor < 0)     the converter

While it is enabled the converter also draws its no-load loss P_0 (control electronics, fan, DC-link
capacitors and the switching losses at zero current), whatever the motor does; the drive input is then

    P_in = P_dc + P_0,

and the no-load loss is paid from the braking power first when the motor generates. P_in > 0 is drawn from
the supply. P_in < 0 is braking power: a share s_reg of it is fed back to the supply (a regenerative drive
or a common DC bus), the rest is burnt in the brake resistor (a diode front end). The drive is enabled
throughout a run (the speed control holds the pump even at rest).
The shaft torque T includes the rotor's J_rotor alpha (motor.inertia_torque), which the thesis' ideal drive
does not have; the servo motor and converter of the rig are not identified in the thesis, so k_cu, k_fe, T_fr,
eta_c, P_0, s_reg and J_rotor are assumed (parameters.py, docs/hydraulics.md). The valve-controlled crane's
supply pump has a drive of the same kind and parameters, at its constant speed. Powers in W, torques in N m,
speeds in rad/s.
"""

from __future__ import annotations

from numba import njit

from .parameters import (
    CONVERTER_EFFICIENCY,
    CONVERTER_NO_LOAD_POWER,
    DRIVE_REGENERATION_SHARE,
    MOTOR_COPPER_LOSS,
    MOTOR_FRICTION_TORQUE,
    MOTOR_IRON_LOSS,
)

__all__ = ["drive_powers", "no_load_power", "supply_split"]


@njit(cache=True)
def drive_powers(torque: float, speed: float, parameters):
    """(P_dc, P_motor,loss, P_converter,loss) [W] for the shaft torque [N m] at the speed [rad/s].

    P_dc is the power at the drive input, positive when drawn from the supply; both losses are >= 0 and
    P_dc = T omega + P_motor,loss + P_converter,loss.
    """
    motor_loss = (
        parameters[MOTOR_COPPER_LOSS] * torque * torque
        + parameters[MOTOR_IRON_LOSS] * speed * speed
        + parameters[MOTOR_FRICTION_TORQUE] * abs(speed)
    )
    motor = torque * speed + motor_loss
    efficiency = parameters[CONVERTER_EFFICIENCY]
    supply = motor / efficiency if motor >= 0.0 else motor * efficiency
    return supply, motor_loss, supply - motor


@njit(cache=True)
def no_load_power(parameters) -> float:
    """P_0 [W]: what the enabled converter draws whatever the motor does (>= 0)."""
    return parameters[CONVERTER_NO_LOAD_POWER]


@njit(cache=True)
def supply_split(supply_power: float, parameters):
    """(drawn, fed back, in the brake resistor) [W], each >= 0, of the drive input power P_in [W]."""
    if supply_power >= 0.0:
        return supply_power, 0.0, 0.0
    share = parameters[DRIVE_REGENERATION_SHARE]
    return 0.0, -share * supply_power, -(1.0 - share) * supply_power

"""Axial piston pump no. 2: displacement flow and laminar leakage (section 4.2.1, model notes items 1-3).

With the continuity-consistent signs of model notes item 1, the pump moves K_V omega (eq 4.6) from its B port
to its A port, less a volumetric loss Q_v, leaks K_L,int (p_PA - p_PB) internally from A to B, and leaks
K_L,ext (p_i - p_acc) from each port to its case, which drains to the accumulator. The leakage coefficients
are in m^3/(s Pa) (notes 2).

The volumetric efficiency eta_p (eq 6.14 and appendix H: the delivered flow K_V omega eta_p; 1 by default,
notes 3) is a loss flow from the port at the higher pressure to the other, in proportion to the speed:

    Q_v = (1 - eta_p) K_V |omega| tanh((p_PA - p_PB) / dp_v)

so that a pump (omega and p_PA - p_PB of the same sign) delivers K_V omega eta_p, the thesis' flow, and a
pump running as a motor (lowering: the load's pressure drives it) passes K_V omega (2 - eta_p), more than
its displacement: in both quadrants the loss Q_v (p_PA - p_PB) >= 0. dp_v = 1 bar smooths the change of
direction at equal pressures.

The thesis gives the pump no hydro-mechanical losses: the motor motion does not depend on the pump torque
(motor.py), so they change no pressure and no motion, only where the energy goes (energy_audit.py). They are
modelled as the viscous and Coulomb friction of the pump's sliding pairs (swash plate, slippers, valve plate;
Ivantysyn and Ivantysynova, "Hydrostatic Pumps and Motors", 2001),

    T_loss = B_p omega + T_c,p tanh(omega / omega_s),

with assumed B_p and T_c,p (parameters.py): together 0.8 N m at 3000 rpm, a hydro-mechanical efficiency of
95 % at 100 bar, typical of a small axial piston unit. omega_s = 1 rad/s smooths the Coulomb part.

The pressure presses the sliding pairs (pistons in their bores, slippers on the swash plate, the cylinder
block on the valve plate) together, so that part of the Coulomb friction grows with the pressure difference:
the term C_f V dp of Wilson's and of McCandlish and Dorey's loss models ("The mathematical modelling of
hydrostatic pumps and motors", Proc. IMechE B 198, 1984), here

    T_loss,p = C_f K_V |p_PA - p_PB| tanh(omega / omega_s),

a share C_f of the ideal torque, opposing the motion in every quadrant (T_loss,p omega >= 0). Unlike the
viscous part it does not fall with the speed: at low speed and high pressure (the pressure build-up, the
hold) it is, with T_c,p, what the pump loses. C_f is assumed (parameters.py): 0.02 gives 0.32 N m at
100 bar (0.48 N m at 150 bar, as much as T_c,p), with B_p and T_c,p a hydro-mechanical efficiency of 93 %
at 100 bar and 3000 rpm.
"""

from __future__ import annotations

import math

from numba import njit

from .parameters import (
    PUMP_COULOMB_FRICTION,
    PUMP_DISPLACEMENT,
    PUMP_EXTERNAL_LEAKAGE,
    PUMP_INTERNAL_LEAKAGE,
    PUMP_LEAKAGE_MULTIPLIER,
    PUMP_PRESSURE_FRICTION,
    PUMP_VISCOUS_FRICTION,
    PUMP_VOLUMETRIC_EFFICIENCY,
)

__all__ = [
    "FRICTION_SMOOTHING_SPEED",
    "VOLUMETRIC_LOSS_SMOOTHING_PRESSURE",
    "delivered_flow",
    "displacement_flow",
    "external_leakage_coefficient",
    "friction_torque",
    "internal_leakage_coefficient",
    "pressure_friction_torque",
    "pump_torque",
    "volumetric_loss_flow",
]

FRICTION_SMOOTHING_SPEED = 1.0
"""[rad/s] omega_s of the Coulomb part of the pump's loss torque."""
VOLUMETRIC_LOSS_SMOOTHING_PRESSURE = 1.0e5
"""[Pa] dp_v over which the volumetric loss flow changes direction with p_PA - p_PB."""


@njit(cache=True)
def displacement_flow(motor_speed: float, parameters) -> float:
    """Geometric flow K_V omega [m^3/s] from port B to port A at the motor speed [rad/s] (eq 4.6)."""
    return parameters[PUMP_DISPLACEMENT] * motor_speed


@njit(cache=True)
def delivered_flow(motor_speed: float, parameters) -> float:
    """K_V eta_p omega [m^3/s]: what the pump delivers at the speed [rad/s] while it pumps (eq 6.14), the
    displacement flow less the volumetric loss against a pressure well above dp_v."""
    return parameters[PUMP_DISPLACEMENT] * parameters[PUMP_VOLUMETRIC_EFFICIENCY] * motor_speed


@njit(cache=True)
def volumetric_loss_flow(motor_speed: float, pressure_difference: float, parameters):
    """(Q_v, dQ_v/d(p_PA - p_PB)): the volumetric loss flow [m^3/s] from port A to port B at the speed
    [rad/s] and p_PA - p_PB [Pa], (1 - eta_p) K_V |omega| tanh((p_PA - p_PB) / dp_v), and its slope.

    Q_v (p_PA - p_PB) >= 0 whatever the signs: it is a loss while pumping and while motoring.
    """
    scale = (1.0 - parameters[PUMP_VOLUMETRIC_EFFICIENCY]) * parameters[PUMP_DISPLACEMENT] * abs(motor_speed)
    direction = math.tanh(pressure_difference / VOLUMETRIC_LOSS_SMOOTHING_PRESSURE)
    slope = scale * (1.0 - direction * direction) / VOLUMETRIC_LOSS_SMOOTHING_PRESSURE
    return scale * direction, slope


@njit(cache=True)
def internal_leakage_coefficient(parameters) -> float:
    """K_L,int [m^3/(s Pa)] times the leakage multiplier: Q_int = this * (p_PA - p_PB)."""
    return parameters[PUMP_INTERNAL_LEAKAGE] * parameters[PUMP_LEAKAGE_MULTIPLIER]


@njit(cache=True)
def external_leakage_coefficient(parameters) -> float:
    """K_L,ext [m^3/(s Pa)] times the leakage multiplier: Q_ext,i = this * (p_i - p_acc)."""
    return parameters[PUMP_EXTERNAL_LEAKAGE] * parameters[PUMP_LEAKAGE_MULTIPLIER]


@njit(cache=True)
def pump_torque(pressure_pump_A: float, pressure_pump_B: float, parameters) -> float:
    """Shaft torque [N m] the pump needs: K_V (p_PA - p_PB) (no hydro-mechanical losses in the thesis)."""
    return parameters[PUMP_DISPLACEMENT] * (pressure_pump_A - pressure_pump_B)


@njit(cache=True)
def friction_torque(motor_speed: float, parameters) -> float:
    """Hydro-mechanical loss torque [N m] at the speed [rad/s]: B_p omega + T_c,p tanh(omega / omega_s).

    It has the sign of the speed: the shaft needs K_V (p_PA - p_PB) plus this, and T_loss omega >= 0 is lost.
    """
    return parameters[PUMP_VISCOUS_FRICTION] * motor_speed + parameters[PUMP_COULOMB_FRICTION] * math.tanh(
        motor_speed / FRICTION_SMOOTHING_SPEED
    )


@njit(cache=True)
def pressure_friction_torque(motor_speed: float, pressure_difference: float, parameters) -> float:
    """Pressure-dependent loss torque [N m] at the speed [rad/s] and p_PA - p_PB [Pa]:
    C_f K_V |p_PA - p_PB| tanh(omega / omega_s), with the sign of the speed (T_loss,p omega >= 0)."""
    return (
        parameters[PUMP_PRESSURE_FRICTION]
        * parameters[PUMP_DISPLACEMENT]
        * abs(pressure_difference)
        * math.tanh(motor_speed / FRICTION_SMOOTHING_SPEED)
    )

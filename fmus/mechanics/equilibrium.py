"""Static equilibrium of the boom: the spring's static deflection and the cylinder force that holds it.

At rest (theta_dot = 0) the equations of motion (eq E.21) reduce to phi(theta) = tau (eq E.20):

    phi2 = m_2 g l_cm2 cos(theta1 + theta2) + k_s theta2 = 0       -> the static deflection theta2(theta1)
    phi1 = F dx/dtheta1                                            -> the holding force F

(-1.37e-5 rad at theta1 = -0.3 rad, model notes). At rest the friction of eq 4.32 is zero, so the holding
force is the gravity load alone: 23.37 kN, 70.8 bar on the piston area A_p = 0.0033 m^2. The thesis'
p_A0 = 75.2 bar (model notes: 75.1 bar) is the pressure while the boom rises slowly at the linearisation
point's theta_dot_10 = 6.06e-3 rad/s, where the friction tau_cou,P + B_omega,P theta_dot_10 = 714 N m adds
about 4.2 bar; pass that angular velocity to ``static_cylinder_force`` to get it.
"""

from __future__ import annotations

import numpy as np

from .friction import friction_torque
from .parameters import BoomParameters

__all__ = ["static_cylinder_force", "static_spring_angle"]


def static_spring_angle(boom_angle: float, parameters: BoomParameters) -> float:
    """theta2 [rad] with phi2 = 0 at the boom angle theta1 [rad] (eq E.20), by Newton's method."""
    link2_moment = parameters.link2_mass * parameters.link2_center_of_mass * parameters.gravity
    stiffness = parameters.spring_stiffness
    spring_angle = 0.0
    for _ in range(50):
        residual = link2_moment * np.cos(boom_angle + spring_angle) + stiffness * spring_angle
        slope = stiffness - link2_moment * np.sin(boom_angle + spring_angle)
        change = residual / slope
        spring_angle -= change
        if abs(change) <= 1e-17:
            break
    return float(spring_angle)


def static_cylinder_force(
    boom_angle: float, parameters: BoomParameters, boom_angular_velocity: float = 0.0
) -> float:
    """Force on the rod [N] that balances gravity and the pivot's friction at theta1 [rad] moving at
    theta_dot_1 [rad/s] (the cylinder seals' friction is the hydraulics', fmus/common/seal_friction.py).

    The spring is at its static deflection and the motion is steady (no acceleration, no Coriolis terms,
    which are of second order in the small theta2). With the default theta_dot_1 = 0 this is the force that
    holds the boom at rest at theta1.
    """
    spring_angle = static_spring_angle(boom_angle, parameters)
    link1_moment = (
        parameters.link1_mass * parameters.link1_center_of_mass
        + parameters.link2_mass * parameters.spring_point_distance
    ) * parameters.gravity
    link2_moment = parameters.link2_mass * parameters.link2_center_of_mass * parameters.gravity
    gravity_torque = link1_moment * np.cos(boom_angle) + link2_moment * np.cos(boom_angle + spring_angle)
    friction = friction_torque(
        boom_angular_velocity,
        parameters.coulomb_torque_negative,
        parameters.coulomb_torque_positive,
        parameters.viscous_coefficient_negative,
        parameters.viscous_coefficient_positive,
        parameters.friction_threshold_velocity,
    )
    lever_arm = parameters.geometry.position_per_angle(boom_angle)
    return float((gravity_torque + friction) / lever_arm)

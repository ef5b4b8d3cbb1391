"""What a change of the ballast stack M4 should do, from the thesis' geometry alone, and its measurement on an
FMU: shared by tests/mechanics and tests/rigid_boom."""

from __future__ import annotations

import numpy as np

from tests.fmi_host import FmuInstance

G = 9.81  # [m/s^2], model notes 12
L1, L2, L3 = 3.680, 0.080, 0.215  # l_1, l_2, l_3 [m], appendix A
SPRING_POINT_DISTANCE = L1 - L2 - L3  # |AD| [m]: 3.385
STACK_RADIUS = L1 - L2 - L3 / 2  # the stack's centre from the pivot A in eq B.12 [m]: 3.4925
M3 = 7850.0 * (0.100 * 0.150 - 0.088 * 0.138) * L3  # eq B.3 [kg]: 4.820
TABULATED_L_CM2 = 0.135  # [m], appendix A (eq B.10 with M4 = 320 kg)
STACK_HEIGHT = np.sqrt(TABULATED_L_CM2**2 - (L3 / 2) ** 2) * (M3 + 320.0) / 320.0  # y_s, eq B.9 inverted [m]
STACK_BEYOND_SPRING_POINT = float(np.hypot(L3 / 2, STACK_HEIGHT))  # |DS| [m], eq B.8-B.10: 0.13575


def expected_link2_center_of_mass(ballast: float) -> float:
    """Eq B.8-B.10 written out: l_cm2 = |(l_3 / 2, M4 y_s / (M3 + M4))| [m]."""
    return float(np.hypot(L3 / 2, ballast * STACK_HEIGHT / (M3 + ballast)))


def extra_holding_force(change: float, boom_angle: float, lever_arm: float) -> float:
    """The cylinder force [N] that holds ``change`` [kg] more ballast at the stack's centre S.

    The gravity moment of the extra mass about A over the cylinder's lever arm dx/dtheta1 [m/rad]; S lies
    |AD| + |DS| from A along the boom (the model's collinear link 2, theta2 = 0).
    """
    moment = change * G * (SPRING_POINT_DISTANCE + STACK_BEYOND_SPRING_POINT) * np.cos(boom_angle)
    return float(moment / lever_arm)


def measured_holding_force(
    instance: FmuInstance, force: float, duration: float = 0.5, **start: float
) -> tuple[float, float]:
    """Start ``instance`` at rest with ``start`` values; hold ``force`` [N] for ``duration`` [s], 1 ms steps.

    Returns (holding force [N], angle drift [rad]). At a steady creep Q1 = 0, so the gravity moment is the
    cylinder torque minus the friction torque, and the holding force is that over the lever arm.
    """
    FmuInstance.start(instance, cylinder_force=force, **start)
    angle = instance.get("boom_angle")[0]
    for k in range(round(duration / 1e-3)):
        assert FmuInstance.step(instance, k * 1e-3, 1e-3, cylinder_force=force) == 0
    torque, friction, lever_arm, final = instance.get(
        "cylinder_torque", "friction_torque", "cylinder_lever_arm", "boom_angle"
    )
    return (torque - friction) / lever_arm, final - angle

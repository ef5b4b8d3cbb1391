"""The cylinder's seal friction: a Coulomb force growing with the chamber pressures, its share of eq 4.32.

The seals (the piston seal between the chambers, the rod seal and wiper at the rod side) press against the
bore and the rod with their squeeze plus the pressure of the oil they seal, so their Coulomb force grows with
the chamber pressures. The form is Simscape Fluids' Cylinder Friction block (MathWorks, "Cylinder Friction",
Simscape Fluids reference), F_C = F_pr + f_cfr (p_A + p_B), with one coefficient for each chamber:

    F_C = F_s0 + k_A max(p_A, 0) + k_B max(p_B, 0)                                    [N]
    F_s = sign(v) F_C                      for |v| >= v_band
    F_s = F_C v / v_band                   for |v| <  v_band (the linear band of eq 4.32 and of the block)

with the gauge chamber pressures p_A, p_B [Pa] (a pressure below the atmosphere presses nothing) and the
piston velocity v [m/s]. F_s opposes the motion: the piston receives p_A A_p - p_B A_r - F_s (eq 4.28 less
the seals), and F_s v >= 0 is the power the seals turn into heat. No viscous term: eq 4.32's viscous part
B_omega stays the pivot's, as the thesis identified it. No Stribeck rise at breakaway: eq 4.32 has none.

The thesis' friction (eq 4.32, appendix A: tau_cou,N = 650 N m, tau_cou,P = 700 N m) is the only friction of
its model and was fitted to the rig, boom and cylinder together (chapter 5 compares the pressures with the
rig's), so it already holds the seals' friction at the rig's operating point: the boom at theta10 = -0.3 rad
(section 6.4) moving slowly, where the model notes' static balance gives p_A = 75.1 bar, p_B = 3 bar. The
pivot keeps the rest (:func:`identified_seal_torque`): tau_cou,pivot = tau_cou - F_C(75.1 bar, 3 bar) r(-0.3),
r = dx/dtheta1 the lever arm, so that at that point the pump-controlled crane's total Coulomb torque stays the
thesis' (docs/mechanics.md, "Friction").

The functions take floats and are numba-compatible (the hydraulics compile :func:`coulomb_force` and
:func:`seal_friction_force`, seal_friction.py there, and call the one with the other's result); neither calls
another function, so that each compiles on its own; they import nothing. Forces in N, pressures in Pa
(gauge), velocities in m/s, torques in N m.
"""

from __future__ import annotations

__all__ = [
    "IDENTIFICATION_BOOM_ANGLE",
    "IDENTIFICATION_PRESSURE_A",
    "IDENTIFICATION_PRESSURE_B",
    "PRELOAD_FORCE",
    "PRESSURE_COEFFICIENT_A",
    "PRESSURE_COEFFICIENT_B",
    "THRESHOLD_VELOCITY",
    "coulomb_force",
    "identified_seal_torque",
    "seal_friction_force",
]

PRELOAD_FORCE = 100.0
"""F_s0 [N]: the seals' friction at zero pressure, from their squeeze (assumed, docs/hydraulics.md)."""
PRESSURE_COEFFICIENT_A = 2.0e-5
"""k_A [N/Pa]: the friction added per pascal in chamber A, 2 N/bar (assumed, docs/hydraulics.md)."""
PRESSURE_COEFFICIENT_B = 2.0e-5
"""k_B [N/Pa]: the friction added per pascal in chamber B, 2 N/bar (assumed, docs/hydraulics.md)."""
THRESHOLD_VELOCITY = 2.5e-4
"""v_band [m/s]: the half width of the linear band, eq 4.32's 5e-4 rad/s at the piston (r = 0.51 m)."""

IDENTIFICATION_BOOM_ANGLE = -0.3
"""theta10 [rad]: the operating point the thesis' friction stands for (section 6.4, model notes)."""
IDENTIFICATION_PRESSURE_A = 75.1e5
"""p_A [Pa] there, the boom moving slowly up (the model notes' static balance)."""
IDENTIFICATION_PRESSURE_B = 3.0e5
"""p_B [Pa] there (the accumulator's pressure, the model notes' static balance)."""


def coulomb_force(pressure_A, pressure_B, preload, coefficient_A, coefficient_B):
    """F_C = F_s0 + k_A max(p_A, 0) + k_B max(p_B, 0) [N] at the gauge chamber pressures [Pa]."""
    return preload + coefficient_A * max(pressure_A, 0.0) + coefficient_B * max(pressure_B, 0.0)


def seal_friction_force(velocity, coulomb, threshold):
    """F_s [N] of the Coulomb force F_C = ``coulomb`` [N] (:func:`coulomb_force`), with the sign of the piston
    velocity v [m/s]: sign(v) F_C, F_C v / v_band in the band |v| < v_band = ``threshold``."""
    if velocity >= threshold:
        return coulomb
    if velocity <= -threshold:
        return -coulomb
    return coulomb * velocity / threshold


def identified_seal_torque(lever_arm: float) -> float:
    """[N m] the seals' Coulomb force at the identification pressures, with the default coefficients, times
    the lever arm dx/dtheta1 [m/rad] at the identification angle: the part of eq 4.32's Coulomb torques that
    the seals carry."""
    force = coulomb_force(
        IDENTIFICATION_PRESSURE_A,
        IDENTIFICATION_PRESSURE_B,
        PRELOAD_FORCE,
        PRESSURE_COEFFICIENT_A,
        PRESSURE_COEFFICIENT_B,
    )
    return force * lever_arm

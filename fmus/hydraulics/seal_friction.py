"""The cylinder's seal friction in the hydraulics: the force on the rod and the seals' power.

The law and its defaults are fmus/common/seal_friction.py (shared with the mechanics, which takes the seals'
part out of eq 4.32's pivot friction); here it is compiled and read from the parameter array. Both cranes
(CraneHydraulics, CraneValveHydraulics) output the force on the rod,

    F_rod = p_A A_p - p_B A_r - F_s(xdot, p_A, p_B)                                 (eq 4.28 less the seals)

with their own chamber pressures and the piston velocity of their input, and the audit books F_s xdot >= 0
as ``seal_friction_energy`` (energy_audit.py). Forces in N, pressures in Pa (gauge), velocities in m/s.
"""

from __future__ import annotations

from numba import njit

from ..common import seal_friction
from .chambers import cylinder_force
from .parameters import (
    SEAL_FRICTION_COEFFICIENT_A,
    SEAL_FRICTION_COEFFICIENT_B,
    SEAL_FRICTION_PRELOAD,
    SEAL_FRICTION_THRESHOLD_VELOCITY,
)

__all__ = ["rod_force", "seal_friction_force", "seal_friction_power"]

_coulomb_force = njit(cache=True)(seal_friction.coulomb_force)
_seal_friction_force = njit(cache=True)(seal_friction.seal_friction_force)


@njit(cache=True)
def seal_friction_force(velocity: float, pressure_A: float, pressure_B: float, parameters) -> float:
    """F_s [N] at the piston velocity xdot [m/s] and the chamber pressures [Pa]: it has the sign of xdot."""
    coulomb = _coulomb_force(
        pressure_A,
        pressure_B,
        parameters[SEAL_FRICTION_PRELOAD],
        parameters[SEAL_FRICTION_COEFFICIENT_A],
        parameters[SEAL_FRICTION_COEFFICIENT_B],
    )
    return _seal_friction_force(velocity, coulomb, parameters[SEAL_FRICTION_THRESHOLD_VELOCITY])


@njit(cache=True)
def rod_force(velocity: float, pressure_A: float, pressure_B: float, parameters) -> float:
    """F_rod = p_A A_p - p_B A_r - F_s [N]: what the cylinder gives the rod eye (eq 4.28 less the seals)."""
    return cylinder_force(pressure_A, pressure_B, parameters) - seal_friction_force(
        velocity, pressure_A, pressure_B, parameters
    )


@njit(cache=True)
def seal_friction_power(velocity: float, pressure_A: float, pressure_B: float, parameters) -> float:
    """F_s xdot [W], >= 0: what the seals dissipate."""
    return seal_friction_force(velocity, pressure_A, pressure_B, parameters) * velocity

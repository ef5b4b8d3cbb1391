"""Oil volumes under pressure: cylinder chambers, pump lines and the pilot line (thesis eq 4.23-4.28).

Each volume V obeys the continuity equation Q_in - Q_out = dV/dt + (V / beta_eff) dp/dt (eq 4.23), so
dp/dt = (net inflow - dV/dt) / C with the capacitance C = V / beta_eff(p) (eq 4.26 in oil_properties).
Chamber A is the piston side, V_A = V_01 + V_hose,A + A_p x (eq 4.24 plus the hose of model notes item 11);
chamber B the rod side, V_B = V_02 + V_hose,B + A_r (L_c - x) (eq 4.25 with the sign of notes item 16).
The cylinder force is F = p_A A_p - p_B A_r (eq 4.28).
"""

from __future__ import annotations

from numba import njit

from . import oil_properties
from .parameters import (
    AIR_ADIABATIC_CONSTANT,
    AIR_VOLUME_FRACTION,
    BULK_MODULUS_CAP,
    CYLINDER_STROKE,
    DEAD_VOLUME_A,
    DEAD_VOLUME_B,
    HOSE_VOLUME_A,
    HOSE_VOLUME_B,
    OIL_BULK_MODULUS,
    PISTON_AREA,
    ROD_SIDE_AREA,
)

__all__ = ["chamber_volume_A", "chamber_volume_B", "cylinder_force", "oil_capacitance"]


@njit(cache=True)
def chamber_volume_A(position: float, parameters) -> float:
    """Oil volume on the piston side [m^3] at the piston position x [m] (eq 4.24, with the A-side hose)."""
    return parameters[DEAD_VOLUME_A] + parameters[HOSE_VOLUME_A] + parameters[PISTON_AREA] * position


@njit(cache=True)
def chamber_volume_B(position: float, parameters) -> float:
    """Oil volume on the rod side [m^3] at the piston position x [m] (eq 4.25)."""
    return (
        parameters[DEAD_VOLUME_B]
        + parameters[HOSE_VOLUME_B]
        + parameters[ROD_SIDE_AREA] * (parameters[CYLINDER_STROKE] - position)
    )


@njit(cache=True)
def oil_capacitance(volume: float, pressure: float, parameters):
    """Capacitance C = V / beta_eff(p) [m^3/Pa] of an oil volume [m^3] at a gauge pressure [Pa], and dC/dp."""
    beta = oil_properties.effective_bulk_modulus(
        pressure,
        parameters[OIL_BULK_MODULUS],
        parameters[AIR_VOLUME_FRACTION],
        parameters[AIR_ADIABATIC_CONSTANT],
        parameters[BULK_MODULUS_CAP],
    )
    beta_slope = oil_properties.effective_bulk_modulus_slope(
        pressure,
        parameters[OIL_BULK_MODULUS],
        parameters[AIR_VOLUME_FRACTION],
        parameters[AIR_ADIABATIC_CONSTANT],
        parameters[BULK_MODULUS_CAP],
    )
    return volume / beta, -volume * beta_slope / (beta * beta)


@njit(cache=True)
def cylinder_force(pressure_A: float, pressure_B: float, parameters) -> float:
    """Cylinder force F_cyl = p_A A_p - p_B A_r [N] from the chamber gauge pressures [Pa] (eq 4.28)."""
    return pressure_A * parameters[PISTON_AREA] - pressure_B * parameters[ROD_SIDE_AREA]

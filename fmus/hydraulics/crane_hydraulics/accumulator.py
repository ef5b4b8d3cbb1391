"""Bladder accumulator no. 6: adiabatic gas with precharge (thesis eq 4.10-4.22, model notes item 8).

The gas obeys p_g V_g^gamma = const with absolute pressures (eq 4.13). Above the precharge p_0 the gas
volume is V_g = V_acc (p_0 / p)^(1/gamma) (eq 4.21); below it the bladder is fully expanded, V_g = V_acc,
and only the oil in the dead volume is compressed. The oil volume is V_f = V_acc + V_0 - V_g, and eq 4.22
gives the pressure rate as the net inflow divided by the capacitance

    C_acc = V_f / beta_eff + V_g / (gamma p)      (p absolute; the gas term only above p_0).
"""

from __future__ import annotations

from numba import njit

from . import oil_properties
from .parameters import (
    ACCUMULATOR_DEAD_VOLUME,
    ACCUMULATOR_PRECHARGE_PRESSURE,
    ACCUMULATOR_VOLUME,
    AIR_ADIABATIC_CONSTANT,
    AIR_VOLUME_FRACTION,
    BULK_MODULUS_CAP,
    GAS_ADIABATIC_EXPONENT,
    OIL_BULK_MODULUS,
)

__all__ = ["accumulator_capacitance", "gas_volume", "oil_volume"]


@njit(cache=True)
def gas_volume(pressure: float, parameters) -> float:
    """Gas volume V_g [m^3] at the gauge pressure [Pa] (eq 4.21 with absolute pressures)."""
    precharge = oil_properties.absolute_pressure(parameters[ACCUMULATOR_PRECHARGE_PRESSURE])
    absolute = oil_properties.absolute_pressure(pressure)
    if absolute <= precharge:
        return parameters[ACCUMULATOR_VOLUME]
    return parameters[ACCUMULATOR_VOLUME] * (precharge / absolute) ** (
        1.0 / parameters[GAS_ADIABATIC_EXPONENT]
    )


@njit(cache=True)
def oil_volume(pressure: float, parameters) -> float:
    """Oil volume V_f = V_acc + V_0 - V_g [m^3] in the accumulator at the gauge pressure [Pa]."""
    return (
        parameters[ACCUMULATOR_VOLUME]
        + parameters[ACCUMULATOR_DEAD_VOLUME]
        - gas_volume(pressure, parameters)
    )


@njit(cache=True)
def accumulator_capacitance(pressure: float, parameters):
    """Capacitance C_acc [m^3/Pa] of eq 4.22 and its derivative dC/dp [m^3/Pa^2] at the gauge pressure."""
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
    gamma = parameters[GAS_ADIABATIC_EXPONENT]
    gas = gas_volume(pressure, parameters)
    oil = parameters[ACCUMULATOR_VOLUME] + parameters[ACCUMULATOR_DEAD_VOLUME] - gas
    capacitance = oil / beta
    slope = -oil * beta_slope / (beta * beta)
    absolute = oil_properties.absolute_pressure(pressure)
    if absolute > oil_properties.absolute_pressure(parameters[ACCUMULATOR_PRECHARGE_PRESSURE]):
        gas_term = gas / (gamma * absolute)  # = -dV_g/dp
        capacitance += gas_term
        # d/dp of V_f/beta gains (dV_f/dp)/beta = gas_term/beta; d/dp of gas_term = -gas_term (1 + 1/gamma)/p
        slope += gas_term / beta - gas_term * (1.0 + 1.0 / gamma) / absolute
    return capacitance, slope

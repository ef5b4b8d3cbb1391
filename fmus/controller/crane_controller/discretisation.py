"""From a continuous first-order design to the difference equation that runs every sample.

Every linear block of the controller (the PI integrator, the lead network, the high-pass pressure filter) is a
transfer function of first order, b(s)/a(s) with deg b <= deg a <= 1. At design time it is turned into a
state-space model, discretised with :func:`scipy.signal.cont2discrete`, and stepped as

    y[k]   = C x[k] + D u[k]
    x[k+1] = A x[k] + B u[k]

with scalar A, B, C, D. Two methods are offered:

``"tustin"``
    The bilinear transform s = (2/T)(z - 1)/(z + 1): the frequency response matches the continuous one up to
    the frequency warping (2/T) tan(omega T/2), a 0.08 % shift at 100 rad/s for T = 1 ms.
``"exact"``
    The zero-order-hold equivalent: exact at the sampling instants for an input held constant over each
    sample (as the real target holds its measurements), i.e. step responses agree exactly at the samples.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.signal import cont2discrete, tf2ss

DISCRETISATION_METHODS = ("tustin", "exact")
"""Names accepted by :func:`discretise_first_order`; the FMU parameter numbers them 0 and 1."""

_SCIPY_METHOD = {"tustin": "bilinear", "exact": "zoh"}


class FirstOrderSection:
    """A discretised first-order transfer function with one scalar state.

    Build it with :func:`discretise_first_order`. ``update(u)`` returns y[k] and advances the state;
    ``output(u)`` returns y[k] without advancing (used to test a candidate output).
    """

    __slots__ = ("a", "b", "c", "d", "state")

    def __init__(self, a: float, b: float, c: float, d: float) -> None:
        self.a = float(a)
        self.b = float(b)
        self.c = float(c)
        self.d = float(d)
        self.state = 0.0

    def output(self, u: float) -> float:
        """y[k] for input u[k] with the present state (no state change)."""
        return self.c * self.state + self.d * u

    def advance(self, u: float) -> None:
        """Move the state to x[k+1] for input u[k]."""
        self.state = self.a * self.state + self.b * u

    def update(self, u: float) -> float:
        """y[k] for input u[k]; then the state moves to x[k+1]."""
        y = self.c * self.state + self.d * u
        self.state = self.a * self.state + self.b * u
        return y

    def settle(self, u: float) -> None:
        """Put the state at the steady state for a constant input u (no transient afterwards).

        Needs a stable or pure-integrator-free section (A != 1); for an integrator use ``state = value``.
        """
        self.state = self.b * u / (1.0 - self.a)

    def steady_state_gain(self) -> float:
        """y/u for a constant input (infinite for an integrator)."""
        if self.a == 1.0:
            return float("inf")
        return self.c * self.b / (1.0 - self.a) + self.d


def discretise_first_order(
    numerator: Sequence[float], denominator: Sequence[float], sample_time: float, method: str
) -> FirstOrderSection:
    """Discretise b(s)/a(s) (coefficients in descending powers of s, order <= 1) by ``method``.

    ``sample_time`` [s]; ``method`` is ``"tustin"`` or ``"exact"`` (see the module docstring).
    """
    if method not in _SCIPY_METHOD:
        raise ValueError(f"unknown discretisation method {method!r}; use one of {DISCRETISATION_METHODS}")
    numerator = np.atleast_1d(np.asarray(numerator, dtype=float))
    denominator = np.atleast_1d(np.asarray(denominator, dtype=float))
    if len(denominator) != 2 or len(numerator) > 2 or denominator[0] == 0.0:
        raise ValueError("discretise_first_order needs a proper transfer function of first order")
    a, b, c, d = tf2ss(numerator, denominator)
    ad, bd, cd, dd, _ = cont2discrete((a, b, c, d), sample_time, method=_SCIPY_METHOD[method])
    return FirstOrderSection(ad[0, 0], bd[0, 0], cd[0, 0], dd[0, 0])


def discrete_frequency_response(section: FirstOrderSection, frequencies: np.ndarray, sample_time: float):
    """Complex response H(e^{j omega T}) of a section at angular frequencies ``frequencies`` [rad/s]."""
    z = np.exp(1j * np.asarray(frequencies, dtype=float) * sample_time)
    return section.c * section.b / (z - section.a) + section.d

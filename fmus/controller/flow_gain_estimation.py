"""Online estimate of the pump's effective flow gain, per direction of flow (beyond the thesis).

The velocity feed-forward (eq 7.2) turns the flow the moving piston needs into a motor speed with the
identified K_V eta_p. A real pump's flow gain drifts off that by several per cent with temperature, speed,
pressure and wear, and the feed-forward then asks the proportional loop for the rest: at 2800 rpm a 10 %
shortfall is about 29 rad/s, which P 1758 gives only from a 16 mrad angle error (9 mm of piston).

The estimate. With the POCVs open the pump's A port feeds the piston, the oil compressed in V_A + V_PA and
the leakage (eq 7.1 with the chamber's compressibility, eq 4.27):

    g K_V eta_p omega_act = A_p x_dot + (V_A + V_PA)/beta_eff dp_A/dt + Q_leak

where g is the flow gain relative to the model's (1: K_V eta_p as identified). The leakage estimate
(``leakage_estimation.py``) is learnt at rest from the same balance without the piston, so it reads
Q_leak/g: its leakage-replacing speed omega_L = m_hat (K_L,int (p_PA - p_PB) + K_L,ext (p_PA - p_acc))/(K_V
eta_p) is the motor speed that the leak takes whatever g is. Dividing by K_V eta_p, in motor-speed units:

    g_measured = (omega_piston + omega_compression) / (omega_act - omega_L)

with omega_piston = A_p dx/dtheta1 theta1_dot/(K_V eta_p) and omega_compression the compressibility speed of
the measured p_A (``reference_pressure.compressibility_speed``, with the controller's assumed air content).
theta1_dot, omega_act and dp_A/dt pass through the same first-order lag, so that the ratio compares signals of
the same delay.

The pump's volumetric loss (eq 6.14; the hydraulics' Q_v = (1 - eta_p) K_V |omega| from the port at the
higher pressure) flows from A to B whichever way the motor turns: raising, the pump delivers K_V eta_p omega,
lowering it takes K_V (2 - eta_p) omega from A. A displacement error scales both directions alike, a
volumetric efficiency error moves them apart. So there are two estimates, g_raise for omega_act - omega_L > 0
and g_lower for < 0, each learnt in its own direction and applied to the feed-forwards of that direction.

When it learns. Only where the balance identifies g: in the position modes with the POCVs open and open in
the sample before (not while they hold, not in the reopening), with the speed reference not at its limit
(at saturation the loop is open and nothing of the feed-forward is seen), and with |omega_act - omega_L| of at
least ``MINIMUM_DELIVERED_SPEED``, so that at rest and while the boom settles, where the ratio is a small
number over another, the estimate holds. Each sample moves g by ``factor`` (the lag of the adaptation
time constant) towards g_measured, by at most ``largest_change`` (the rate limit), and keeps it within
[``lowest``, ``highest``].

Each sample is compiled (:func:`lagged_rate`, :func:`measured_flow_gain`, :func:`learned_flow_gain`), called
by the supervisor's kernel and by :class:`FlowGainEstimator`.
"""

from __future__ import annotations

from numba import njit

from .discretisation import python_max, python_min
from .rig_constants import DISPLACEMENT_PER_RADIAN, PISTON_AREA, VOLUMETRIC_EFFICIENCY

FLOW_GAIN_TIME_CONSTANT = 0.25
"""[s] of the adaptation's first-order lag.

Five times the 50 ms lag of the differentiated angle, so that the reading's own transients pass before they
count; and short against the benchmark's moves (2.8 s at 2800 rpm, 7.8 s at 1000 rpm), so that g is within
2 % of a 10 % error about 0.4 s into the cruise. The boom's resonance (11.93 rad/s, section 7.4) reaches the
reading attenuated 3.1 times.
"""

FLOW_GAIN_RATE_LIMIT = 1.0
"""[1/s] the largest rate of change of g: a 10 % error is learnt at the lag's own pace (0.4 /s at first), a
glitch in one sample moves g by 0.1 % at most."""

FLOW_GAIN_BOUNDS = (0.75, 1.25)
"""[-] g stays within these: +-25 % of the identified K_V eta_p, over twice the +-10 % a pump of this design
drifts; a sensor fault cannot take the feed-forward further off."""

MINIMUM_DELIVERED_SPEED = 50.0
"""[rad/s] below this |omega_act - omega_L| g holds.

The reading's errors do not scale with the speed: an error of the leakage estimate (1.1 rad/s per unit of m
at 75 bar) reads as 2 % of g at 50 rad/s when m_hat is off by 1 (on a 6.35x pump, 16 %); the compressibility
speed with 2 % air instead of the assumed 0.9 % is off by 1.7x in the ramps. 50 rad/s (480 rpm) is half the
1000 rpm trajectory's peak and an eighth of the 2800 rpm one's."""


@njit(cache=True)
def lagged_rate(factor: float, sample_time: float, previous: float, rate: float, value: float) -> float:
    """The derivative of ``value`` through a first-order lag (``factor`` = T/(T + time constant)): a
    backward difference from ``previous`` (NaN: the first sample, ``rate`` kept)."""
    if previous != previous:
        return rate
    return rate + factor * ((value - previous) / sample_time - rate)


@njit(cache=True)
def measured_flow_gain(
    piston_velocity: float, compression_speed: float, motor_speed: float, leakage_speed: float
) -> float:
    """g_measured [-]: the piston's and the compression's speeds over the speed the pump delivers with.

    ``piston_velocity`` x_dot [m/s]; ``compression_speed`` (V_A + V_PA)/beta_eff dp_A/dt/(K_V eta_p),
    ``motor_speed`` omega_act and ``leakage_speed`` omega_L [rad/s], all lagged alike. NaN below
    MINIMUM_DELIVERED_SPEED (not identifiable).
    """
    delivered = motor_speed - leakage_speed
    if not abs(delivered) >= MINIMUM_DELIVERED_SPEED:  # also NaN
        return float("nan")
    piston_speed = piston_velocity * PISTON_AREA / (DISPLACEMENT_PER_RADIAN * VOLUMETRIC_EFFICIENCY)
    return (piston_speed + compression_speed) / delivered


@njit(cache=True)
def learned_flow_gain(
    factor: float, largest_change: float, lowest: float, highest: float, gain: float, measured: float
) -> float:
    """g after one sample: moved by ``factor`` towards ``measured`` (NaN: g holds), by at most
    ``largest_change``, within [``lowest``, ``highest``]."""
    if measured != measured:
        return gain
    change = python_min(python_max(factor * (measured - gain), -largest_change), largest_change)
    return python_min(python_max(gain + change, lowest), highest)


@njit(cache=True)
def gain_of_direction(flow: float, raising: float, lowering: float) -> float:
    """The estimate that converts a flow [any unit] out of the pump's A port: ``raising`` for > 0, else
    ``lowering``."""
    return raising if flow > 0.0 else lowering


class FlowGainEstimator:
    """g_raise and g_lower, the pump's flow gain relative to the model's in each direction (1 = nominal).

    ``learn(...)`` in the samples the flow gain is identifiable (the module docstring), with the lagged
    measurements; :meth:`gain` the estimate for a flow of a sign.
    """

    __slots__ = ("factor", "highest", "largest_change", "lowering", "lowest", "raising")

    def __init__(
        self,
        sample_time: float,
        time_constant: float = FLOW_GAIN_TIME_CONSTANT,
        rate_limit: float = FLOW_GAIN_RATE_LIMIT,
        bounds: tuple[float, float] = FLOW_GAIN_BOUNDS,
    ) -> None:
        self.factor = float(sample_time) / (float(sample_time) + float(time_constant))  # backward-Euler lag
        self.largest_change = float(rate_limit) * float(sample_time)
        self.lowest, self.highest = float(bounds[0]), float(bounds[1])
        self.raising = 1.0
        self.lowering = 1.0

    def learn(
        self, piston_velocity: float, compression_speed: float, motor_speed: float, leakage_speed: float
    ) -> float:
        """One identifiable sample (:func:`measured_flow_gain`): the estimate of the delivered speed's
        direction moves towards the reading; return it."""
        measured = measured_flow_gain(piston_velocity, compression_speed, motor_speed, leakage_speed)
        if motor_speed - leakage_speed > 0.0:
            self.raising = learned_flow_gain(
                self.factor, self.largest_change, self.lowest, self.highest, self.raising, measured
            )
            return self.raising
        self.lowering = learned_flow_gain(
            self.factor, self.largest_change, self.lowest, self.highest, self.lowering, measured
        )
        return self.lowering

    def gain(self, flow: float) -> float:
        """The estimate for a flow [any unit] out of the pump's A port (> 0 raising, else lowering)."""
        return gain_of_direction(flow, self.raising, self.lowering)

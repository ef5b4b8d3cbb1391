"""Feed-forwards to the motor speed reference: VFF (section 7.2) and FFF/PFF at the reopening (section 11.3).

Velocity feed-forward, VFF (eq 7.1-7.4)
    The pump must deliver the flow the moving piston displaces plus what leaks away:

        x_dot A_p ~ K_V omega_act eta_p - Q_ext,A - Q_int                            (eq 7.1)
        omega_VFF = (x_dot_ref A_p + Q_ext,A + Q_int) / (K_V eta_p)                  (eq 7.2)
        x_dot_ref = dx/dtheta1(theta1_ref) * theta1_dot_ref                          (eq 7.3, 4.41)

    with the leakages of the pump model (section 4.2.1, model notes item 1): Q_ext,A = K_L,ext (p_PA - p_acc),
    Q_int = K_L,int (p_PA - p_PB). The controller measures p_B on the cylinder, which equals p_PB while the
    POCVs are open (the only time VFF runs). ``leakage_compensation=False`` keeps only
    x_dot_ref A_p/(K_V eta_p).

Flow feed-forward, FFF (eq 11.1)
    When the POCVs reopen, the 3/2 pilot valve connects the pilot volume V_3/2 (at p_acc while the POCVs
    were closed) to chamber A, and Q_in = x_v K_3/2 sqrt(|p_A,con - p_3/2|) flows out of chamber A (eq I.1,
    I.3); the pump should deliver it. The controller cannot measure p_3/2 or x_v, so it runs the model of
    appendix I along: x_v is a first-order lag (time constant tau_3/2) from 0 to 1, and

        d p_3/2/dt = Q_in beta_eff(p_3/2) / V_3/2                                                 (eq I.2)

    which, with x_v and beta_eff held over one sample, has the exact solution
    sqrt(p_A,con - p_3/2(t + T)) = sqrt(p_A,con - p_3/2(t)) - x_v K_3/2 beta T / (2 V_3/2) (beta is taken
    at a predicted mid-sample pressure, since it changes fast at low pressure). The return flow
    Q_out through the (1 - x_v) port is left out: it vanishes once the spool has switched. The speed is
    omega_FFF = s_FFF Q_in / (K_V eta_p) with the scale factor s_FFF: the thesis scales the FFF down because
    unscaled it asks for more than the motor can give (section 11.3.2; the factor is not stated).

Pressure feed-forward, PFF (eq 11.2)
    omega_PFF = K_p,PFF sqrt(|p_A,con - p_A|), K_p,PFF = 2.264e-5 (appendix J), with the sign of
    p_A,con - p_A so that it always pushes p_A back towards p_A,con. Appendix J designs K_p,PFF as a P gain on
    the pressure error (unit (rad/s)/Pa; GM 30 dB on the chamber-A pressure model), while eq 11.2 applies it
    to a square root, which makes the term tiny (0.02 rad/s at 11 bar). Both readings are offered:
    ``square_root=True`` is eq 11.2 as printed, ``False`` is the linear law of the appendix J design.

Each is a compiled function (:func:`velocity_feedforward`, :func:`flow_feedforward`,
:func:`pressure_feedforward`) that the supervisor's kernel calls; :class:`ReopeningFlowFeedForward` runs
the FFF on its own.
"""

from __future__ import annotations

import math

from numba import njit

from ..common.oil_properties import AIR_VOLUME_FRACTION, effective_bulk_modulus
from .discretisation import python_max, python_min
from .rig_constants import (
    DISPLACEMENT_PER_RADIAN,
    EXTERNAL_LEAKAGE_COEFFICIENT,
    INTERNAL_LEAKAGE_COEFFICIENT,
    PISTON_AREA,
    VOLUMETRIC_EFFICIENCY,
)

PILOT_VALVE_FLOW_GAIN = 5.0e-7
"""K_3/2 [m^3/(s sqrt(Pa))]: about 20 l/min at 4 bar (model notes item 15)."""

PILOT_VOLUME = 1.5e-4
"""V_3/2 [m^3] (model notes item 15)."""

PILOT_SPOOL_TIME_CONSTANT = 0.025
"""tau_3/2 [s], the 3/2 valve's spool lag (model notes item 15: 20-30 ms)."""

FLOW_FEEDFORWARD_SCALE = 0.3
"""s_FFF [-]: the thesis scales the FFF down without giving the factor; 0.3 keeps the peak near 250 rad/s."""

PRESSURE_FEEDFORWARD_GAIN = 2.264e-5
"""K_p,PFF (appendix J, eq J.4): (rad/s)/sqrt(Pa) in eq 11.2, (rad/s)/Pa in the linear reading."""


@njit(cache=True)
def velocity_feedforward(
    cylinder_velocity_reference: float,
    pump_pressure_a: float,
    pump_pressure_b: float,
    accumulator_pressure: float,
    leakage_compensation: bool = True,
    leakage_multiplier: float = 1.0,
    flow_gain: float = 1.0,
) -> float:
    """omega_VFF [rad/s] (eq 7.2) for x_dot_ref [m/s] and the pump-side pressures p_PA, p_PB, p_acc [Pa].

    ``leakage_multiplier`` scales the nominal leakage coefficients (1: the thesis; an online estimate, see
    ``leakage_estimation.py``); ``flow_gain`` divides the piston's flow (1: the thesis' K_V eta_p; an online
    estimate, ``flow_gain_estimation.py``: the leakage estimate already reads the leak in motor speed).
    """
    flow = cylinder_velocity_reference * PISTON_AREA / flow_gain
    if leakage_compensation:
        flow += leakage_multiplier * EXTERNAL_LEAKAGE_COEFFICIENT * (pump_pressure_a - accumulator_pressure)
        flow += leakage_multiplier * INTERNAL_LEAKAGE_COEFFICIENT * (pump_pressure_a - pump_pressure_b)
    return flow / (DISPLACEMENT_PER_RADIAN * VOLUMETRIC_EFFICIENCY)


@njit(cache=True)
def flow_feedforward(
    scale: float,
    flow_gain: float,
    volume: float,
    spool_time_constant: float,
    air_volume_fraction: float,
    closing_pressure: float,
    pilot_pressure: float,
    time: float,
    sample_time: float,
) -> tuple[float, float]:
    """(omega_FFF [rad/s], p_3/2 [Pa] at the sample's end) of one sample (eq 11.1, appendix I).

    omega_FFF is the scaled mean of Q_in over the coming sample, at ``time`` [s] since the POCVs opened,
    from p_3/2 = ``pilot_pressure`` towards p_A,con = ``closing_pressure`` [Pa]. Within the sample x_v is
    taken at the midpoint and beta_eff (eq 4.26, with the assumed ``air_volume_fraction``) at a predicted
    midpoint pressure; the volume taken in is V_3/2 times the integral of dp/beta_eff(p) (Simpson's rule),
    since the oil in V_3/2 is compressed, not displaced.
    """

    def beta(pressure: float) -> float:
        return effective_bulk_modulus(pressure, air_volume_fraction=air_volume_fraction)

    spool = 1.0 - math.exp(-(time + 0.5 * sample_time) / spool_time_constant)  # x_v (appendix I)
    start = pilot_pressure
    target = closing_pressure
    root = math.sqrt(python_max(target - start, 0.0))
    gain = spool * flow_gain / volume  # d p/dt = gain beta(p) sqrt(p_A,con - p)
    predicted_root = python_max(root - 0.25 * gain * beta(start) * sample_time, 0.0)
    middle = target - predicted_root * predicted_root
    new_root = python_max(root - 0.5 * gain * beta(middle) * sample_time, 0.0)
    end = target - new_root * new_root
    middle = 0.5 * (start + end)
    compliance = (1.0 / beta(start) + 4.0 / beta(middle) + 1.0 / beta(end)) / 6.0
    flow = (end - start) * compliance * volume / sample_time  # mean Q_in [m^3/s]
    return scale * flow / (DISPLACEMENT_PER_RADIAN * VOLUMETRIC_EFFICIENCY), end


@njit(cache=True)
def flow_feedforward_start(closing_pressure: float, accumulator_pressure: float) -> float:
    """p_3/2 [Pa] as the POCVs open: the pilot volume was at p_acc, at most p_A,con."""
    return python_min(accumulator_pressure, closing_pressure)


class ReopeningFlowFeedForward:
    """eq 11.1 with the appendix I pilot-valve model run inside the controller.

    ``start(p_A,con, p_acc)`` when the POCVs open; then ``update(dt) -> omega_FFF`` [rad/s] each sample
    (:func:`flow_feedforward`).
    """

    __slots__ = (
        "air_volume_fraction",
        "flow_gain",
        "pilot_pressure",
        "scale",
        "spool_time_constant",
        "target_pressure",
        "time",
        "volume",
    )

    def __init__(
        self,
        scale: float = FLOW_FEEDFORWARD_SCALE,
        flow_gain: float = PILOT_VALVE_FLOW_GAIN,
        volume: float = PILOT_VOLUME,
        spool_time_constant: float = PILOT_SPOOL_TIME_CONSTANT,
        air_volume_fraction: float = AIR_VOLUME_FRACTION,
    ) -> None:
        self.scale = float(scale)
        self.air_volume_fraction = float(air_volume_fraction)  # the oil model's (eq 4.26)
        self.flow_gain = float(flow_gain)
        self.volume = float(volume)
        self.spool_time_constant = float(spool_time_constant)
        self.target_pressure = 0.0  # p_A,con [Pa]
        self.pilot_pressure = 0.0  # p_3/2 [Pa], the model's estimate
        self.time = 0.0  # since the POCVs opened [s]

    def start(self, closing_pressure: float, accumulator_pressure: float) -> None:
        """The POCVs open now: p_3/2 starts at p_acc [Pa], the spool at x_v = 0."""
        self.target_pressure = float(closing_pressure)
        self.pilot_pressure = flow_feedforward_start(self.target_pressure, float(accumulator_pressure))
        self.time = 0.0

    def update(self, sample_time: float) -> float:
        """omega_FFF [rad/s] of the coming sample (:func:`flow_feedforward`); advances the pilot model."""
        speed, self.pilot_pressure = flow_feedforward(
            self.scale,
            self.flow_gain,
            self.volume,
            self.spool_time_constant,
            self.air_volume_fraction,
            self.target_pressure,
            self.pilot_pressure,
            self.time,
            sample_time,
        )
        self.time += sample_time
        return speed


@njit(cache=True)
def pressure_feedforward(
    closing_pressure: float,
    chamber_pressure: float,
    gain: float = PRESSURE_FEEDFORWARD_GAIN,
    square_root: bool = True,
) -> float:
    """omega_PFF [rad/s] (eq 11.2) from p_A,con and p_A [Pa]; see the module docstring for the two laws."""
    error = closing_pressure - chamber_pressure
    if square_root:
        return math.copysign(gain * math.sqrt(abs(error)), error)
    return gain * error

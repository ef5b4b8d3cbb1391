"""Online estimate of the pump's effective flow gain, per direction of flow (beyond the thesis).

The velocity feed-forward (eq 7.2) turns the flow the moving piston needs into a motor speed with the
identified K_V eta_p. A real pump's flow gain drifts off that by several per cent with temperature, speed,
pressure and wear, and the feed-forward then asks the proportional loop for the rest: at 2800 rpm a 10 %
shortfall is about 29 rad/s, which P 1758 gives only from a 16 mrad angle error (9 mm of piston).

The reading: volumes, not flows. With the POCVs open the pump's A port feeds the piston, the oil compressed
in V_A + V_PA and the leakage (eq 7.1 with the chamber's compressibility, eq 4.27). Integrated over a window
[t_0, t] of one move:

    g K_V eta_p integral(omega_act - omega_L) = A_p (x(t) - x(t_0)) + C (p_A(t) - p_A(t_0)) + C_PA Delta p_PA

where g is the flow gain relative to the model's (1: K_V eta_p as identified), omega_L the leakage
estimate's leakage-replacing speed (``leakage_estimation.py`` learns it at rest from the same balance, so it
is the motor speed the leak takes whatever g is) and C = V_A(x)/beta_eff, C_PA = V_PA/beta_eff the
chambers' compliances. Divided by K_V eta_p, every term is a motor angle [rad]:

    g_measured = (phi_piston + phi_compression) / phi_delivered

The piston's volume grows with the move; the compression enters only as the pressure difference between the
window's ends, a few bar against the tens of millimetres of piston moved, so the assumed air content (which
sets beta_eff) and the boom's oscillation (which moves x and p_A back and forth) hardly count. The reading
takes no derivative and no lag: the angle, the pressures and the motor speed as measured.

The pump's volumetric loss (eq 6.14; the hydraulics' Q_v = (1 - eta_p) K_V |omega| from the port at the
higher pressure) flows from A to B whichever way the motor turns: raising, the pump delivers K_V eta_p omega,
lowering it takes K_V (2 - eta_p) omega from A. A displacement error scales both directions alike, a
volumetric efficiency error moves them apart. So there are two estimates, g_raise for a window delivering
into A and g_lower for one taking from A, each learnt in its own direction.

When it learns. A window opens in the position modes with the POCVs open now and in the sample before, when
|omega_act - omega_L| first reaches ``MINIMUM_DELIVERED_SPEED``, and closes with the POCVs, outside the
position modes, or when the delivered speed reaches that speed the other way (a new window opens there).
g moves only once the window has delivered ``MINIMUM_DELIVERED_ANGLE`` (before, the ratio is a small number
over another) and while the boom moves (|omega_act - omega_L| at least ``MINIMUM_DELIVERED_SPEED``: at rest
the window's sum gathers only the leakage estimate's error). Each such sample moves g by ``factor`` (the lag
of the adaptation time constant) towards g_measured, by at most ``largest_change`` (the rate limit), and
keeps it within [``lowest``, ``highest``].

The oil's compliance. The same fit reads s, the chambers' compliance against the one of the assumed air
(:func:`measured_compliance`), in a window's samples from ``MINIMUM_DELIVERED_ANGLE`` to
``COMPLIANCE_READING_ANGLE``; the supervisor's kernel learns one s (both directions compress the same oil)
with the same lag and rate limit within ``COMPLIANCE_BOUNDS``, and its compressibility feed-forward asks s
times the assumed compression.

Each concept is one compiled function (:func:`next_window`, :func:`measured_flow_gain`,
:func:`measured_compliance`, :func:`window_compliance`, :func:`learned_flow_gain`, :func:`gain_of_direction`),
called by the supervisor's kernel and (but s) by :class:`FlowGainEstimator`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .discretisation import python_max, python_min
from .reference_pressure import RigidBoomModel, compressibility_speed
from .rig_constants import DISPLACEMENT_PER_RADIAN, PISTON_AREA, VOLUMETRIC_EFFICIENCY

FLOW_GAIN_TIME_CONSTANT = 0.1
"""[s] of the adaptation's first-order lag.

Short against the benchmark's moves (2.8 s at 2800 rpm, 7.8 s at 1000 rpm), so that g is within 2 % of a
10 % error about 0.4 s after the window's first reading; what is left of the boom's oscillation in the
window's reading (11.93 rad/s, section 7.4) reaches g attenuated 3.1 times more.
"""

FLOW_GAIN_RATE_LIMIT = 2.0
"""[1/s] the largest rate of change of g: a 10 % error is learnt at the lag's own pace (0.4 /s at first), a
glitch in one sample moves g by 0.1 % at most."""

FLOW_GAIN_BOUNDS = (0.75, 1.25)
"""[-] g stays within these: +-25 % of the identified K_V eta_p, over twice the +-10 % a pump of this design
drifts; a sensor fault cannot take the feed-forward further off."""

MINIMUM_DELIVERED_SPEED = 50.0
"""[rad/s] |omega_act - omega_L| from which the boom counts as moving: a window opens, and g learns.

Below it the window's sum gathers mostly the leakage estimate's error (1.1 rad/s per unit of m at 75 bar).
50 rad/s (480 rpm) is half the 1000 rpm trajectory's peak and an eighth of the 2800 rpm one's."""

MINIMUM_DELIVERED_ANGLE = 20.0
"""[rad] of motor (32 cm^3 of oil, 10 mm of piston) a window delivers before its reading counts.

Below it the window's samples span too little of the move for two unknowns: the boom's oscillation moves the
piston by about 1 mm (2 rad of motor), a tenth of the window. 20 rad is 0.15 s into a 2800 rpm move and
0.3 s into a 1000 rpm one."""

SMALLEST_INDEPENDENCE = 0.01
"""[-] the least ``1 - (sum D phi)^2 / (sum D^2 sum phi^2)`` for a reading of g and s together: below it the
compression angles rise and fall with the delivered angle (they are collinear, or phi stays 0) and the balance
cannot tell g from s; g is then fitted alone with the assumed compliance (s = 1)."""

COMPLIANCE_BOUNDS = (0.25, 4.0)
"""[-] the oil's compliance s against the assumed one stays within these: 0.25 is below what oil without
air reads against the assumed 0.9 % at the benchmark's pressures, 4 over twice what 2 % air reads (about
1.8)."""

COMPLIANCE_READING_ANGLE = 150.0
"""[rad] of motor (about the 2800 rpm trajectory's acceleration phase, 1 s) up to which a window reads s.

s is identifiable where the compression changes apart from the delivered angle: in the ramp at the start of
a move, where p_A changes by 10-20 bar within tens of rad. Later in the move what the balance leaves out (the
leakage model's error, which grows with the integral of the pressure, the boom's oscillation) moves with phi
and reads as s: on the benchmark's move up with the model's own air the whole window reads s up to 1.3, its
first 150 rad 1.07; with 2 % air 1.72-1.77 there (docs/controller.md)."""

# the window's entries (next_window, window_reading)
WINDOW_DIRECTION, WINDOW_DELIVERED_ANGLE, WINDOW_START_POSITION = 0, 1, 2
WINDOW_START_PRESSURE, WINDOW_START_PUMP_PRESSURE = 3, 4
WINDOW_SUMS = 5  # sum D^2, sum D phi, sum phi^2, sum D y, sum phi y over the window's samples
WINDOW_SIZE = 10


@njit(cache=True)
def next_window(
    window,
    balance_holds: bool,
    delivered_speed: float,
    position: float,
    pressure: float,
    pump_pressure: float,
) -> bool:
    """Open, restart or close the ``window`` (WINDOW_SIZE values: direction +1 raising, -1 lowering, 0
    closed; the motor angle delivered [rad]; x [m], p_A and p_PA [Pa] at its start; the reading's sums) for
    this sample; return whether a window is open.

    It closes where the balance does not hold (``balance_holds`` False: the POCVs shut, outside the position
    modes) and opens, or restarts, where ``delivered_speed`` omega_act - omega_L [rad/s] reaches
    MINIMUM_DELIVERED_SPEED in a direction other than its own."""
    if not balance_holds:
        window[WINDOW_DIRECTION] = 0.0
        return False
    direction = 1.0 if delivered_speed > 0.0 else -1.0
    if abs(delivered_speed) >= MINIMUM_DELIVERED_SPEED and window[WINDOW_DIRECTION] != direction:
        window[WINDOW_DIRECTION] = direction
        window[WINDOW_DELIVERED_ANGLE] = 0.0
        window[WINDOW_START_POSITION] = position
        window[WINDOW_START_PRESSURE] = pressure
        window[WINDOW_START_PUMP_PRESSURE] = pump_pressure
        window[WINDOW_SUMS:WINDOW_SIZE] = 0.0
    return window[WINDOW_DIRECTION] != 0.0


@njit(cache=True)
def window_compression_angle(
    window,
    a_side_dead_volume: float,
    pump_line_volume: float,
    air_volume_fraction: float,
    position: float,
    pressure: float,
    pump_pressure: float,
) -> float:
    """phi [rad]: the motor angle that compressed the oil since the window's start with the assumed air
    content, V_A(x) at p_A and V_PA at p_PA, each at the mean of the window's ends
    (:func:`reference_pressure.compressibility_speed` over the pressure difference)."""
    start_pressure = window[WINDOW_START_PRESSURE]
    start_pump_pressure = window[WINDOW_START_PUMP_PRESSURE]
    return compressibility_speed(
        a_side_dead_volume,
        0.0,
        air_volume_fraction,
        position,
        0.5 * (start_pressure + pressure),
        pressure - start_pressure,
    ) + compressibility_speed(
        0.0,
        pump_line_volume,
        air_volume_fraction,
        0.0,
        0.5 * (start_pump_pressure + pump_pressure),
        pump_pressure - start_pump_pressure,
    )


@njit(cache=True)
def window_reading(
    window, piston_travel: float, compression_angle: float, delivered_speed: float, sample_time: float
) -> float:
    """Add this sample to an open ``window`` and return its reading g_measured [-] (NaN: not identifiable).

    ``piston_travel`` x - x(t_0) [m]; ``compression_angle`` phi, the compression (C Delta p_A + C_PA
    Delta p_PA)/(K_V eta_p) [rad] since the window's start with the assumed air content;
    ``delivered_speed`` omega_act - omega_L [rad/s] over the coming sample. The sample's point is (D, phi, y)
    with D the angle delivered up to this sample and y the piston's angle A_p (x - x(t_0))/(K_V eta_p); the
    reading is the least-squares g of y = g D - s phi over the window's points (s: the compliance's scale
    against the assumed one), NaN before MINIMUM_DELIVERED_ANGLE or with the points collinear
    (SMALLEST_INDEPENDENCE)."""
    delivered = window[WINDOW_DELIVERED_ANGLE]
    piston_angle = piston_travel * PISTON_AREA / (DISPLACEMENT_PER_RADIAN * VOLUMETRIC_EFFICIENCY)
    window[WINDOW_SUMS] += delivered * delivered
    window[WINDOW_SUMS + 1] += delivered * compression_angle
    window[WINDOW_SUMS + 2] += compression_angle * compression_angle
    window[WINDOW_SUMS + 3] += delivered * piston_angle
    window[WINDOW_SUMS + 4] += compression_angle * piston_angle
    window[WINDOW_DELIVERED_ANGLE] = delivered + delivered_speed * sample_time
    if not abs(delivered) >= MINIMUM_DELIVERED_ANGLE:  # also NaN
        return float("nan")
    return measured_flow_gain(
        window[WINDOW_SUMS],
        window[WINDOW_SUMS + 1],
        window[WINDOW_SUMS + 2],
        window[WINDOW_SUMS + 3],
        window[WINDOW_SUMS + 4],
    )


@njit(cache=True)
def fit_determinant(
    delivered_squares: float, delivered_compression: float, compression_squares: float
) -> float:
    """sum D^2 sum phi^2 - (sum D phi)^2, the determinant of the normal equations of the fit of
    y = g D - s phi; 0 where the points are collinear (at most SMALLEST_INDEPENDENCE of sum D^2 sum phi^2,
    or NaN sums): there g and s cannot be told apart."""
    determinant = delivered_squares * compression_squares - delivered_compression * delivered_compression
    if determinant > SMALLEST_INDEPENDENCE * delivered_squares * compression_squares:
        return determinant
    return 0.0


@njit(cache=True)
def measured_flow_gain(
    delivered_squares: float,
    delivered_compression: float,
    compression_squares: float,
    delivered_piston: float,
    compression_piston: float,
) -> float:
    """g [-] of the least-squares fit of y = g D - s phi from the window's sums (sum D^2, sum D phi,
    sum phi^2, sum D y, sum phi y; any consistent unit). Where the points are collinear
    (SMALLEST_INDEPENDENCE) or phi does not change, the fit of g alone with s = 1 (the assumed compliance);
    NaN without a delivered angle."""
    if not delivered_squares > 0.0:
        return float("nan")
    determinant = fit_determinant(delivered_squares, delivered_compression, compression_squares)
    if determinant > 0.0:
        return (
            delivered_piston * compression_squares - delivered_compression * compression_piston
        ) / determinant
    return (delivered_piston + delivered_compression) / delivered_squares  # s = 1: the assumed compliance


@njit(cache=True)
def measured_compliance(
    delivered_squares: float,
    delivered_compression: float,
    compression_squares: float,
    delivered_piston: float,
    compression_piston: float,
) -> float:
    """s [-] of the least-squares fit of y = g D - s phi from the window's sums (as
    :func:`measured_flow_gain`): (sum D phi sum D y - sum D^2 sum phi y)/determinant; NaN where the points
    are collinear (SMALLEST_INDEPENDENCE) or nothing was delivered."""
    determinant = fit_determinant(delivered_squares, delivered_compression, compression_squares)
    if not determinant > 0.0:
        return float("nan")
    return (delivered_compression * delivered_piston - delivered_squares * compression_piston) / determinant


@njit(cache=True)
def window_compliance(window) -> float:
    """s [-] of an open ``window`` after :func:`window_reading` (NaN before MINIMUM_DELIVERED_ANGLE or with
    its points collinear)."""
    delivered = abs(window[WINDOW_DELIVERED_ANGLE])
    if not MINIMUM_DELIVERED_ANGLE <= delivered <= COMPLIANCE_READING_ANGLE:
        return float("nan")
    return measured_compliance(
        window[WINDOW_SUMS],
        window[WINDOW_SUMS + 1],
        window[WINDOW_SUMS + 2],
        window[WINDOW_SUMS + 3],
        window[WINDOW_SUMS + 4],
    )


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

    :meth:`learn` once a sample with the measured signals (the module docstring); :meth:`gain` the estimate
    for a flow of a sign.
    """

    __slots__ = ("factor", "highest", "largest_change", "lowering", "lowest", "raising", "volumes", "window")

    def __init__(
        self,
        sample_time: float,
        time_constant: float = FLOW_GAIN_TIME_CONSTANT,
        rate_limit: float = FLOW_GAIN_RATE_LIMIT,
        bounds: tuple[float, float] = FLOW_GAIN_BOUNDS,
        volumes: tuple[float, float, float] | None = None,
    ) -> None:
        self.factor = float(sample_time) / (float(sample_time) + float(time_constant))  # backward-Euler lag
        self.largest_change = float(rate_limit) * float(sample_time)
        self.lowest, self.highest = float(bounds[0]), float(bounds[1])
        self.volumes = RigidBoomModel().volumes() if volumes is None else volumes  # V_A,0, V_PA, air
        self.window = np.zeros(WINDOW_SIZE)
        self.raising = 1.0
        self.lowering = 1.0

    def learn(
        self,
        sample_time: float,
        balance_holds: bool,
        delivered_speed: float,
        position: float,
        pressure: float,
        pump_pressure: float,
    ) -> float:
        """One sample: ``delivered_speed`` omega_act - omega_L [rad/s], the piston's ``position`` x [m],
        ``pressure`` p_A and ``pump_pressure`` p_PA [Pa]; while the boom moves in an open window, the
        estimate of its direction moves towards the window's reading. Return that estimate (NaN: no
        window)."""
        if not next_window(self.window, balance_holds, delivered_speed, position, pressure, pump_pressure):
            return float("nan")
        compression = window_compression_angle(self.window, *self.volumes, position, pressure, pump_pressure)
        travel = position - self.window[WINDOW_START_POSITION]
        measured = window_reading(self.window, travel, compression, delivered_speed, sample_time)
        if not abs(delivered_speed) >= MINIMUM_DELIVERED_SPEED:
            measured = float("nan")  # at rest the window's sum gathers only the leakage estimate's error
        if self.window[WINDOW_DIRECTION] > 0.0:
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

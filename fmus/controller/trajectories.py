"""Reference trajectories for the boom angle theta1 (thesis section 7.1) and the open-loop steps of chapter 5.

Benchmark trajectories (section 7.1, figures 7.1-7.2)
    The acceleration reference is a series of ramps (piecewise linear in time); velocity and angle are its
    exact integrals. A move of the angle by Delta theta ramps the acceleration up and down again over two
    ramp times (the velocity rises along an S-curve to the cruise velocity), cruises, and mirrors that to
    stop. The benchmark is:

    1. initialisation: hold at the start angle, then move off the end stop to the low angle (-0.3 rad) and
       hold there while the pressure builds up;
    2. a wide move up to the high angle (+0.4 rad);
    3. the static hold at the high angle, during which the POCVs may close (the "hold window");
    4. the move back down to the low angle;
    5. the safety period: hold at the low angle, clear of the end stop, in case of an overshoot.

    The cruise velocity is chosen (by root finding, at design time) so that the peak volumetric motor speed
    A_p x_dot_ref/(K_V eta_p) is the stated one: about 1000 rpm (peak x_dot 0.051 m/s) or about 2800 rpm
    (0.142 m/s), never above the 3000 rpm limit. The angle-to-cylinder-velocity factor dx/dtheta1 (eq 4.41)
    is passed in, so this module needs no geometry of its own.

User trajectory
    A CSV file of ``time [s], theta1 [rad]`` rows (optionally a third column ``theta1_dot [rad/s]``), comma
    separated, ``#`` comments and one header line allowed. Between rows the angle is interpolated linearly;
    without a velocity column the velocity is the slope of the segment. Errors name the file and the line.

Open-loop steps (chapter 5, figure 5.1)
    The motor speed reference 0, +50 rpm, 0, -50 rpm, repeated, each for a segment duration.

Trajectory rate (a feed-rate override)
    The supervisor may advance a trajectory's clock tau slower than time, tau_dot = r <= 1, and follow
    theta(tau), r theta'(tau) and r^2 theta''(tau) + r_dot theta'(tau): the same path, slower. With the flow
    gain estimate on, r keeps the planned peak motor speed at the estimated flow gain below the speed limit
    (:func:`trajectory_rate_target`, :func:`next_trajectory_rate`; docs/controller.md).

A trajectory's samples are :func:`sample_knots` (compiled) on its :meth:`knot_table`, which the supervisor's
kernel and the trajectory classes both call; :func:`open_loop_speed` is compiled as well.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from .rig_constants import (
    BOOM_ANGLE_MAX,
    BOOM_ANGLE_MIN,
    DISPLACEMENT_PER_RADIAN,
    MOTOR_SPEED_LIMIT,
    PISTON_AREA,
    RAD_PER_S_PER_RPM,
    VOLUMETRIC_EFFICIENCY,
)

BENCHMARK_PEAK_MOTOR_SPEEDS = (1000.0 * RAD_PER_S_PER_RPM, 2800.0 * RAD_PER_S_PER_RPM)
"""Peak volumetric motor speeds of the two benchmark trajectories [rad/s] (sections 9.2.4 and 10.2)."""

LOW_ANGLE = -0.3
"""theta1 at the bottom of the benchmark [rad] (the linearisation point of section 6.4)."""

HIGH_ANGLE = 0.4
"""theta1 at the top of the benchmark [rad] (the model notes' closed-loop check: -0.3 -> +0.4 -> -0.3)."""

OPEN_LOOP_STEP_SPEED = 50.0 * RAD_PER_S_PER_RPM
"""The chapter 5 validation steps, +-50 rpm [rad/s]."""

OPEN_LOOP_SEGMENT_DURATION = 10.0
"""[s] each level of the chapter 5 steps is held this long."""


ACCELERATION_RAMPS, ANGLE_TABLE, ANGLE_AND_VELOCITY_TABLE = 1, 2, 3
"""The kinds of knot table (:func:`sample_knots`): acceleration ramps, rows of angles, rows of angles and
velocities."""


@njit(cache=True)
def _knot_index(times: np.ndarray, count: int, time: float) -> int:
    """bisect.bisect_right(times[:count], time) - 1, for times[0] < time < times[count - 1]."""
    low, high = 0, count
    while low < high:
        middle = (low + high) // 2
        if time < times[middle]:
            high = middle
        else:
            low = middle + 1
    return low - 1


@njit(cache=True)
def sample_knots(kind: int, table: np.ndarray, count: int, time: float) -> tuple[float, float, float]:
    """(theta1 [rad], theta1_dot [rad/s], theta1_ddot [rad/s^2]) at ``time`` [s] from the first ``count``
    knots of ``table`` (rows: times, angles, velocities, accelerations) of the kind ``kind``.

    ACCELERATION_RAMPS: the exact integrals of an acceleration linear between the knots, at rest before the
    first knot and moving at the last knot's velocity after the last. The tables: the angle linear between
    rows, the velocity the segment's slope (ANGLE_TABLE) or linear in the velocity column with its slope as
    the acceleration (ANGLE_AND_VELOCITY_TABLE); at rest outside the rows.
    """
    times = table[0]
    angles = table[1]
    velocities = table[2]
    if kind == ACCELERATION_RAMPS:
        accelerations = table[3]
        if time <= times[0]:
            return angles[0], 0.0, 0.0
        if time >= times[count - 1]:
            return angles[count - 1], velocities[count - 1], 0.0
        i = _knot_index(times, count, time)
        h = times[i + 1] - times[i]
        tau = time - times[i]
        a0 = accelerations[i]
        a1 = accelerations[i + 1]
        slope = (a1 - a0) / h
        velocity = velocities[i] + a0 * tau + 0.5 * slope * tau * tau
        angle = angles[i] + velocities[i] * tau + 0.5 * a0 * tau * tau + slope * tau**3.0 / 6.0
        return angle, velocity, a0 + tau / h * (a1 - a0)
    if time <= times[0]:
        return angles[0], 0.0, 0.0
    if time >= times[count - 1]:
        return angles[count - 1], 0.0, 0.0
    i = _knot_index(times, count, time)
    fraction = (time - times[i]) / (times[i + 1] - times[i])
    angle = angles[i] + fraction * (angles[i + 1] - angles[i])
    if kind == ANGLE_TABLE:
        return angle, (angles[i + 1] - angles[i]) / (times[i + 1] - times[i]), 0.0
    velocity = velocities[i] + fraction * (velocities[i + 1] - velocities[i])
    return angle, velocity, (velocities[i + 1] - velocities[i]) / (times[i + 1] - times[i])


TRAJECTORY_RATE_HEADROOM = 20.0
"""[rad/s] of the speed limit the trajectory rate leaves to the feedback (P loop, HPPF) and the leakage term:
the planned peak motor speed at the estimated flow gain stays at most ``speed_limit`` minus this (6 % of
3000 rpm; docs/controller.md, "Trajectory rate")."""

TRAJECTORY_RATE_CHANGE_LIMIT = 0.5
"""[1/s] the largest |r_dot|: at the 2800 rpm trajectory's cruise it changes the motor speed reference by at
most 147 rad/s^2, a quarter of the trajectory's own peak acceleration (586 rad/s^2 of motor)."""


@njit(cache=True)
def trajectory_rate_target(
    flow_gain: float, planned_peak_motor_speed: float, speed_limit: float, headroom: float
) -> float:
    """r [-] at which a trajectory planned to ``planned_peak_motor_speed`` [rad/s] of the model's pump needs
    at most ``speed_limit - headroom`` [rad/s] of a pump delivering ``flow_gain`` times the model's flow:
    min(1, g (limit - headroom)/peak); 1 without a planned speed."""
    if not planned_peak_motor_speed > 0.0:
        return 1.0
    feasible = flow_gain * (speed_limit - headroom) / planned_peak_motor_speed
    return feasible if feasible < 1.0 else 1.0


@njit(cache=True)
def next_trajectory_rate(rate: float, target: float, largest_change: float) -> float:
    """r after one sample: towards ``target`` by at most ``largest_change``, within (0, 1]."""
    change = target - rate
    if change > largest_change:
        change = largest_change
    elif change < -largest_change:
        change = -largest_change
    rate += change
    return rate if rate < 1.0 else 1.0


class TrajectoryFileError(ValueError):
    """A user trajectory file that is missing or malformed; the message names the file and the line."""


class AccelerationRampProfile:
    """theta1(t) whose acceleration is piecewise linear between knots (t_i, a_i); exact integration.

    ``knot_times`` [s] increasing, ``knot_accelerations`` [rad/s^2], start angle [rad] at rest.
    Before the first knot and after the last the profile is at rest.
    """

    __slots__ = ("_table",)

    def __init__(self, knot_times, knot_accelerations, start_angle: float) -> None:
        times = [float(t) for t in knot_times]
        accelerations = [float(a) for a in knot_accelerations]
        angles = [float(start_angle)]
        velocities = [0.0]
        for i in range(len(times) - 1):
            h = times[i + 1] - times[i]
            a0, a1 = accelerations[i], accelerations[i + 1]
            # Exact integrals of a linear acceleration over one piece.
            velocities.append(velocities[i] + 0.5 * (a0 + a1) * h)
            angles.append(angles[i] + velocities[i] * h + (2.0 * a0 + a1) * h * h / 6.0)
        self._table = np.array((times, angles, velocities, accelerations), dtype=np.float64)

    def knot_table(self) -> tuple[int, np.ndarray]:
        """(ACCELERATION_RAMPS, the 4 x n table of knot times, angles, velocities, accelerations)."""
        return ACCELERATION_RAMPS, self._table

    @property
    def duration(self) -> float:
        """Time of the last knot [s]."""
        return float(self._table[0, -1])

    def sample(self, time: float) -> tuple[float, float]:
        """(theta1 [rad], theta1_dot [rad/s]) at ``time`` [s]."""
        angle, velocity, _ = self.sample_with_acceleration(time)
        return angle, velocity

    def acceleration(self, time: float) -> float:
        """theta1_ddot [rad/s^2] at ``time`` [s]: linear between the knots."""
        return self.sample_with_acceleration(time)[2]

    def sample_with_acceleration(self, time: float) -> tuple[float, float, float]:
        """(theta1 [rad], theta1_dot [rad/s], theta1_ddot [rad/s^2]) at ``time`` [s], in one search of the
        knots: the exact integrals of the acceleration, linear between the knots (:func:`sample_knots`)."""
        return sample_knots(ACCELERATION_RAMPS, self._table, self._table.shape[1], time)

    def evaluate(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`sample` at each of ``times`` [s]: angles [rad] and velocities [rad/s] in the shape of
        ``times``."""
        times = np.asarray(times, dtype=np.float64)
        samples = np.array([self.sample(time) for time in times.ravel()]).reshape((*times.shape, 2))
        return samples[..., 0], samples[..., 1]


def _move_knots(start_time: float, distance: float, cruise_velocity: float, ramp_time: float):
    """Acceleration knots of one move by ``distance`` [rad]; returns (times, accelerations, end time).

    Triangular acceleration pulses of 2 ramp times reach the cruise velocity v and brake from it; each pulse
    covers v * ramp_time. If the move is too short to cruise, v is lowered to distance/(2 ramp_time).
    """
    direction = 1.0 if distance >= 0.0 else -1.0
    distance = abs(distance)
    velocity = min(cruise_velocity, distance / (2.0 * ramp_time))
    if velocity <= 0.0:
        return [], [], start_time
    peak = direction * velocity / ramp_time
    cruise = (distance - 2.0 * velocity * ramp_time) / velocity
    t0 = start_time
    t1 = t0 + 2.0 * ramp_time
    t2 = t1 + cruise
    times = [t0, t0 + ramp_time, t1, t2, t2 + ramp_time, t2 + 2.0 * ramp_time]
    accelerations = [0.0, peak, 0.0, 0.0, -peak, 0.0]
    return times, accelerations, times[-1]


@dataclass(frozen=True)
class BenchmarkTimings:
    """Durations of the benchmark's phases [s] (section 7.1)."""

    initial_rest: float = 1.0  # at the start angle, pressure builds up
    low_hold: float = 3.0  # at the low angle after moving off the end stop
    static_hold: float = 10.0  # at the high angle; the POCVs may close during it
    safety_period: float = 5.0  # at the low angle at the end
    ramp_time: float = 0.5  # each acceleration ramp
    hold_request_delay: float = 1.0  # the hold window opens this long after arriving at the top
    hold_release_lead: float = 2.0  # and closes this long before the move down starts


class BenchmarkTrajectory:
    """The section 7.1 benchmark for one peak motor speed. ``sample(t) -> (theta1, theta1_dot)``.

    The cruise velocity is calibrated on the two main moves (low <-> high), which do not depend on the start
    angle; the initialisation move from the start angle uses the same cruise velocity, lowered if its own
    peak motor speed would exceed the stated one. :meth:`starting_at` returns the same benchmark from another
    start angle without calibrating again. ``hold_window`` (start, end) [s] is the part of the static hold in
    which passive holding (POCVs closed) is requested when the hold request follows the trajectory.
    """

    def __init__(
        self,
        peak_motor_speed: float,
        cylinder_velocity_per_angular_velocity: Callable[[np.ndarray], np.ndarray],
        start_angle: float = LOW_ANGLE,
        low_angle: float = LOW_ANGLE,
        high_angle: float = HIGH_ANGLE,
        timings: BenchmarkTimings = BenchmarkTimings(),
        cruise_velocity: float | None = None,
    ) -> None:
        if not 0.0 < peak_motor_speed <= MOTOR_SPEED_LIMIT:
            raise ValueError(f"peak motor speed {peak_motor_speed} rad/s is outside (0, {MOTOR_SPEED_LIMIT}]")
        for name, angle in (("start", start_angle), ("low", low_angle), ("high", high_angle)):
            if not BOOM_ANGLE_MIN <= angle <= BOOM_ANGLE_MAX:
                raise ValueError(f"{name} angle {angle} rad is outside [{BOOM_ANGLE_MIN}, {BOOM_ANGLE_MAX}]")
        self.peak_motor_speed = float(peak_motor_speed)
        self.timings = timings
        self._dx_dtheta = cylinder_velocity_per_angular_velocity
        self._start, self._low, self._high = float(start_angle), float(low_angle), float(high_angle)
        self.cruise_velocity = self._calibrate() if cruise_velocity is None else float(cruise_velocity)
        self.initial_cruise_velocity = self._initial_move_velocity()
        self.profile, self.hold_window = self._build(
            self.cruise_velocity, self._start, self.initial_cruise_velocity
        )

    @property
    def start_angle(self) -> float:
        """theta1 at t = 0 [rad]."""
        return self._start

    def starting_at(self, start_angle: float) -> BenchmarkTrajectory:
        """The same benchmark (same calibrated cruise velocity) from ``start_angle`` [rad]."""
        return BenchmarkTrajectory(
            self.peak_motor_speed,
            self._dx_dtheta,
            start_angle,
            self._low,
            self._high,
            self.timings,
            cruise_velocity=self.cruise_velocity,
        )

    def _volumetric_speed(self, cylinder_velocity_per_angle) -> float:
        return float(
            cylinder_velocity_per_angle * PISTON_AREA / (DISPLACEMENT_PER_RADIAN * VOLUMETRIC_EFFICIENCY)
        )

    def _initial_move_velocity(self) -> float:
        """Cruise velocity of the move off the end stop: as the main moves', or lower if its path needs it."""
        angles = np.linspace(min(self._start, self._low), max(self._start, self._low), 201)
        steepest = float(np.max(np.abs(self._dx_dtheta(angles))))
        if steepest == 0.0:
            return self.cruise_velocity
        return min(self.cruise_velocity, self.peak_motor_speed / self._volumetric_speed(steepest))

    def _build(self, cruise_velocity: float, start_angle: float, initial_velocity: float):
        t = self.timings
        times, accelerations = [0.0], [0.0]
        clock = t.initial_rest
        moves = (
            (self._low - start_angle, initial_velocity, t.low_hold),
            (self._high - self._low, cruise_velocity, None),
            (self._low - self._high, cruise_velocity, t.safety_period),
        )
        hold_window = (0.0, 0.0)
        for distance, velocity, hold_after in moves:
            knot_times, knot_accelerations, clock = _move_knots(clock, distance, velocity, t.ramp_time)
            times += knot_times
            accelerations += knot_accelerations
            if hold_after is None:  # the static hold at the top
                hold_window = (clock + t.hold_request_delay, clock + t.static_hold - t.hold_release_lead)
                clock += t.static_hold
            else:
                clock += hold_after
        times.append(clock)
        accelerations.append(0.0)
        return AccelerationRampProfile(times, accelerations, start_angle), hold_window

    def peak_volumetric_motor_speed(self) -> float:
        """max |A_p x_dot_ref| / (K_V eta_p) over the whole trajectory [rad/s], on a 1 ms grid."""
        return self._peak_of(self.profile, 1e-3)

    def _peak_of(self, profile: AccelerationRampProfile, spacing: float) -> float:
        grid = np.arange(0.0, profile.duration, spacing)
        angles, velocities = profile.evaluate(grid)
        return self._volumetric_speed(np.max(np.abs(np.asarray(self._dx_dtheta(angles)) * velocities)))

    def _calibrate(self) -> float:
        """The cruise velocity [rad/s] of the main moves whose peak motor speed is the stated one.

        The peak is v max(dx/dtheta1) when the cruise passes the steepest point of the lever arm (it does
        for the default angles); that guess is checked on the profile, and brentq on the full profile takes
        over if the check fails.
        """
        from scipy.optimize import brentq, minimize_scalar  # only here (a quarter of a second to import)

        target = self.peak_motor_speed
        low, high = sorted((self._low, self._high))
        steepest = minimize_scalar(
            lambda angle: -abs(float(self._dx_dtheta(angle))),
            bounds=(low, high),
            method="bounded",
            options={"xatol": 1e-10},
        )
        lever = max(abs(float(self._dx_dtheta(low))), abs(float(self._dx_dtheta(high))), -steepest.fun)
        guess = target / self._volumetric_speed(lever)

        def peak(velocity: float) -> float:
            profile, _ = self._build(velocity, self._low, velocity)  # no initialisation move
            return self._peak_of(profile, 1e-3)

        longest = (
            abs(self._high - self._low) / (2.0 * self.timings.ramp_time) * 0.999
        )  # the moves must cruise
        if guess < longest and abs(peak(guess) / target - 1.0) < 1e-6:
            return guess
        if peak(longest) < target:
            raise ValueError(f"a peak motor speed of {target} rad/s needs a shorter ramp time")
        return float(brentq(lambda v: peak(v) - target, 1e-4, longest, xtol=1e-12, rtol=1e-9))

    @property
    def duration(self) -> float:
        """End of the safety period [s]; afterwards the reference rests at the low angle."""
        return self.profile.duration

    def sample(self, time: float) -> tuple[float, float]:
        """(theta1_ref [rad], theta1_dot_ref [rad/s]) at ``time`` [s] since the start."""
        return self.profile.sample(time)

    def acceleration(self, time: float) -> float:
        """theta1_ddot_ref [rad/s^2] at ``time`` [s]."""
        return self.profile.acceleration(time)

    def sample_with_acceleration(self, time: float) -> tuple[float, float, float]:
        """(theta1_ref, theta1_dot_ref, theta1_ddot_ref) at ``time`` [s]: sample and acceleration in one."""
        return self.profile.sample_with_acceleration(time)

    def knot_table(self) -> tuple[int, np.ndarray]:
        """The profile's kind and knot table (:func:`sample_knots`)."""
        return self.profile.knot_table()

    def holding_requested(self, time: float) -> bool:
        """True inside the static-hold window (passive holding wanted)."""
        return self.hold_window[0] <= time < self.hold_window[1]


class TabulatedTrajectory:
    """A user trajectory from rows of (time, theta1[, theta1_dot]); ``sample(t) -> (theta1, theta1_dot)``."""

    hold_window = None

    def __init__(self, times: np.ndarray, angles: np.ndarray, velocities: np.ndarray | None = None) -> None:
        rows = (times, angles, times if velocities is None else velocities, times)  # unused rows: the times
        self._table = np.array(rows, dtype=np.float64)
        self._kind = ANGLE_TABLE if velocities is None else ANGLE_AND_VELOCITY_TABLE

    def knot_table(self) -> tuple[int, np.ndarray]:
        """(ANGLE_TABLE or ANGLE_AND_VELOCITY_TABLE, the 4 x n table: times, angles, velocities, times)."""
        return self._kind, self._table

    @property
    def duration(self) -> float:
        """Time of the last row [s]."""
        return float(self._table[0, -1])

    def sample(self, time: float) -> tuple[float, float]:
        """Linear interpolation; before the first row and after the last the reference rests."""
        angle, velocity, _ = self.sample_with_acceleration(time)
        return angle, velocity

    def acceleration(self, time: float) -> float:
        """theta1_ddot [rad/s^2]: the slope of the velocity column, or 0 between rows of angles only."""
        return self.sample_with_acceleration(time)[2]

    def sample_with_acceleration(self, time: float) -> tuple[float, float, float]:
        """(theta1 [rad], theta1_dot [rad/s], theta1_ddot [rad/s^2]) at ``time`` [s], in one search of the
        rows: :meth:`sample` and :meth:`acceleration` (:func:`sample_knots`)."""
        return sample_knots(self._kind, self._table, self._table.shape[1], time)

    def holding_requested(self, time: float) -> bool:
        """A user trajectory has no hold window of its own."""
        return False


def read_trajectory_file(path: str) -> TabulatedTrajectory:
    """Read a user trajectory CSV (module docstring); raises TrajectoryFileError naming file and line."""
    if not path:
        raise TrajectoryFileError("no trajectory file given (parameter trajectory_file is empty)")
    if not os.path.isfile(path):
        raise TrajectoryFileError(f"trajectory file {path!r} does not exist")
    rows: list[list[float]] = []
    line_numbers: list[int] = []
    try:
        with open(path, encoding="utf-8") as handle:
            lines = handle.read().splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise TrajectoryFileError(f"trajectory file {path!r} cannot be read: {error}") from error
    header_allowed = True
    for number, raw in enumerate(lines, start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = [field.strip() for field in line.split(",")]
        try:
            values = [float(field) for field in fields]
        except ValueError:
            is_header = not any(_is_number(field) for field in fields) and any(c.isalpha() for c in line)
            if header_allowed and is_header:
                header_allowed = False
                continue
            raise TrajectoryFileError(
                f"trajectory file {path!r}, line {number}: expected numbers 'time, theta1[, theta1_dot]', "
                f"got {raw.strip()!r}"
            ) from None
        header_allowed = False
        if len(values) not in (2, 3) or (rows and len(values) != len(rows[0])):
            expected = "2 or 3" if not rows else str(len(rows[0]))
            raise TrajectoryFileError(
                f"trajectory file {path!r}, line {number}: expected {expected} columns, found {len(values)}"
            )
        if not all(math.isfinite(v) for v in values):
            raise TrajectoryFileError(f"trajectory file {path!r}, line {number}: a value is not finite")
        if rows and values[0] <= rows[-1][0]:
            raise TrajectoryFileError(
                f"trajectory file {path!r}, line {number}: time {values[0]} s does not increase "
                f"(previous row: {rows[-1][0]} s)"
            )
        if not BOOM_ANGLE_MIN <= values[1] <= BOOM_ANGLE_MAX:
            raise TrajectoryFileError(
                f"trajectory file {path!r}, line {number}: theta1 = {values[1]} rad is outside the boom's "
                f"range [{BOOM_ANGLE_MIN}, {BOOM_ANGLE_MAX}] rad"
            )
        rows.append(values)
        line_numbers.append(number)
    if len(rows) < 2:
        raise TrajectoryFileError(
            f"trajectory file {path!r} holds {len(rows)} data rows; at least 2 are needed"
        )
    table = np.array(rows)
    velocities = table[:, 2] if table.shape[1] == 3 else None
    return TabulatedTrajectory(table[:, 0], table[:, 1], velocities)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


@njit(cache=True)
def open_loop_speed(
    time: float,
    step_speed: float = OPEN_LOOP_STEP_SPEED,
    segment_duration: float = OPEN_LOOP_SEGMENT_DURATION,
) -> float:
    """Motor speed reference [rad/s] of the chapter 5 steps: 0, +step, 0, -step, repeated every 4 segments."""
    segment = math.floor(time / segment_duration) % 4
    return step_speed if segment == 1 else (-step_speed if segment == 3 else 0.0)

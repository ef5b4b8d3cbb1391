"""Servo motor and drive: a second-order speed response with speed and acceleration limits (section 4.1).

The drive follows the speed reference omega_ref with (eq 4.1-4.3)

    d omega / dt = alpha,
    d alpha / dt = omega_n^2 (omega_ref - omega) - 2 zeta omega_n alpha,

where alpha is integrated by a clamped integrator held within +-alpha_max (the thesis' "Saturation = 9948",
model notes item 4) and omega by a clamped integrator held within +-omega_max (3000 rpm). A clamped
integrator stops at its limit while its input pushes outward and leaves the limit when the input turns.

The motor does not feel the pump torque (an ideal speed-controlled drive), so its motion is independent of
the hydraulics. The speed control makes the rotor (the motor's with the pump's rotating group, inertia
J_rotor) follow this motion whatever it costs: the motor delivers J_rotor alpha besides the pump's torque
(:func:`inertia_torque`, up to 30 N m at the acceleration limit with the default J_rotor), and the rotor
holds the kinetic energy J_rotor omega^2 / 2, which the energy audit books (energy_audit.py). Neither feeds
back into the motion.

The motion is solved here exactly, not by the stiff integrator: over an interval with a constant
reference the motion is a piecewise closed-form solution with three kinds of pieces (modes), joined at the
events where a limit is reached or left:

``FREE``          the damped oscillation of eq 4.3 (zeta < 1);
``ACCELERATION``  alpha = +-alpha_max, omega a ramp;
``SPEED``         omega = +-omega_max, alpha relaxing by the first-order part of eq 4.3.

Events are found by bracketing on monotone pieces and bisection, to machine precision. A step's motion is
a table of segments (``plan_motor_motion``) that the hydraulics reads at any time (``motor_speed_at``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .parameters import (
    DRIVE_ROTOR_INERTIA,
    MOTOR_ACCELERATION_LIMIT,
    MOTOR_DAMPING_RATIO,
    MOTOR_NATURAL_FREQUENCY,
    MOTOR_SPEED_LIMIT,
)

__all__ = [
    "MAXIMUM_SEGMENTS",
    "SEGMENT_COLUMNS",
    "inertia_torque",
    "motor_speed_at",
    "motor_state_at",
    "plan_motor_motion",
]

FREE = 0
ACCELERATION_UPPER = 1
ACCELERATION_LOWER = 2
SPEED_UPPER = 3
SPEED_LOWER = 4

SEGMENT_START = 0  # [s] time the segment begins
SEGMENT_MODE = 1  # one of the modes above
SEGMENT_SPEED = 2  # [rad/s] speed at the segment start
SEGMENT_ACCELERATION = 3  # [rad/s^2] acceleration at the segment start
SEGMENT_REFERENCE = 4  # [rad/s] speed reference during the segment
SEGMENT_COLUMNS = 5
MAXIMUM_SEGMENTS = 64

_BISECTIONS = 80
_MODE_CHANGES_PER_INTERVAL = 16


@njit(cache=True)
def _free_coefficients(speed, acceleration, reference, natural_frequency, damping_ratio):
    """Coefficients of e(t) = omega - omega_ref and alpha(t) in the FREE mode (underdamped eq 4.3).

    e(t) = exp(-s t) (c1 cos(w t) + c2 sin(w t)), alpha(t) = exp(-s t) (d1 cos(w t) + d2 sin(w t)),
    with s = zeta omega_n and w = omega_n sqrt(1 - zeta^2).
    """
    decay = damping_ratio * natural_frequency
    frequency = natural_frequency * math.sqrt(1.0 - damping_ratio * damping_ratio)
    error = speed - reference
    c1 = error
    c2 = (acceleration + decay * error) / frequency
    d1 = acceleration
    d2 = (-natural_frequency * natural_frequency * error - decay * acceleration) / frequency
    return decay, frequency, c1, c2, d1, d2


@njit(cache=True)
def _damped(decay, frequency, a, b, t):
    return math.exp(-decay * t) * (a * math.cos(frequency * t) + b * math.sin(frequency * t))


@njit(cache=True)
def _first_extremum_times(decay, frequency, a, b, horizon, times):
    """Times in (0, horizon) where exp(-s t)(a cos + b sin) has a stationary point; returns their count."""
    # derivative: exp(-s t)((-s a + w b) cos(w t) + (-s b - w a) sin(w t)) = 0
    p = -decay * a + frequency * b
    q = -decay * b - frequency * a
    count = 0
    if p == 0.0 and q == 0.0:
        return 0
    # p cos + q sin = 0  <=>  tan(w t) = -p / q
    base = math.atan2(-p, q)
    if base <= 0.0:
        base += math.pi
    t = base / frequency
    while t < horizon and count < times.shape[0]:
        times[count] = t
        count += 1
        t += math.pi / frequency
    return count


@njit(cache=True)
def _first_crossing(decay, frequency, a, b, offset, level, upward, horizon, scratch):
    """Earliest t in (0, horizon] where offset + damped(t) crosses ``level`` (upward or downward), else -1."""
    count = _first_extremum_times(decay, frequency, a, b, horizon, scratch)
    previous_time = 0.0
    previous_value = offset + _damped(decay, frequency, a, b, 0.0)
    for index in range(count + 1):
        next_time = scratch[index] if index < count else horizon
        next_value = offset + _damped(decay, frequency, a, b, next_time)
        crossed = (previous_value < level <= next_value) if upward else (previous_value > level >= next_value)
        if crossed:
            low = previous_time
            high = next_time
            for _ in range(_BISECTIONS):
                middle = 0.5 * (low + high)
                if middle <= low or middle >= high:
                    break
                value = offset + _damped(decay, frequency, a, b, middle)
                if (value >= level) if upward else (value <= level):
                    high = middle
                else:
                    low = middle
            return high
        previous_time = next_time
        previous_value = next_value
    return -1.0


@njit(cache=True)
def _mode_of(speed, acceleration, reference, parameters):
    natural_frequency = parameters[MOTOR_NATURAL_FREQUENCY]
    damping_ratio = parameters[MOTOR_DAMPING_RATIO]
    speed_limit = parameters[MOTOR_SPEED_LIMIT]
    acceleration_limit = parameters[MOTOR_ACCELERATION_LIMIT]
    push = natural_frequency * natural_frequency * (reference - speed) - (
        2.0 * damping_ratio * natural_frequency * acceleration
    )
    # a push below this size is rounding noise (about 1e-10 of the largest push)
    noise = 1e-10 * natural_frequency * natural_frequency * speed_limit
    if speed >= speed_limit and acceleration > 0.0:
        return SPEED_UPPER
    if speed <= -speed_limit and acceleration < 0.0:
        return SPEED_LOWER
    if acceleration >= acceleration_limit and push > noise:
        return ACCELERATION_UPPER
    if acceleration <= -acceleration_limit and push < -noise:
        return ACCELERATION_LOWER
    return FREE


@njit(cache=True)
def inertia_torque(acceleration: float, parameters) -> float:
    """J_rotor alpha [N m]: the torque the motor needs to give the rotor the acceleration [rad/s^2]."""
    return parameters[DRIVE_ROTOR_INERTIA] * acceleration


@njit(cache=True)
def motor_state_at(segments, segment_count, time, parameters):
    """Motor speed [rad/s] and acceleration [rad/s^2] at ``time`` [s] from a segment table."""
    index = 0
    while index + 1 < segment_count and segments[index + 1, SEGMENT_START] <= time:
        index += 1
    return _state_in_segment(segments[index], time - segments[index, SEGMENT_START], parameters)


@njit(cache=True)
def motor_speed_at(segments, segment_count, time, parameters):
    """Motor speed omega_act [rad/s] at ``time`` [s] from a segment table."""
    return motor_state_at(segments, segment_count, time, parameters)[0]


@njit(cache=True)
def _state_in_segment(segment, elapsed, parameters):
    mode = int(segment[SEGMENT_MODE])
    speed = segment[SEGMENT_SPEED]
    acceleration = segment[SEGMENT_ACCELERATION]
    reference = segment[SEGMENT_REFERENCE]
    natural_frequency = parameters[MOTOR_NATURAL_FREQUENCY]
    damping_ratio = parameters[MOTOR_DAMPING_RATIO]
    if mode == FREE:
        decay, frequency, c1, c2, d1, d2 = _free_coefficients(
            speed, acceleration, reference, natural_frequency, damping_ratio
        )
        return (
            reference + _damped(decay, frequency, c1, c2, elapsed),
            _damped(decay, frequency, d1, d2, elapsed),
        )
    if mode == ACCELERATION_UPPER or mode == ACCELERATION_LOWER:
        return speed + acceleration * elapsed, acceleration
    # SPEED modes: d alpha/dt = omega_n^2 (omega_ref - omega_limit) - 2 zeta omega_n alpha
    rate = 2.0 * damping_ratio * natural_frequency
    final = natural_frequency * natural_frequency * (reference - speed) / rate
    return speed, final + (acceleration - final) * math.exp(-rate * elapsed)


@njit(cache=True)
def _segment_event(speed, acceleration, reference, mode, horizon, parameters):
    """Time (0, horizon] of the next mode change from the segment start, or -1 if none within horizon."""
    natural_frequency = parameters[MOTOR_NATURAL_FREQUENCY]
    damping_ratio = parameters[MOTOR_DAMPING_RATIO]
    speed_limit = parameters[MOTOR_SPEED_LIMIT]
    acceleration_limit = parameters[MOTOR_ACCELERATION_LIMIT]
    if mode == FREE:
        decay, frequency, c1, c2, d1, d2 = _free_coefficients(
            speed, acceleration, reference, natural_frequency, damping_ratio
        )
        # Fast exit: the envelopes cannot reach a limit.
        if math.hypot(d1, d2) < acceleration_limit and abs(reference) + math.hypot(c1, c2) < speed_limit:
            return -1.0
        scratch = np.empty(256)  # extremum times; only needed when a limit may be reached
        earliest = -1.0
        candidates = (
            _first_crossing(decay, frequency, d1, d2, 0.0, acceleration_limit, True, horizon, scratch),
            _first_crossing(decay, frequency, d1, d2, 0.0, -acceleration_limit, False, horizon, scratch),
            _first_crossing(decay, frequency, c1, c2, reference, speed_limit, True, horizon, scratch),
            _first_crossing(decay, frequency, c1, c2, reference, -speed_limit, False, horizon, scratch),
        )
        for candidate in candidates:
            if candidate > 0.0 and (earliest < 0.0 or candidate < earliest):
                earliest = candidate
        return earliest
    if mode == ACCELERATION_UPPER or mode == ACCELERATION_LOWER:
        # leaves when the integrator input changes sign, or reaches the speed limit
        leave = (reference - speed) / acceleration - 2.0 * damping_ratio / natural_frequency
        limit = (math.copysign(speed_limit, acceleration) - speed) / acceleration
        earliest = -1.0
        for candidate in (leave, limit):
            if candidate >= 0.0 and (earliest < 0.0 or candidate < earliest):
                earliest = candidate
        return max(earliest, 0.0) if earliest >= 0.0 and earliest <= horizon else -1.0
    # SPEED modes: leave when alpha returns to zero
    rate = 2.0 * damping_ratio * natural_frequency
    final = natural_frequency * natural_frequency * (reference - speed) / rate
    if final * acceleration >= 0.0:
        return -1.0
    leave = math.log((acceleration - final) / (-final)) / rate
    return leave if leave <= horizon else -1.0


@njit(cache=True)
def _snap(speed, acceleration, parameters):
    """Put a state that has just reached a limit exactly onto it (event times are found to ~1e-16 s)."""
    speed_limit = parameters[MOTOR_SPEED_LIMIT]
    acceleration_limit = parameters[MOTOR_ACCELERATION_LIMIT]
    speed = min(max(speed, -speed_limit), speed_limit)
    acceleration = min(max(acceleration, -acceleration_limit), acceleration_limit)
    if abs(abs(speed) - speed_limit) < 1e-12 * speed_limit:
        speed = math.copysign(speed_limit, speed)
    if abs(abs(acceleration) - acceleration_limit) < 1e-9 * acceleration_limit:
        acceleration = math.copysign(acceleration_limit, acceleration)
    if abs(acceleration) < 1e-9 * acceleration_limit:
        acceleration = 0.0
    return speed, acceleration


@njit(cache=True)
def plan_motor_motion(
    speed,
    acceleration,
    start_time,
    end_time,
    change_times,
    change_references,
    change_count,
    parameters,
    segments,
):
    """Fill ``segments`` with the exact motor motion over [start_time, end_time]; return the segment count.

    The reference is piecewise constant: ``change_references[k]`` holds from ``change_times[k]`` on
    (``change_times[0]`` must be ``start_time``). Returns the number of segments, or -1 if the table is
    too small. The motor state at the end is ``motor_state_at(segments, count, end_time, parameters)``.
    """
    count = 0
    for change in range(change_count):
        reference = change_references[change]
        interval_start = change_times[change]
        interval_end = change_times[change + 1] if change + 1 < change_count else end_time
        if change > 0:
            speed, acceleration = _state_in_segment(
                segments[count - 1], interval_start - segments[count - 1, SEGMENT_START], parameters
            )
        time = interval_start
        for _ in range(_MODE_CHANGES_PER_INTERVAL + 1):
            if count >= segments.shape[0]:
                return -1
            mode = _mode_of(speed, acceleration, reference, parameters)
            if mode == ACCELERATION_UPPER or mode == ACCELERATION_LOWER:
                acceleration = math.copysign(parameters[MOTOR_ACCELERATION_LIMIT], acceleration)
            segments[count, SEGMENT_START] = time
            segments[count, SEGMENT_MODE] = mode
            segments[count, SEGMENT_SPEED] = speed
            segments[count, SEGMENT_ACCELERATION] = acceleration
            segments[count, SEGMENT_REFERENCE] = reference
            count += 1
            horizon = interval_end - time
            event = _segment_event(speed, acceleration, reference, mode, horizon, parameters)
            if event < 0.0 or horizon <= 0.0:
                break
            speed, acceleration = _state_in_segment(segments[count - 1], event, parameters)
            speed, acceleration = _snap(speed, acceleration, parameters)
            time = time + event
        else:
            return -1
    return count

"""The online flow gain estimate (flow_gain_estimation.py): its reading, its limits and its closed loop.

The closed-loop tests run the controller against the small plant of test_reference_pressure.py (the rigid
boom of reference_pressure.py, friction band 5e-4 rad/s, one compressible A-side volume at p_A = p_PA fed by
an ideal motor whose speed is measured), with the pump's nominal leakage and a flow gain of its own in each
direction, integrated by RK4 at 0.25 ms: the volumetric-efficiency case of the hydraulics (eta_p = 0.9
delivers 0.9 K_V omega raising and takes 1.1 K_V omega lowering, fmus/hydraulics/pump.py). On that plant the
balance the estimate reads is exact but for the signals' lag, so the estimate must converge to the plant's
gains. The benchmark's move up on the rig model, co-simulated and monolithic, is in
tests/scenarios/test_monolithic.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.common.boom_geometry import BoomGeometry, cylinder_length_from_angle, length_rate_per_angle
from fmus.common.oil_properties import effective_bulk_modulus
from fmus.controller.flow_gain_estimation import (
    FLOW_GAIN_BOUNDS,
    FLOW_GAIN_RATE_LIMIT,
    MINIMUM_DELIVERED_SPEED,
    FlowGainEstimator,
    measured_flow_gain,
)
from fmus.controller.reference_pressure import RigidBoomModel
from fmus.controller.rig_constants import (
    DISPLACEMENT_PER_RADIAN,
    EXTERNAL_LEAKAGE_COEFFICIENT,
    INTERNAL_LEAKAGE_COEFFICIENT,
    PISTON_AREA,
    ROD_SIDE_AREA,
)
from fmus.controller.supervisor import ControllerError, ControllerSettings, Measurements, Supervisor

SAMPLE_TIME = 1e-3
GEOMETRY = BoomGeometry()
TRIANGLE = GEOMETRY.triangle
bulk_modulus = getattr(effective_bulk_modulus, "py_func", effective_bulk_modulus)
P_B = 3e5
RAISING_GAIN, LOWERING_GAIN = 0.9, 1.1  # eta_p = 0.9 (the hydraulics' volumetric loss)


def lever(angle):
    return float(length_rate_per_angle(angle, *TRIANGLE))


def position(angle):
    return float(cylinder_length_from_angle(angle, *TRIANGLE)) - GEOMETRY.cylinder_min_length


# ---------------------------------------------------------------------------------------------------------
def test_the_reading_is_the_balance_solved_for_the_gain():
    """A pump of gain 0.9 driving the piston and compressing the oil: the reading is 0.9 to rounding."""
    motor_speed, leakage_speed, compression_speed = 250.0, 1.1, 6.0
    piston_speed = 0.9 * (motor_speed - leakage_speed) - compression_speed
    piston_velocity = piston_speed * DISPLACEMENT_PER_RADIAN / PISTON_AREA
    reading = measured_flow_gain(piston_velocity, compression_speed, motor_speed, leakage_speed)
    assert reading == pytest.approx(0.9, rel=1e-12)
    lowering = measured_flow_gain(-piston_velocity, -compression_speed, -motor_speed, -leakage_speed)
    assert lowering == pytest.approx(0.9, rel=1e-12)


def test_no_reading_below_the_identifiable_speed():
    """At rest and while settling (|omega_act - omega_L| < 50 rad/s) there is no reading, and g holds."""
    just_below = MINIMUM_DELIVERED_SPEED * (1.0 - 1e-9)
    assert math.isnan(measured_flow_gain(0.01, 0.0, just_below + 1.1, 1.1))
    assert math.isnan(measured_flow_gain(0.01, 0.0, math.nan, 1.1))
    estimator = FlowGainEstimator(SAMPLE_TIME)
    assert estimator.learn(0.01, 0.0, just_below + 1.1, 1.1) == 1.0
    assert (estimator.raising, estimator.lowering) == (1.0, 1.0)


def test_each_direction_learns_only_its_own_gain():
    estimator = FlowGainEstimator(SAMPLE_TIME, time_constant=1e-12)  # no lag: one sample is the reading
    up = 0.95 * 200.0 * DISPLACEMENT_PER_RADIAN / PISTON_AREA
    assert estimator.learn(up, 0.0, 200.0, 0.0) == pytest.approx(1.0 - FLOW_GAIN_RATE_LIMIT * SAMPLE_TIME)
    assert estimator.lowering == 1.0
    estimator.learn(-1.05 * up / 0.95, 0.0, -200.0, 0.0)
    assert estimator.lowering == pytest.approx(1.0 + FLOW_GAIN_RATE_LIMIT * SAMPLE_TIME)
    assert estimator.gain(1.0) == estimator.raising and estimator.gain(-1.0) == estimator.lowering


def test_rate_limit_and_bounds():
    """A reading of 0.1 (a sensor glitch): g moves by the rate limit per sample, and never below the bound."""
    estimator = FlowGainEstimator(SAMPLE_TIME, time_constant=1e-12)
    glitch = 0.1 * 200.0 * DISPLACEMENT_PER_RADIAN / PISTON_AREA
    gains = [estimator.learn(glitch, 0.0, 200.0, 0.0) for _ in range(400)]
    steps = -np.diff([1.0, *gains])
    largest = FLOW_GAIN_RATE_LIMIT * SAMPLE_TIME
    assert steps[:249] == pytest.approx(largest, rel=1e-9)  # 0.25 of gain at 1e-3 a sample
    assert gains[-1] == FLOW_GAIN_BOUNDS[0] and min(gains) == FLOW_GAIN_BOUNDS[0]


def test_bad_bounds_and_rates_are_refused_by_name():
    for settings, name in (
        (ControllerSettings(flow_gain_min=1.1), "flow gain bounds"),
        (ControllerSettings(flow_gain_max=math.inf), "flow gain bounds"),
        (ControllerSettings(flow_gain_rate_limit=0.0), "flow_gain_rate_limit"),
        (ControllerSettings(flow_gain_time_constant=math.nan), "flow_gain_time_constant"),
    ):
        with pytest.raises(ControllerError, match=name):
            Supervisor(settings)


# ---------------------------------------------------------------------------------------------------------
def _leak_flow(pressure):
    return EXTERNAL_LEAKAGE_COEFFICIENT * (pressure - P_B) + INTERNAL_LEAKAGE_COEFFICIENT * (pressure - P_B)


def _plant_rate(state, speed, model):
    angle, velocity, pressure = state
    arm = lever(angle)
    torque = (pressure * PISTON_AREA - P_B * ROD_SIDE_AREA) * arm
    acceleration = (torque - model.required_torque(angle, velocity, 0.0)) / model.inertia
    volume = PISTON_AREA * position(angle) + model.a_side_dead_volume + model.pump_line_volume
    gain = RAISING_GAIN if speed > 0.0 else LOWERING_GAIN
    delivered = gain * DISPLACEMENT_PER_RADIAN * speed - _leak_flow(pressure)
    pressure_rate = bulk_modulus(pressure) / volume * (delivered - PISTON_AREA * arm * velocity)
    return (velocity, acceleration, pressure_rate)


def _rk4(state, speed, model, step, count):
    for _ in range(count):
        k1 = _plant_rate(state, speed, model)
        k2 = _plant_rate([s + 0.5 * step * k for s, k in zip(state, k1, strict=True)], speed, model)
        k3 = _plant_rate([s + 0.5 * step * k for s, k in zip(state, k2, strict=True)], speed, model)
        k4 = _plant_rate([s + step * k for s, k in zip(state, k3, strict=True)], speed, model)
        state = [
            s + step / 6.0 * (a + 2 * b + 2 * c + d)
            for s, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True)
        ]
    return state


def _track(estimate: bool):
    """The 1000 rpm benchmark's move up, static period (no hold requested: the plant has no POCVs) and move
    down on the plant: (errors [m], commands, measurements, the state saved once g_raise is below 0.98 (None
    without the estimate), the settings)."""
    plant = RigidBoomModel(friction_velocity_band=5e-4)
    settings = ControllerSettings(
        trajectory=0,
        start_from_measured_angle=False,
        hold_request_from_trajectory=False,
        static_hold_duration=4.0,
        compressibility_feedforward=True,
        reference_pressure_feedback=True,
        flow_gain_estimation=estimate,
    )
    supervisor = Supervisor(settings)
    angle = -0.3
    # at rest: the pump replaces the leak
    state = [
        angle,
        0.0,
        (plant.gravity_torque * math.cos(angle) / lever(angle) + P_B * ROD_SIDE_AREA) / PISTON_AREA,
    ]
    speed = _leak_flow(state[2]) / (RAISING_GAIN * DISPLACEMENT_PER_RADIAN)
    errors, commands_run, measurements_run = [], [], []
    saved = None
    for _ in range(round(supervisor.trajectory.duration / SAMPLE_TIME) - 3000):
        measurements = Measurements(state[0], state[2], P_B, state[2], P_B, speed, True)
        commands = supervisor.step(measurements)
        if saved is None and commands.estimated_flow_gain_raising < 0.98:
            saved = supervisor.state_vector()
        measurements_run.append(measurements)
        commands_run.append(commands)
        errors.append(commands.cylinder_position_reference - position(state[0]))
        speed = commands.motor_speed_reference  # the ideal motor: measured = commanded, held over the sample
        state = _rk4(state, speed, plant, 2.5e-4, 4)
    return np.abs(np.array(errors)), commands_run, measurements_run, saved, settings


@pytest.fixture(scope="module")
def learning_run():
    return _track(estimate=True)


def test_the_estimates_converge_to_the_plants_gains_in_each_direction(learning_run):
    """At the end of the move up g_raise is the plant's 0.9, at the end of the move down g_lower its 1.1,
    each within 0.5 % (the signals' 50 ms lag against the 7.8 s moves); g_lower holds at 1 until the boom
    moves down, and neither moves while the boom rests at the top (below 50 rad/s of delivered speed)."""
    _, commands, _, _, settings = learning_run
    raising = np.array([c.estimated_flow_gain_raising for c in commands])
    lowering = np.array([c.estimated_flow_gain_lowering for c in commands])
    start, end = Supervisor(settings).trajectory.hold_window  # the static period at the top, less 1 s and 2 s
    rest = np.arange(round((start - 0.5) / SAMPLE_TIME), round((end + 2.0) / SAMPLE_TIME))
    assert rest.size == 3500  # from 0.5 s after the arrival to the start of the move down
    assert raising[rest[0]] == pytest.approx(RAISING_GAIN, rel=5e-3)
    assert lowering[rest[0]] == 1.0
    assert np.all(raising[rest] == raising[rest[0]]) and np.all(lowering[rest] == 1.0)
    assert lowering[-1] == pytest.approx(LOWERING_GAIN, rel=5e-3)
    assert raising[-1] == pytest.approx(RAISING_GAIN, rel=5e-3)


def test_the_estimate_keeps_the_thesis_demands_where_the_nominal_gain_misses_them(learning_run):
    """Chapter 3's hard demands on the tracking (mean <= 1 mm, max <= 10 mm): without the estimate the 10 %
    errors leave the P loop several mm behind; with it the mean error is a quarter, and the largest (at the
    start of each move, before the estimate has learnt) at most half."""
    learnt, _, _, _, _ = learning_run
    nominal, _, _, _, _ = _track(estimate=False)
    assert np.mean(learnt) <= 1e-3 and np.max(learnt) <= 10e-3
    assert np.mean(learnt) < 0.25 * np.mean(nominal)
    assert np.max(learnt) < 0.5 * np.max(nominal)


def test_a_state_saved_while_learning_continues_bit_for_bit(learning_run):
    """Saved while g_raise is on its way to 0.9 (below 0.98), restored into a new supervisor and fed the same
    measurements: every command of the rest of the run is the same, to the last bit."""
    _, commands, measurements, saved, settings = learning_run
    restored = Supervisor(settings)
    restored.load_state_vector(saved)
    first = restored.sample_count
    assert 0.98 > commands[first - 1].estimated_flow_gain_raising > 0.95  # learning
    again = [restored.step(m) for m in measurements[first:]]
    assert again == commands[first:]

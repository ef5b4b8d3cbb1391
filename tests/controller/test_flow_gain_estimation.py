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
from dataclasses import replace

import numpy as np
import pytest

from fmus.common.boom_geometry import BoomGeometry, cylinder_length_from_angle, length_rate_per_angle
from fmus.common.oil_properties import AIR_VOLUME_FRACTION, effective_bulk_modulus
from fmus.controller.flow_gain_estimation import (
    FLOW_GAIN_BOUNDS,
    FLOW_GAIN_RATE_LIMIT,
    MINIMUM_DELIVERED_ANGLE,
    MINIMUM_DELIVERED_SPEED,
    FlowGainEstimator,
    gain_of_direction,
    measured_compliance,
    measured_flow_gain,
)
from fmus.controller.mode_logic import Mode
from fmus.controller.reference_pressure import RigidBoomModel, compressibility_speed
from fmus.controller.rig_constants import (
    DISPLACEMENT_PER_RADIAN,
    EXTERNAL_LEAKAGE_COEFFICIENT,
    INTERNAL_LEAKAGE_COEFFICIENT,
    MOTOR_SPEED_LIMIT,
    PISTON_AREA,
    ROD_SIDE_AREA,
)
from fmus.controller.supervisor import ControllerError, ControllerSettings, Measurements, Supervisor
from fmus.controller.trajectories import (
    BENCHMARK_PEAK_MOTOR_SPEEDS,
    next_trajectory_rate,
    trajectory_rate_target,
)
from fmus.controller.variants import ReopeningFeedforwardVariant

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
def test_the_reading_is_the_least_squares_balance_of_a_worked_case():
    """Two points (D, phi, y) = (100, 1, 88) and (200, -1, 182) rad of y = g D - s phi with g = 0.9, s = 2:
    sums 50000, -100, 2, 45200, -94; determinant 90000; g = (45200 * 2 - 100 * 94) / 90000 = 0.9."""
    assert measured_flow_gain(50000.0, -100.0, 2.0, 45200.0, -94.0) == pytest.approx(0.9, rel=1e-15)
    # s = (sum D phi sum D y - sum D^2 sum phi y) / determinant = (-4520000 + 4700000) / 90000 = 2
    assert measured_compliance(50000.0, -100.0, 2.0, 45200.0, -94.0) == pytest.approx(2.0, rel=1e-13)


def test_collinear_points_fall_back_to_the_assumed_compliance():
    """phi = 0.01 D (the compression rises with the delivered angle: g and s cannot be told apart) and
    y = 0.9 D - 0.01 D: the reading is g with s = 1, (sum D y + sum D phi) / sum D^2 = 0.9; phi = 0: y/D."""
    delivered = np.array([30.0, 60.0, 90.0])
    phi = 0.01 * delivered
    y = 0.9 * delivered - phi
    sums = (delivered @ delivered, delivered @ phi, phi @ phi, delivered @ y, phi @ y)
    assert measured_flow_gain(*sums) == pytest.approx(0.9, rel=1e-12)
    assert measured_flow_gain(delivered @ delivered, 0.0, 0.0, 0.9 * delivered @ delivered, 0.0) == 0.9
    assert math.isnan(measured_flow_gain(0.0, 0.0, 0.0, 0.0, 0.0))
    assert math.isnan(measured_compliance(*sums))  # collinear: s is not read


def _pump_samples(gain, speed, samples):
    """(delivered speed, position, p_A) of an ideal pump of ``gain`` at ``speed`` [rad/s] from x = 0.2 m
    into a chamber at a steady 70 bar."""
    for k in range(samples):
        position = 0.2 + gain * speed * SAMPLE_TIME * k * DISPLACEMENT_PER_RADIAN / PISTON_AREA
        yield speed, position, 70e5


def test_no_reading_before_the_window_has_delivered_the_minimum_angle():
    """At 200 rad/s the window delivers MINIMUM_DELIVERED_ANGLE = 20 rad in 100 samples: g holds until
    then and learns from the next sample on; at rest (below 50 rad/s) no window opens."""
    estimator = FlowGainEstimator(SAMPLE_TIME)
    samples = round(MINIMUM_DELIVERED_ANGLE / (200.0 * SAMPLE_TIME))
    gains = [estimator.learn(SAMPLE_TIME, True, *sample, 70e5) for sample in _pump_samples(0.9, 200.0, 103)]
    assert gains[: samples + 1] == [1.0] * (samples + 1)
    assert gains[samples + 1] < 1.0
    resting = FlowGainEstimator(SAMPLE_TIME)
    speed = MINIMUM_DELIVERED_SPEED * (1.0 - 1e-9)
    assert all(math.isnan(resting.learn(SAMPLE_TIME, True, *s, 70e5)) for s in _pump_samples(0.9, speed, 600))
    assert math.isnan(estimator.learn(SAMPLE_TIME, False, 200.0, 0.3, 70e5, 70e5))  # POCVs shut: no window


def test_each_direction_learns_only_its_own_gain():
    estimator = FlowGainEstimator(SAMPLE_TIME, time_constant=1e-12)  # no lag: one sample is the reading
    for sample in _pump_samples(0.95, 200.0, 600):
        estimator.learn(SAMPLE_TIME, True, *sample, 70e5)
    assert estimator.raising == pytest.approx(0.95, rel=1e-9) and estimator.lowering == 1.0
    for sample in _pump_samples(1.05, -200.0, 600):
        estimator.learn(SAMPLE_TIME, True, *sample, 70e5)
    assert estimator.lowering == pytest.approx(1.05, rel=1e-9) and estimator.raising == pytest.approx(0.95)
    assert estimator.gain(1.0) == estimator.raising and estimator.gain(-1.0) == estimator.lowering


def test_the_reading_does_not_take_the_compression_from_the_assumed_air():
    """A chamber 1.8 times as compliant as the assumed one (about 2 % air against 0.9 %) whose pressure
    swings by 10 bar at 3 Hz: the window's reading finds the pump's 0.9 to 1e-6, where the assumed
    compliance alone is 1 % off."""
    dead, line, air = RigidBoomModel().volumes()
    samples = []
    for k in range(600):
        delivered_angle = 200.0 * SAMPLE_TIME * k
        pressure = 70e5 + 10e5 * math.sin(2.0 * math.pi * 3.0 * SAMPLE_TIME * k)
        position = 0.2
        for _ in range(20):  # x from the balance, with the compliance at x (a fixed point)
            phi = compressibility_speed(dead, line, air, position, 0.5 * (70e5 + pressure), pressure - 70e5)
            position = 0.2 + (0.9 * delivered_angle - 1.8 * phi) * DISPLACEMENT_PER_RADIAN / PISTON_AREA
        samples.append((200.0, position, pressure, phi, delivered_angle))
    estimator = FlowGainEstimator(SAMPLE_TIME, time_constant=1e-12)
    gains = [estimator.learn(SAMPLE_TIME, True, *sample[:3], sample[2]) for sample in samples]
    assert gains[-1] == pytest.approx(0.9, rel=1e-6)
    _, position, _, phi, delivered_angle = samples[-1]
    alone = ((position - 0.2) * PISTON_AREA / DISPLACEMENT_PER_RADIAN + phi) / delivered_angle
    assert abs(alone / 0.9 - 1.0) > 0.01


def test_rate_limit_and_bounds():
    """A reading of 0.1 (a sensor glitch): g moves by the rate limit per sample, and never below the bound."""
    estimator = FlowGainEstimator(SAMPLE_TIME, time_constant=1e-12)
    gains = [estimator.learn(SAMPLE_TIME, True, *s, 70e5) for s in _pump_samples(0.1, 200.0, 400)]
    moving = np.array(gains[101:])  # from the first reading on
    steps = -np.diff([1.0, *moving])
    largest = FLOW_GAIN_RATE_LIMIT * SAMPLE_TIME
    assert steps[:124] == pytest.approx(largest, rel=1e-9)  # 0.25 of gain at 2e-3 a sample
    assert moving[-1] == FLOW_GAIN_BOUNDS[0] and min(gains) == FLOW_GAIN_BOUNDS[0]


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


def _plant_rate(state, speed, model, air, gains):
    angle, velocity, pressure = state
    arm = lever(angle)
    torque = (pressure * PISTON_AREA - P_B * ROD_SIDE_AREA) * arm
    acceleration = (torque - model.required_torque(angle, velocity, 0.0)) / model.inertia
    volume = PISTON_AREA * position(angle) + model.a_side_dead_volume + model.pump_line_volume
    gain = gains[0] if speed > 0.0 else gains[1]
    delivered = gain * DISPLACEMENT_PER_RADIAN * speed - _leak_flow(pressure)
    stiffness = bulk_modulus(pressure, air_volume_fraction=air) / volume
    pressure_rate = stiffness * (delivered - PISTON_AREA * arm * velocity)
    return (velocity, acceleration, pressure_rate)


def _rk4(state, speed, model, step, count, air, gains):
    for _ in range(count):
        k1 = _plant_rate(state, speed, model, air, gains)
        k2 = _plant_rate(
            [s + 0.5 * step * k for s, k in zip(state, k1, strict=True)], speed, model, air, gains
        )
        k3 = _plant_rate(
            [s + 0.5 * step * k for s, k in zip(state, k2, strict=True)], speed, model, air, gains
        )
        k4 = _plant_rate([s + step * k for s, k in zip(state, k3, strict=True)], speed, model, air, gains)
        state = [
            s + step / 6.0 * (a + 2 * b + 2 * c + d)
            for s, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True)
        ]
    return state


def _track(
    estimate: bool,
    air: float = AIR_VOLUME_FRACTION,
    trajectory: int = 0,
    gains: tuple[float, float] = (RAISING_GAIN, LOWERING_GAIN),
):
    """The 1000 rpm (``trajectory`` 0) or 2800 rpm (1) benchmark's move up, static period (no hold requested:
    the plant has no POCVs) and move down on the plant with the flow ``gains`` (raising, lowering): (errors
    [m], commands, measurements, the state saved once g_raise is below 0.98 (None without the estimate), the
    settings)."""
    plant = RigidBoomModel(friction_velocity_band=5e-4)
    settings = ControllerSettings(
        trajectory=trajectory,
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
    speed = _leak_flow(state[2]) / (gains[0] * DISPLACEMENT_PER_RADIAN)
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
        state = _rk4(state, speed, plant, 2.5e-4, 4, air, gains)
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
    first, again = _rest_of_the_run_restored(learning_run)
    commands = learning_run[1]
    assert 0.98 > commands[first - 1].estimated_flow_gain_raising > 0.95  # learning
    assert again == commands[first:]


def _rest_of_the_run_restored(run) -> tuple[int, list]:
    """(the first sample after the saved state, the commands of a new supervisor that loaded the state and
    was fed the run's measurements from there on), for a run of :func:`_track` with the estimate."""
    _, _, measurements, saved, settings = run
    restored = Supervisor(settings)
    restored.load_state_vector(saved)
    first = restored.sample_count
    return first, [restored.step(m) for m in measurements[first:]]


@pytest.fixture(scope="module")
def air_runs():
    """The run with the estimate on the plant with 0.5 % and 2 % air (the rig-spread's corners; the controller
    assumes 0.9 %), each with its run without the estimate."""
    return {air: (_track(True, air), _track(False, air)) for air in (0.005, 0.02)}


def test_the_estimates_do_not_depend_on_the_air_in_the_oil(air_runs):
    """g_raise (held since the move up) and g_lower at the end of the run agree within 0.3 % between 0.5 % and
    2 % air and are the plant's 0.9 and 1.1 within 0.5 %."""
    last = [air_runs[air][0][1][-1] for air in (0.005, 0.02)]
    for name in ("estimated_flow_gain_raising", "estimated_flow_gain_lowering"):
        ends = [getattr(commands, name) for commands in last]
        assert ends[0] == pytest.approx(ends[1], rel=3e-3)  # measured: 0.896 and 0.898 raising
        plant_gain = RAISING_GAIN if name.endswith("raising") else LOWERING_GAIN
        assert ends == pytest.approx([plant_gain, plant_gain], rel=5e-3)


def test_the_compressibility_feedforward_takes_the_oils_compliance_from_the_window(air_runs):
    """At 1000 rpm the reference is the same with and without the estimate (r = 1), so the compressibility
    feed-forward's ratio is s/g (g of the direction of the VFF and the feed-forward together): times g it is
    the compliance s the window read in its first 150 rad. On this plant (one volume, the controller's own
    oil model but for the air) s is beta_eff(0.9 %)/beta_eff(air): in the move down within 5 % of it at the
    move down's mean p_A (measured s 0.726 with 0.5 % air, 1.774 with 2 %)."""
    for air, ((_, on, measurements, _, _), (_, off, _, _, _)) in air_runs.items():
        feedforward_on = np.array([c.compressibility_feedforward for c in on])
        feedforward_off = np.array([c.compressibility_feedforward for c in off])
        gains = np.array(
            [
                gain_of_direction(
                    c.velocity_feedforward + c.compressibility_feedforward,
                    c.estimated_flow_gain_raising,
                    c.estimated_flow_gain_lowering,
                )
                for c in on
            ]
        )
        move_down = np.flatnonzero(np.abs(feedforward_off) > 0.05)
        move_down = move_down[move_down > len(on) // 2]
        compliance = np.median(feedforward_on[move_down] * gains[move_down] / feedforward_off[move_down])
        pressure = np.mean([measurements[k].pressure_a for k in move_down])
        expected = bulk_modulus(pressure, air_volume_fraction=AIR_VOLUME_FRACTION) / bulk_modulus(
            pressure, air_volume_fraction=air
        )
        assert compliance == pytest.approx(expected, rel=5e-2), (air, compliance, expected)



def _reopening_flow_feedforward(run, settings) -> tuple[float, float]:
    """The run replayed into a supervisor with the FFF (``reopening_feedforward`` 1), then at its final rest a
    hold (AHI = 0) and the reopening (AHI = 1, p_PA = p_A): (the sum of omega_FFF over the reopening's first
    20 samples [rad/s], g_raise then). The hold's measurements are the same whatever the run, so the FFF
    differs only by what the estimate learnt."""
    _, commands, measurements, _, _ = run
    supervisor = Supervisor(replace(settings, reopening_feedforward=ReopeningFeedforwardVariant.FLOW))
    replayed = [supervisor.step(m) for m in measurements]
    assert replayed == commands  # the FFF changes nothing before the hold
    last = measurements[-1]
    hold = Measurements(last.boom_angle, 70e5, P_B, 70e5, P_B, last.motor_speed, False)
    assert Mode(supervisor.step(hold).mode) == Mode.HOLDING
    reopening = [supervisor.step(hold._replace(active_holding=True)) for _ in range(20)]
    assert all(Mode(c.mode) == Mode.REOPENING and c.pocv_open for c in reopening)
    return sum(c.flow_feedforward for c in reopening), reopening[-1].estimated_flow_gain_raising


def test_the_reopenings_flow_feedforward_takes_the_oils_compliance(air_runs):
    """The pilot volume the POCVs' reopening fills holds the same oil as the chambers: with the estimate the
    FFF is s omega_FFF/g_raise, s the compliance the compressibility feed-forward asks for (its ratio to the
    run without the estimate, times g, where it is largest in the move down's deceleration), to rounding
    (1e-12). With 2 % air s is about 1.8: the FFF is that much larger, with 0.5 % air about 0.7 times."""
    for air, (on, off) in air_runs.items():
        settings = on[4]
        learnt, raising_gain = _reopening_flow_feedforward(on, settings)
        nominal, unit_gain = _reopening_flow_feedforward(off, off[4])
        assert unit_gain == 1.0 and nominal > 10.0  # rad/s, summed over 20 samples
        feedforward_on = np.array([c.compressibility_feedforward for c in on[1]])
        feedforward_off = np.array([c.compressibility_feedforward for c in off[1]])
        late = np.arange(3 * len(on[1]) // 4, len(on[1]))  # the move down's deceleration, s learnt by then
        last = late[np.argmax(np.abs(feedforward_off[late]))]
        gain = gain_of_direction(
            on[1][last].velocity_feedforward + feedforward_on[last],
            on[1][last].estimated_flow_gain_raising,
            on[1][last].estimated_flow_gain_lowering,
        )
        compliance = feedforward_on[last] * gain / feedforward_off[last]
        assert learnt * raising_gain / nominal == pytest.approx(compliance, rel=1e-12), air
        assert compliance == pytest.approx(1.77 if air == 0.02 else 0.73, abs=0.05), air


# ---------------------------------------------------------------------------------------------------------
def test_the_rate_aims_at_the_peak_the_pump_can_deliver_within_the_headroom():
    """r = min(1, g (limit - headroom)/peak): 0.9 x 294.16/293.22 = 0.90290 for the 2800 rpm trajectory on a
    pump 10 % short; 1 from g = 293.22/294.16 = 0.99681 on, and without a planned speed."""
    peak = BENCHMARK_PEAK_MOTOR_SPEEDS[1]
    assert trajectory_rate_target(0.9, peak, MOTOR_SPEED_LIMIT, 20.0) == pytest.approx(0.90290, abs=1e-5)
    assert trajectory_rate_target(0.9968, peak, MOTOR_SPEED_LIMIT, 20.0) == 1.0
    assert trajectory_rate_target(0.9967, peak, MOTOR_SPEED_LIMIT, 20.0) < 1.0
    assert trajectory_rate_target(0.8, 0.0, MOTOR_SPEED_LIMIT, 20.0) == 1.0
    assert next_trajectory_rate(1.0, 0.9, 5e-4) == 1.0 - 5e-4
    assert next_trajectory_rate(0.9, 0.9002, 5e-4) == 0.9002
    assert next_trajectory_rate(0.9999, 1.0, 5e-4) == 1.0


@pytest.fixture(scope="module")
def slow_pump_run():
    """The 2800 rpm benchmark on the plant with a pump 10 % short in both directions (displacement -10 %)."""
    return _track(estimate=True, trajectory=1, gains=(0.9, 0.9))


def test_the_trajectory_slows_to_what_a_short_pump_delivers_within_the_speed_limit(slow_pump_run):
    """Without the estimate the 2800 rpm trajectory needs 3111 rpm of a pump 10 % short: the speed reference
    sits at the 3000 rpm limit and the piston falls behind (max error over 10 mm). With it the trajectory's
    clock slows once g is learnt: the speed reference stays below the limit less 3 rad/s, the demands are
    met (measured 0.12 / 1.5 mm), and the reference arrives back at the low angle later (the cycle is
    longer) but exactly there."""
    errors, commands, _, _, settings = slow_pump_run
    speeds = np.abs([c.motor_speed_reference for c in commands])
    assert np.max(speeds) < settings.speed_limit - 3.0
    assert np.mean(errors) <= 1e-3 and np.max(errors) <= 2e-3
    nominal_errors, nominal_commands, _, _, _ = _track(estimate=False, trajectory=1, gains=(0.9, 0.9))
    assert np.max(np.abs([c.motor_speed_reference for c in nominal_commands])) == settings.speed_limit
    assert np.max(nominal_errors) > 10e-3
    angles = np.array([c.boom_angle_reference for c in commands])
    nominal_angles = np.array([c.boom_angle_reference for c in nominal_commands])
    assert angles[-1] == nominal_angles[-1] == pytest.approx(-0.3, abs=1e-12)
    arrivals = [np.flatnonzero(np.abs(a - a[-1]) > 1e-9)[-1] for a in (angles, nominal_angles)]
    assert 0.3 < (arrivals[0] - arrivals[1]) * SAMPLE_TIME < 1.0


def test_a_state_saved_while_the_trajectory_slows_continues_bit_for_bit(slow_pump_run):
    """Saved while g_raise falls to 0.9 in the move up (the rate following it), restored and fed the same
    measurements: every command of the rest of the run is the same, to the last bit."""
    first, again = _rest_of_the_run_restored(slow_pump_run)
    assert again == slow_pump_run[1][first:]

"""The composed controller: closed loop on the thesis' linear plant, feed-forwards, modes, safety, state."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.signal import StateSpace, cont2discrete, lsim

from fmus.common.boom_geometry import BoomGeometry
from fmus.common.oil_properties import effective_bulk_modulus
from fmus.controller.feedforward import ReopeningFlowFeedForward, pressure_feedforward
from fmus.controller.linear_plant import boom_angle_model
from fmus.controller.mode_logic import Mode, Reason
from fmus.controller.pressure_controllers import scheduled_proportional_gain
from fmus.controller.reference_pressure import RigidBoomModel
from fmus.controller.rig_constants import (
    DISPLACEMENT_PER_RADIAN,
    EXTERNAL_LEAKAGE_COEFFICIENT,
    INTERNAL_LEAKAGE_COEFFICIENT,
    MOTOR_SPEED_LIMIT,
    PISTON_AREA,
)
from fmus.controller.supervisor import ControllerError, ControllerSettings, Measurements, Supervisor

# eq 4.26 from the shared module, called from Python: its plain original is 70x cheaper than numba dispatch.
bulk_modulus = getattr(effective_bulk_modulus, "py_func", effective_bulk_modulus)
T = 1e-3
THETA0, P_A0, P_B0 = -0.3, 75.2e5, 3e5


def _measure(angle=THETA0, p_a=P_A0, p_b=P_B0, p_pa=None, p_acc=P_B0, speed=0.0, active=True):
    return Measurements(angle, p_a, p_b, p_a if p_pa is None else p_pa, p_acc, speed, active)


@pytest.fixture(scope="module")
def step_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("trajectory") / "step.csv"
    path.write_text("time,theta1\n0.0,-0.3\n0.5,-0.3\n0.5001,-0.29\n30.0,-0.29\n", encoding="utf-8")
    return str(path)


def test_closed_loop_on_the_linear_plant_matches_the_continuous_design(step_file):
    # P 1758 with HPPF, sampled at 1 ms with zero-order hold, on the 5-state plant of eq 6.18-6.20 (motor
    # neglected as in eq 7.10): the response to a 0.01 rad step agrees with the continuous closed loop of
    # eq 7.11-7.12 within 1 % of the step. This also checks that the HPPF is subtracted (eq 7.11).
    supervisor = Supervisor(
        ControllerSettings(
            trajectory=2, trajectory_file=step_file, velocity_feedforward=False, pressure_controller=0
        )
    )
    plant = boom_angle_model(with_pressure_feedback=False)
    a, b, _, _, _ = cont2discrete((plant.a, plant.b, plant.c, np.zeros((1, 1))), T, method="zoh")
    state = np.zeros(5)
    steps = 8000
    angles = np.empty(steps)
    for k in range(steps):
        angles[k] = THETA0 + state[0]
        commands = supervisor.step(_measure(angle=angles[k], p_a=P_A0 + state[4]))
        state = a @ state + b[:, 0] * commands.motor_speed_reference
    with_hppf = boom_angle_model()
    gain = 1758.0
    closed = StateSpace(with_hppf.a - gain * with_hppf.b @ with_hppf.c, gain * with_hppf.b, with_hppf.c, 0.0)
    time = np.arange(steps) * T
    reference = np.where(time >= 0.501 - 1e-9, 0.01, 0.0)
    _, continuous, _ = lsim(closed, reference, time)
    assert np.max(np.abs(angles - THETA0 - continuous)) < 0.01 * 0.01
    assert angles[-1] - THETA0 == pytest.approx(0.01 * 0.9957, rel=2e-3)  # P-only static error (DC 0.9957)


def test_velocity_feedforward_eq_7_2():
    supervisor = Supervisor(ControllerSettings(start_from_measured_angle=False, pressure_controller=0))
    geometry = BoomGeometry()
    p_pa, p_b, p_acc = 76e5, 3.2e5, 2.9e5
    for _ in range(8000):  # into the cruise of the move up (8 s)
        commands = supervisor.step(_measure(p_a=p_pa, p_pa=p_pa, p_b=p_b, p_acc=p_acc, angle=THETA0))
    angle_reference, velocity_reference = supervisor.trajectory.sample(7999 * T)
    assert commands.boom_angle_reference == angle_reference
    assert velocity_reference > 0.05
    flow = geometry.position_per_angle(angle_reference) * velocity_reference * PISTON_AREA
    leakage = EXTERNAL_LEAKAGE_COEFFICIENT * (p_pa - p_acc) + INTERNAL_LEAKAGE_COEFFICIENT * (p_pa - p_b)
    assert commands.velocity_feedforward == pytest.approx(
        (flow + leakage) / DISPLACEMENT_PER_RADIAN, rel=1e-12
    )
    assert leakage / DISPLACEMENT_PER_RADIAN == pytest.approx(1.1, abs=0.05)  # about 0.1 l/min at 75 bar
    assert commands.cylinder_position_reference == pytest.approx(
        float(geometry.cylinder_position(angle_reference)), rel=1e-12
    )


def test_hppf_is_subtracted():
    supervisor = Supervisor(ControllerSettings(start_from_measured_angle=False, pressure_controller=0))
    supervisor.step(_measure())
    commands = supervisor.step(_measure(p_a=P_A0 + 10e5))  # p_A rises by 10 bar
    # p_D = K_HPPF omega_f (high-passed p_A): +12.1 rad/s, and it enters omega_ref with a minus sign.
    assert commands.pressure_feedback == pytest.approx(-2.03e-6 * 5.96 * 10e5, rel=0.01)


def test_passive_pressure_feedback():
    # Appendix H: omega_PF = -K_PF p_A / K_V = -128 rad/s at 75.2 bar.
    supervisor = Supervisor(
        ControllerSettings(
            start_from_measured_angle=False, pressure_feedback=False, passive_pressure_feedback=True
        )
    )
    commands = supervisor.step(_measure())
    assert commands.pressure_feedback == pytest.approx(-2.733e-11 * P_A0 / 1.6e-6, rel=1e-12)
    assert commands.pressure_feedback == pytest.approx(-128.4, abs=0.1)


def test_speed_reference_is_limited():
    limit = 100.0
    supervisor = Supervisor(ControllerSettings(start_from_measured_angle=False, speed_limit=limit))
    for _ in range(100):
        commands = supervisor.step(_measure(angle=-0.4))  # 0.1 rad below the reference: 175.8 rad/s of P
    assert commands.position_feedback > limit
    assert commands.motor_speed_reference == limit


@settings(max_examples=60, deadline=None)
@given(
    angle=st.floats(-0.45, 0.57),
    pressures=st.lists(st.floats(-1e5, 250e5), min_size=4, max_size=4),
    speed=st.floats(-376.0, 376.0),
    variant=st.integers(0, 4),
    active=st.booleans(),
)
def test_speed_reference_never_exceeds_3000_rpm(angle, pressures, speed, variant, active):
    supervisor = Supervisor(ControllerSettings(position_controller=variant, reopening_feedforward=1))
    for _ in range(20):
        commands = supervisor.step(Measurements(angle, *pressures, speed, active))
        assert abs(commands.motor_speed_reference) <= MOTOR_SPEED_LIMIT


@pytest.mark.parametrize(
    ("index", "changes"),
    [
        (0, {"angle": 0.6}),
        (1, {"p_a": 300e5}),
        (2, {"p_b": -2e5}),
        (3, {"p_pa": math.nan}),
        (4, {"p_acc": 1e9}),
        (5, {"speed": 400.0}),
    ],
)
def test_out_of_range_sensor_switches_to_safe_mode(index, changes):
    supervisor = Supervisor(ControllerSettings(start_from_measured_angle=False))
    supervisor.step(_measure())
    commands = supervisor.step(_measure(**changes))
    assert commands.mode == Mode.SAFE
    assert commands.mode_change_reason == Reason.SENSOR_OUT_OF_RANGE + index
    assert not commands.pocv_open
    assert commands.motor_speed_reference == 0.0
    commands = supervisor.step(_measure())  # latched: stays safe with good values again
    assert commands.mode == Mode.SAFE


def _toy_pump_pressure(p_pa, speed):
    """p_PA of the pump lines with the POCVs closed (eq 8.1), one explicit 1 ms step (beta from eq 4.26)."""
    stiffness = bulk_modulus(p_pa) / 5.568e-4
    leakage = (EXTERNAL_LEAKAGE_COEFFICIENT + INTERNAL_LEAKAGE_COEFFICIENT) * p_pa
    return p_pa + T * stiffness * (DISPLACEMENT_PER_RADIAN * speed - leakage - 2e-9)  # extra leak: 0.12 l/min


@pytest.mark.parametrize("feedforward", [0, 1, 2])
def test_holding_cycle_through_every_interval(feedforward):
    # Tables 9.2 and 11.1 driven by the benchmark's hold window; the boom follows its reference exactly,
    # p_PA leaks while the POCVs are closed and is pumped back up by the pressure controller.
    supervisor = Supervisor(
        ControllerSettings(
            start_from_measured_angle=False,
            hold_request_from_trajectory=True,
            pressure_controller=4,
            reopening_feedforward=feedforward,
        )
    )
    start, end = supervisor.trajectory.hold_window
    p_a, p_pa = P_A0, P_A0
    modes = []
    first_pressure_sample = None
    for k in range(round((end + 2.0) / T)):
        angle, _ = supervisor.trajectory.sample(k * T)
        commands = supervisor.step(_measure(angle=angle, p_a=p_a, p_pa=p_pa))
        if not modes or modes[-1][0] != commands.mode:
            modes.append((commands.mode, commands.mode_change_reason, k * T))
            if commands.mode == Mode.PRESSURE:
                first_pressure_sample = (commands, p_pa)
        if commands.pocv_open:
            p_pa = p_a
        else:
            p_pa = _toy_pump_pressure(p_pa, commands.motor_speed_reference)
            assert commands.mode in (Mode.HOLDING, Mode.PRESSURE)
        if commands.mode == Mode.HOLDING:
            assert commands.motor_speed_reference == 0.0
    expected = [Mode.POSITION, Mode.HOLDING, Mode.PRESSURE]
    expected += [Mode.REOPENING, Mode.POSITION_AFTER_HOLD] if feedforward else [Mode.POSITION_AFTER_HOLD]
    assert [mode for mode, _, _ in modes] == expected
    assert modes[1][1] == Reason.HOLD_REQUESTED_ON_TARGET
    assert modes[1][2] == pytest.approx(start, abs=T)
    assert modes[2][1] == Reason.MOVE_REQUESTED_PRESSURE_LOW
    assert modes[2][2] == pytest.approx(end, abs=T)
    commands, p_pa_then = first_pressure_sample
    gain = scheduled_proportional_gain(bulk_modulus(p_pa_then))
    error = P_A0 - p_pa_then
    integral = 3.608e-6 * 0.5 * T * error  # first Tustin sample of the integrator
    assert commands.pressure_control == pytest.approx(gain * error + integral, rel=1e-9)
    assert commands.pressure_reference == P_A0
    assert commands.closing_pressure == P_A0
    build_up = modes[3][2] - modes[2][2]
    assert 0.01 < build_up < 1.0  # section 9.1: about 0.3 s to settle within 2 bar


def test_head_start_and_delayed_opening():
    supervisor = Supervisor(
        ControllerSettings(
            start_from_measured_angle=False,
            hold_request_from_trajectory=True,
            reopening_feedforward=2,
            opening_delay=0.05,
            head_start_speed=20.0,
        )
    )
    _, end = supervisor.trajectory.hold_window
    seen = []
    for k in range(round((end + 0.5) / T)):
        angle, _ = supervisor.trajectory.sample(k * T)
        commands = supervisor.step(_measure(angle=angle))  # pressures match: no pressure mode needed
        if commands.mode == Mode.REOPENING:
            seen.append((commands.pocv_open, commands.motor_speed_reference, commands.head_start))
    closed = [entry for entry in seen if not entry[0]]
    assert len(closed) == 50  # 0.05 s of delay at 1 ms
    assert all(speed == 20.0 and head == 20.0 for _, speed, head in closed)
    assert seen[len(closed)][0] and seen[len(closed)][2] == 0.0


@pytest.mark.parametrize("air", [0.009, 0.02])
def test_flow_feedforward_against_a_radau_reference(air):
    # The pilot-volume model inside the FFF: d p/dt = x_v(t) K beta(p)/V sqrt(p_A,con - p),
    # x_v = 1 - e^(-t/tau), beta of the assumed air (eq 4.26); the volume taken in must match a Radau
    # solution within 1 %.
    fff = ReopeningFlowFeedForward(scale=1.0, air_volume_fraction=air)
    target, start = 75e5, 3e5

    def bulk_modulus_of_the_air(pressure):
        return bulk_modulus(pressure, air_volume_fraction=air)

    fff.start(target, start)
    steps = 300
    speeds = np.array([fff.update(T) for _ in range(steps)])
    pilot = np.cumsum(speeds) * DISPLACEMENT_PER_RADIAN * T  # volume into V_3/2 [m^3] so far

    def rate(t, p):
        spool = 1.0 - math.exp(-t / fff.spool_time_constant)
        beta = bulk_modulus_of_the_air(p[0])
        return [spool * fff.flow_gain * beta / fff.volume * math.sqrt(max(target - p[0], 0))]

    time = np.arange(1, steps + 1) * T
    reference = solve_ivp(rate, (0.0, time[-1]), [start], method="Radau", rtol=1e-10, atol=1e-3, t_eval=time)
    # Volume taken in = V * integral of dp / beta(p) along the reference pressure.
    volumes = []
    for p_end in reference.y[0]:
        ps = np.linspace(start, p_end, 2001)
        compliance = 1.0 / np.array([bulk_modulus_of_the_air(p) for p in ps])
        volumes.append(fff.volume * np.trapezoid(compliance, ps))
    volumes = np.array(volumes)
    assert np.max(np.abs(pilot - volumes)) < 0.01 * volumes[-1]
    assert speeds[0] > 0.0 and speeds[-1] < 0.05 * np.max(speeds)  # the flow dies out as p_3/2 -> p_A,con


def test_the_reopenings_flow_feedforward_takes_the_assumed_air():
    """The supervisor's FFF (its compiled kernel) is the pilot model with `assumed_air_volume_fraction`'s oil,
    the one the compressibility feed-forward assumes: 2 % air asks more than the model's 0.9 %."""

    def reopening_pulse(air: float) -> tuple[list[float], float]:
        settings = ControllerSettings(
            start_from_measured_angle=False,
            hold_request_from_trajectory=True,
            reopening_feedforward=1,
            rigid_boom=RigidBoomModel(air_volume_fraction=air),
        )
        supervisor = Supervisor(settings)
        _, end = supervisor.trajectory.hold_window
        pulse, closing = [], None
        for k in range(round((end + 0.5) / T)):
            angle, _ = supervisor.trajectory.sample(k * T)
            commands = supervisor.step(_measure(angle=angle))
            if commands.mode == Mode.REOPENING and commands.pocv_open:
                pulse.append(commands.flow_feedforward)
                closing = commands.closing_pressure
        return pulse, closing

    pulses = {}
    for air in (0.009, 0.02):
        pulse, closing = reopening_pulse(air)
        model = ReopeningFlowFeedForward(air_volume_fraction=air)
        model.start(closing, P_B0)  # the pilot volume starts at p_acc
        assert len(pulse) > 10
        assert pulse == pytest.approx([model.update(T) for _ in pulse], rel=1e-12)
        pulses[air] = sum(pulse)
    assert pulses[0.02] > 1.3 * pulses[0.009]


def test_pressure_feedforward_laws():
    # eq 11.2 as printed: K sqrt(|p_A,con - p_A|) (0.075 rad/s at 11 bar); appendix J's linear P gain: 24.9.
    assert pressure_feedforward(75e5, 64e5) == pytest.approx(2.264e-5 * math.sqrt(11e5), rel=1e-12)
    assert pressure_feedforward(75e5, 86e5) == pytest.approx(-2.264e-5 * math.sqrt(11e5), rel=1e-12)
    assert pressure_feedforward(75e5, 64e5, square_root=False) == pytest.approx(24.904, rel=1e-12)


def test_bit_identical_reruns_and_state_round_trip():
    def run(supervisor, count, offset=0):
        outputs = []
        for k in range(offset, offset + count):
            commands = supervisor.step(
                _measure(angle=-0.3 + 1e-4 * math.sin(k * 1e-2), p_a=P_A0 + 1e4 * k % 7)
            )
            outputs.append((commands.motor_speed_reference, commands.mode, commands.pocv_open))
        return outputs

    chosen = ControllerSettings(
        position_controller=3, hold_request_from_trajectory=True, reopening_feedforward=1
    )
    first, second = Supervisor(chosen), Supervisor(chosen)
    assert run(first, 3000) == run(second, 3000)
    saved = first.state_vector()
    later = run(first, 2000, 3000)
    restored = Supervisor(chosen)
    restored.load_state_vector(saved)
    assert run(restored, 2000, 3000) == later


def test_bad_settings_are_refused(tmp_path):
    with pytest.raises(ControllerError, match="position_controller = 7 is not a known variant"):
        Supervisor(ControllerSettings(position_controller=7))
    with pytest.raises(ControllerError, match="t1 < t2 < t3"):
        Supervisor(ControllerSettings(time_based_switching=True, t1=5.0, t2=4.0))
    with pytest.raises(ControllerError, match=r"physical pressure range \[30000000.0, 10000000.0\] is empty"):
        Supervisor(ControllerSettings(pressure_range=(3e7, 1e7)))
    missing = str(tmp_path / "missing.csv")
    with pytest.raises(ControllerError, match=r"missing\.csv' does not exist"):
        Supervisor(ControllerSettings(trajectory=2, trajectory_file=missing))


@pytest.mark.parametrize("hold_angle", [-0.2, 0.1])
def test_hold_angle_moves_the_static_hold_and_keeps_the_cruise_velocity(hold_angle):
    # Section 10.1 holds low and high: the benchmark stops at hold_angle for the static hold, and the move
    # there cruises at the velocity calibrated on the full benchmark (-0.3 -> +0.4 rad).
    default = Supervisor(ControllerSettings(start_from_measured_angle=False)).trajectory
    moved = Supervisor(ControllerSettings(start_from_measured_angle=False, hold_angle=hold_angle)).trajectory
    start, end = moved.hold_window
    for time in np.linspace(start, end, 7):
        assert moved.sample(time) == (pytest.approx(hold_angle, abs=1e-12), pytest.approx(0.0, abs=1e-12))
    _, velocities = moved.profile.evaluate(np.arange(0.0, moved.duration, T))
    assert np.max(np.abs(velocities)) == pytest.approx(default.cruise_velocity, rel=1e-9)
    assert moved.sample(moved.duration + 1.0)[0] == pytest.approx(THETA0, abs=1e-12)
    assert end - start == pytest.approx(default.hold_window[1] - default.hold_window[0], abs=1e-12)

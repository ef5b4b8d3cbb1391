"""The supervisory controller: one ``step(measurements) -> commands`` per 1 ms sample (thesis chapters 7-13).

Each sample:

1. check every measurement against its physical range (out of range: SAFE mode, POCVs closed, speed 0);
2. read the reference theta1_ref, theta1_dot_ref from the trajectory, and x_ref, x_dot_ref from the boom
   geometry (eq 4.39, 4.41);
3. let the mode logic choose the active controller (``mode_logic.py``, Tables 9.1, 9.2 and 11.1);
4. add up the motor speed reference of that mode (Table 11.1):

   * POSITION and POSITION_AFTER_HOLD:  omega_ref = C(e_theta) + omega_VFF - p_D
   * HOLDING and SAFE:                  omega_ref = 0 (the thesis' "internal model control" interval)
   * PRESSURE:                          omega_ref = C_p(p_A - p_PA; beta_PA(p_PA)) [+ m_hat leakage speed]
   * REOPENING:                         head start until the POCVs open, then C(e_theta) - p_D + FFF or PFF
                                        [+ m_hat leakage speed]
   * OPEN_LOOP:                         the chapter 5 steps

5. limit omega_ref to +-3000 rpm.

With ``leakage_estimation`` (beyond the thesis, ``leakage_estimation.py``) the pump leakage multiplier
m_hat is learnt while the boom rests with the POCVs open; it scales the VFF's leakage term, and its
leakage-replacing speed is added in PRESSURE (at p_PA = p_A, the pressure to be reached) and in REOPENING
(where Table 11.1 has no VFF), the terms in brackets above. Without it m_hat stays 1 and the brackets are 0:
the thesis' controller.

With ``flow_gain_estimation`` (beyond the thesis, ``flow_gain_estimation.py``) the pump's flow gain relative
to the model's is learnt while the boom moves, one estimate per direction of flow; the VFF's piston term, the
compressibility feed-forward and the FFF are divided by it. Without it both estimates stay 1.

Every contribution is reported separately for plots (``Commands``). Time is counted in samples from the
start, so reruns are bit-identical.

The samples run as one compiled kernel (``compiled_supervisor.run_samples``) over flat vectors of state,
coefficients and choices; each step above is its concept module's compiled function, with the thesis'
equations beside it. :class:`Supervisor` checks the settings, computes the coefficients with the concept
classes, builds the trajectory, runs the kernel and saves and restores its state. What stays in Python is
the first sample's start of the benchmark from the measured angle: the trajectory is built again from that
angle (its cruise velocity calibrated once, then read from the package's cache), as it is when a state
saved at another start angle is restored.
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass, field
from pathlib import Path

import numpy as np

from ..common.boom_geometry import BoomGeometry
from ..common.package_cache import cached_solution
from .compiled_supervisor import (
    CHANGES_START,
    COMMAND_FIELDS,
    COMMANDS,
    MEASUREMENTS,
    SAMPLE_COUNT_INDEX,
    START_ANGLE_INDEX,
    STATE_COUNT,
    Commands,
    Measurements,
    commands_of,
    initial_state,
    kernel_flags,
    kernel_parameters,
    load_trajectory,
    restore_state,
    run_samples,
    start_samples,
)
from .discretisation import DISCRETISATION_METHODS
from .feedforward import (
    FLOW_FEEDFORWARD_SCALE,
    PILOT_SPOOL_TIME_CONSTANT,
    PILOT_VALVE_FLOW_GAIN,
    PILOT_VOLUME,
    PRESSURE_FEEDFORWARD_GAIN,
)
from .flow_gain_estimation import FLOW_GAIN_BOUNDS, FLOW_GAIN_RATE_LIMIT, FLOW_GAIN_TIME_CONSTANT
from .leakage_estimation import LEAKAGE_TIME_CONSTANT
from .mode_logic import SwitchingSettings
from .position_controllers import POSITION_CONTROLLER_DESIGNS
from .pressure_controllers import PRESSURE_CONTROLLER_DESIGNS
from .pressure_feedback import PRESSURE_FEEDBACK_CORNER, PRESSURE_FEEDBACK_GAIN
from .reference_pressure import RigidBoomModel
from .rig_constants import (
    BOOM_ANGLE_MAX,
    BOOM_ANGLE_MIN,
    MOTOR_SPEED_LIMIT,
    PASCAL_PER_BAR,
    SAMPLE_TIME,
)
from .trajectories import (
    BENCHMARK_PEAK_MOTOR_SPEEDS,
    HIGH_ANGLE,
    LOW_ANGLE,
    OPEN_LOOP_SEGMENT_DURATION,
    OPEN_LOOP_STEP_SPEED,
    TRAJECTORY_RATE_CHANGE_LIMIT,
    TRAJECTORY_RATE_HEADROOM,
    BenchmarkTimings,
    BenchmarkTrajectory,
    TabulatedTrajectory,
    read_trajectory_file,
)
from .variants import (
    BENCHMARK_TRAJECTORIES,
    DiscretisationVariant,
    PositionControllerVariant,
    PressureControllerVariant,
    ReopeningFeedforwardVariant,
    TrajectoryVariant,
)

__all__ = ["Commands", "ControllerError", "ControllerSettings", "Measurements", "Supervisor"]

# the whole package (every source it holds): its cache keeps the calibrated cruise velocities
_PACKAGE_FOLDER = Path(__file__).absolute().parents[1]

_MODE = COMMAND_FIELDS.index("mode")
_SWITCHING = SwitchingSettings()  # the mode logic's defaults
_BENCHMARK_TIMINGS = BenchmarkTimings()  # the benchmark's defaults

TRAJECTORY_NAMES = ("benchmark, 1000 rpm", "benchmark, 2800 rpm", "user CSV file", "open-loop steps +-50 rpm")
"""Numbered as the parameter ``trajectory`` (0-3)."""

REOPENING_FEEDFORWARD_NAMES = ("none", "flow feed-forward (eq 11.1)", "pressure feed-forward (eq 11.2)")
"""Numbered as the parameter ``reopening_feedforward`` (0-2)."""


@dataclass(frozen=True)
class ControllerSettings:
    """Every choice the thesis tested, with its defaults. Units: rad, rad/s, Pa, s."""

    position_controller: int = PositionControllerVariant.P  # index into POSITION_CONTROLLER_DESIGNS
    discretisation: int = DiscretisationVariant.TUSTIN  # or EXACT (zero-order hold)
    pressure_feedback: bool = True  # HPPF (section 7.4.1)
    pressure_feedback_gain: float = PRESSURE_FEEDBACK_GAIN
    pressure_feedback_corner: float = PRESSURE_FEEDBACK_CORNER
    passive_pressure_feedback: bool = False  # appendix H (rejected by the thesis; an option)
    velocity_feedforward: bool = True  # VFF (section 7.2)
    leakage_compensation: bool = True  # the leakage terms of eq 7.2
    pressure_controller: int = (
        PressureControllerVariant.GAIN_SCHEDULED_P
    )  # PRESSURE_CONTROLLER_DESIGNS, Table 9.3
    pressure_gain_reduction: bool = False  # the 30 % of section 10.1.3
    trajectory: int = TrajectoryVariant.BENCHMARK_1000_RPM  # index into TRAJECTORY_NAMES
    trajectory_file: str = ""
    start_from_measured_angle: bool = True  # the benchmark starts where the boom is
    start_angle: float = LOW_ANGLE  # used when start_from_measured_angle is False
    static_hold_duration: float = _BENCHMARK_TIMINGS.static_hold
    hold_angle: float = HIGH_ANGLE  # theta1 of the benchmark's static hold
    time_based_switching: bool = False  # Table 9.1 instead of Table 9.2/11.1
    hold_request_from_trajectory: bool = True  # AHI = 0 inside the benchmark's hold window
    t1: float = _SWITCHING.t1
    t2: float = _SWITCHING.t2
    t3: float = _SWITCHING.t3
    reopening_feedforward: int = ReopeningFeedforwardVariant.NONE  # index into REOPENING_FEEDFORWARD_NAMES
    flow_feedforward_scale: float = FLOW_FEEDFORWARD_SCALE
    pilot_valve_flow_gain: float = PILOT_VALVE_FLOW_GAIN
    pilot_volume: float = PILOT_VOLUME
    pilot_spool_time_constant: float = PILOT_SPOOL_TIME_CONSTANT
    pressure_feedforward_gain: float = PRESSURE_FEEDFORWARD_GAIN
    pressure_feedforward_square_root: bool = True  # eq 11.2 as printed
    opening_delay: float = _SWITCHING.opening_delay  # chapter 13: delayed POCV opening
    head_start_speed: float = 0.0  # chapter 13: motor speed before the POCVs open
    reopening_min_duration: float = _SWITCHING.reopening_min_duration
    reopening_max_duration: float = _SWITCHING.reopening_max_duration
    hold_entry_timeout: float = _SWITCHING.hold_entry_timeout  # then the hold starts on a settled error
    pressure_build_up_timeout: float = _SWITCHING.pressure_build_up_timeout  # then the POCVs reopen anyway
    speed_limit: float = MOTOR_SPEED_LIMIT
    open_loop_step_speed: float = OPEN_LOOP_STEP_SPEED
    open_loop_segment_duration: float = OPEN_LOOP_SEGMENT_DURATION
    boom_angle_range: tuple[float, float] = (BOOM_ANGLE_MIN - 0.05, BOOM_ANGLE_MAX + 0.05)
    pressure_range: tuple[float, float] = (-1.0 * PASCAL_PER_BAR, 250.0 * PASCAL_PER_BAR)
    motor_speed_range: tuple[float, float] = (-1.2 * MOTOR_SPEED_LIMIT, 1.2 * MOTOR_SPEED_LIMIT)
    # Options beyond the thesis (model notes, closed-loop check), see reference_pressure.py:
    reference_pressure_feedback: bool = False  # HPPF on p_A - p_A,ref
    compressibility_feedforward: bool = False  # (V_A + V_PA)/beta dp_A,ref/dt / K_V
    leakage_estimation: bool = False  # learn the pump leakage multiplier at rest (leakage_estimation.py)
    leakage_estimate_time_constant: float = LEAKAGE_TIME_CONSTANT
    flow_gain_estimation: bool = False  # learn the pump's flow gain while moving (flow_gain_estimation.py)
    flow_gain_time_constant: float = FLOW_GAIN_TIME_CONSTANT
    flow_gain_rate_limit: float = FLOW_GAIN_RATE_LIMIT  # [1/s]
    flow_gain_min: float = FLOW_GAIN_BOUNDS[0]
    flow_gain_max: float = FLOW_GAIN_BOUNDS[1]
    trajectory_rate_headroom: float = TRAJECTORY_RATE_HEADROOM  # [rad/s] (trajectories.py)
    trajectory_rate_change_limit: float = TRAJECTORY_RATE_CHANGE_LIMIT  # [1/s]
    rigid_boom: RigidBoomModel = field(default_factory=RigidBoomModel)

    def problems(self) -> list[str]:
        """A message for every setting that is not allowed (empty if all are)."""
        messages = []
        choices = (
            ("position_controller", self.position_controller, len(POSITION_CONTROLLER_DESIGNS)),
            ("discretisation", self.discretisation, len(DISCRETISATION_METHODS)),
            ("pressure_controller", self.pressure_controller, len(PRESSURE_CONTROLLER_DESIGNS)),
            ("trajectory", self.trajectory, len(TRAJECTORY_NAMES)),
            ("reopening_feedforward", self.reopening_feedforward, len(REOPENING_FEEDFORWARD_NAMES)),
        )
        for name, value, count in choices:
            if not (isinstance(value, int) and 0 <= value < count):
                messages.append(f"{name} = {value!r} is not a known variant; use 0 ... {count - 1}")
        if self.time_based_switching and not self.t1 < self.t2 < self.t3:
            messages.append(f"time-based switching needs t1 < t2 < t3; got {self.t1}, {self.t2}, {self.t3} s")
        if not 0.0 < self.speed_limit <= MOTOR_SPEED_LIMIT:
            messages.append(f"speed_limit = {self.speed_limit} rad/s must be in (0, {MOTOR_SPEED_LIMIT}]")
        if self.reopening_min_duration > self.reopening_max_duration:
            messages.append("reopening_min_duration must not exceed reopening_max_duration")
        for name in (
            "hold_entry_timeout",
            "pressure_build_up_timeout",
            "leakage_estimate_time_constant",
            "flow_gain_time_constant",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                messages.append(f"{name} = {value!r} s must be a positive number of seconds")
        if not (math.isfinite(self.flow_gain_rate_limit) and self.flow_gain_rate_limit > 0.0):
            messages.append(f"flow_gain_rate_limit = {self.flow_gain_rate_limit!r} 1/s must be positive")
        if not 0.0 < self.flow_gain_min <= 1.0 <= self.flow_gain_max < math.inf:
            messages.append(
                f"the flow gain bounds [{self.flow_gain_min!r}, {self.flow_gain_max!r}] must hold 1 and be "
                "positive and finite"
            )
        if not 0.0 <= self.trajectory_rate_headroom < self.speed_limit:
            messages.append(
                f"trajectory_rate_headroom = {self.trajectory_rate_headroom!r} rad/s must be at least 0 and "
                f"below speed_limit = {self.speed_limit!r} rad/s"
            )
        if not (math.isfinite(self.trajectory_rate_change_limit) and self.trajectory_rate_change_limit > 0.0):
            messages.append(
                f"trajectory_rate_change_limit = {self.trajectory_rate_change_limit!r} 1/s must be positive"
            )
        for name, (low, high) in (
            ("boom angle", self.boom_angle_range),
            ("pressure", self.pressure_range),
            ("motor speed", self.motor_speed_range),
        ):
            if not low < high:
                messages.append(f"the physical {name} range [{low}, {high}] is empty")
        return messages


class ControllerError(ValueError):
    """Settings or files the controller cannot work with; the message says which and why."""


class Supervisor:
    """The supervisory controller: ``step(measurements) -> commands``, or ``run`` on :attr:`measurements`.

    ``step`` is one sample for Python callers. The FMU writes :attr:`measurements` (the fields of
    :class:`Measurements`, AHI as 0.0 or 1.0), calls :meth:`run` for the samples of a communication step
    and reads :attr:`commands` (the fields of :class:`Commands`) and :attr:`changes` (the mode changes).
    :attr:`state` is everything that changes from sample to sample (the FMU state).
    """

    def __init__(self, settings: ControllerSettings = ControllerSettings(), sample_time: float = SAMPLE_TIME):
        problems = settings.problems()
        if problems:
            raise ControllerError("; ".join(problems))
        self.settings = settings
        self.sample_time = float(sample_time)
        self.geometry = BoomGeometry()
        self.trajectory = self._make_trajectory()
        uses_reference_pressure = self.trajectory is not None and (
            settings.reference_pressure_feedback or settings.compressibility_feedforward
        )
        self._parameters = kernel_parameters(settings, self.sample_time, self.geometry)
        self._flags = kernel_flags(settings, uses_reference_pressure)
        self._knots = load_trajectory(self._parameters, self._flags, self.trajectory)
        start = self.trajectory.start_angle if isinstance(self.trajectory, BenchmarkTrajectory) else math.nan
        self.state = initial_state(settings, start)
        self._allocate_io(1)
        # Compile (or load from the cache) now, not in the first sample.
        run_samples(self.state, self._parameters, self._flags, self._knots, self.io, 0, 0.0)

    def _allocate_io(self, samples: int) -> None:
        """``io`` with room for the mode changes of ``samples`` samples; its views ``measurements``,
        ``commands`` and ``changes`` (rows of four: sample index, mode before, mode after, reason)."""
        io = np.zeros(CHANGES_START + 4 * samples)
        previous = getattr(self, "io", None)
        if previous is not None:
            io[:CHANGES_START] = previous[:CHANGES_START]
        self.io = io
        self.capacity = samples
        self.measurements = io[MEASUREMENTS]
        self.commands = io[COMMANDS]
        self.changes = io[CHANGES_START:].reshape(samples, 4)

    def _make_trajectory(self) -> BenchmarkTrajectory | TabulatedTrajectory | None:
        settings = self.settings
        if settings.trajectory in BENCHMARK_TRAJECTORIES:
            timings = BenchmarkTimings(static_hold=settings.static_hold_duration)
            peak_speed = BENCHMARK_PEAK_MOTOR_SPEEDS[settings.trajectory]
            per_angle = self.geometry.position_per_angle  # dx/dtheta1 (eq 4.41)
            # The cruise velocity is the one calibrated on the full benchmark (-0.3 -> +0.4 rad), also for a
            # hold elsewhere, which changes where the boom stops, not how fast it moves (a short move cruises
            # slower, see trajectories._move_knots). Solved once, then read from the package's cache.
            cruise_velocity = cached_solution(
                _PACKAGE_FOLDER,
                "benchmark-cruise-velocity",
                (peak_speed, *astuple(timings), LOW_ANGLE, HIGH_ANGLE, *self.geometry.triangle),
                lambda: [BenchmarkTrajectory(peak_speed, per_angle, timings=timings).cruise_velocity],
            )[0]
            return BenchmarkTrajectory(
                peak_speed,
                per_angle,
                start_angle=settings.start_angle,
                high_angle=settings.hold_angle,
                timings=timings,
                cruise_velocity=cruise_velocity,
            )
        if settings.trajectory == TrajectoryVariant.CSV_FILE:
            try:
                return read_trajectory_file(settings.trajectory_file)
            except ValueError as error:
                raise ControllerError(str(error)) from error
        return None

    def _start_benchmark_at(self, angle: float) -> None:
        """The benchmark from ``angle`` [rad] (the same calibrated cruise velocity)."""
        self.trajectory = self.trajectory.starting_at(angle)
        self._knots = load_trajectory(self._parameters, self._flags, self.trajectory)
        self.state[START_ANGLE_INDEX] = angle

    # ------------------------------------------------------------------------------------------------------
    def run(self, samples: int, previous_mode: float) -> int:
        """Run ``samples`` samples on :attr:`measurements` (the Measurements fields, AHI as 0.0 or 1.0).

        Returns the number of mode changes, the first rows of :attr:`changes` (the first against
        ``previous_mode``); :attr:`commands` holds the last sample's commands."""
        if samples > self.capacity:
            self._allocate_io(samples)
        count = run_samples(
            self.state, self._parameters, self._flags, self._knots, self.io, samples, previous_mode
        )
        if count < 0:  # the first sample is due
            angle = float(self.measurements[0])
            settings = self.settings
            if settings.trajectory in BENCHMARK_TRAJECTORIES and settings.start_from_measured_angle:
                if math.isfinite(angle):
                    self._start_benchmark_at(min(max(angle, BOOM_ANGLE_MIN), BOOM_ANGLE_MAX))
            start_samples(self.state, self._parameters, self._flags, self._knots, self.io)
            count = run_samples(
                self.state, self._parameters, self._flags, self._knots, self.io, samples, previous_mode
            )
        return count

    def step(self, measurements: Measurements) -> Commands:
        """Run one sample: the commands for the measurements taken at its start."""
        self.measurements[:] = measurements  # AHI: True is 1.0
        self.run(1, self.commands[_MODE])
        return commands_of(self.commands)

    @property
    def sample_count(self) -> int:
        """Samples run since the start."""
        return round(self.state[SAMPLE_COUNT_INDEX])

    def state_vector(self) -> np.ndarray:
        """Everything that changes from sample to sample, as one float64 array (for the FMU state)."""
        return self.state.copy()

    def memory(self) -> list[float]:
        """:meth:`state_vector` as a plain list."""
        return self.state.tolist()

    def load_state_vector(self, values: np.ndarray) -> None:
        """Restore :meth:`state_vector`; a vector of another length (another version) is refused."""
        values = np.asarray(values, dtype=np.float64)
        if values.shape != (STATE_COUNT,):
            raise ControllerError(
                f"the saved controller state has {values.size} values, this controller's has {STATE_COUNT} "
                "(a state saved by another version of the controller)"
            )
        restore_state(self.state, self._flags, values)
        start = float(values[START_ANGLE_INDEX])
        if isinstance(self.trajectory, BenchmarkTrajectory) and start != self.trajectory.start_angle:
            self._start_benchmark_at(start)

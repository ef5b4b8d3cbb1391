"""The supervisor's sample as one compiled kernel over flat vectors (thesis chapters 7-13).

:func:`run_samples` runs samples of :class:`~.supervisor.Supervisor` (numba, ``cache=True``, no fastmath).
Each concept is its module's compiled function, called here in the order of a sample (supervisor.py lists
it): the trajectory (``trajectories.sample_knots``), the mode logic (``mode_logic.mode_update``), the leakage
estimate (``leakage_estimation``), the reference pressure (``reference_pressure``), the position and
pressure controllers (``position_controllers.position_control``, ``pressure_controllers.pressure_control``),
the HPPF (``discretisation.first_order_step``), the feed-forwards (``feedforward``) and, after the speed
reference, the flow gain estimate (``flow_gain_estimation``). The kernel works on

* ``state``, the float64 vector of everything that changes from sample to sample (:data:`STATE_COUNT`
  values, the FMU state);
* ``parameters``, a float64 vector of every coefficient (:func:`kernel_parameters`);
* ``flags``, an int64 vector of every choice (:func:`kernel_flags`);
* ``trajectory``, the trajectory's 4 x n knot table (``trajectories.sample_knots``);
* ``io``, the measurements (the fields of :class:`Measurements`, AHI as 0 or 1), the commands (the fields of
  :class:`Commands`) and the mode changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numba import njit

from ..common.boom_geometry import BoomGeometry, cylinder_length_from_angle, length_rate_per_angle
from ..common.oil_properties import effective_bulk_modulus
from .discretisation import DISCRETISATION_METHODS, first_order_rest_state, first_order_step
from .feedforward import (
    ReopeningFlowFeedForward,
    flow_feedforward,
    flow_feedforward_start,
    pressure_feedforward,
    velocity_feedforward,
)
from .flow_gain_estimation import (
    COMPLIANCE_BOUNDS,
    MINIMUM_DELIVERED_SPEED,
    WINDOW_DIRECTION,
    WINDOW_SIZE,
    WINDOW_START_POSITION,
    FlowGainEstimator,
    gain_of_direction,
    learned_flow_gain,
    next_window,
    window_compliance,
    window_compression_angle,
    window_reading,
)
from .leakage_estimation import (
    REST_ANGULAR_VELOCITY,
    REST_SETTLING_TIME,
    STATIC_ANGULAR_VELOCITY,
    AngularVelocityFilter,
    LeakageEstimator,
    angular_velocity_step,
    learned_multiplier,
    nominal_leakage_speed,
)
from .mode_logic import CLOSING_PRESSURE as _LOGIC_CLOSING_PRESSURE
from .mode_logic import (
    LOGIC_STATE_COUNT,
    SWITCHING_PARAMETER_COUNT,
    Mode,
    SwitchingSettings,
    initial_logic_state,
    mode_update,
    pocvs_open,
    switching_parameters,
)
from .mode_logic import MODE as _LOGIC_MODE
from .mode_logic import MODE_START_TIME as _LOGIC_MODE_START_TIME
from .mode_logic import REASON as _LOGIC_REASON
from .mode_logic import WARNINGS as _LOGIC_WARNINGS
from .position_controllers import POSITION_CONTROLLER_DESIGNS, PositionController, position_control
from .pressure_controllers import PRESSURE_CONTROLLER_DESIGNS, PressureController, pressure_control
from .pressure_feedback import PASSIVE_FEEDBACK_GAIN, HighPassPressureFeedback, passive_pressure_feedback
from .reference_pressure import compressibility_speed, rigid_boom_chamber_pressure
from .rig_constants import DISPLACEMENT_PER_RADIAN, PISTON_AREA, VOLUMETRIC_EFFICIENCY
from .trajectories import (
    ACCELERATION_RAMPS,
    next_trajectory_rate,
    open_loop_speed,
    sample_knots,
    trajectory_rate_target,
)
from .variants import PressureControllerVariant, ReopeningFeedforwardVariant, TrajectoryVariant

if TYPE_CHECKING:
    from .supervisor import ControllerSettings

__all__ = [
    "COMMAND_COUNT",
    "COMMAND_FIELDS",
    "MEASUREMENT_COUNT",
    "SAMPLE_COUNT_INDEX",
    "START_ANGLE_INDEX",
    "STATE_COUNT",
    "Commands",
    "Measurements",
    "commands_of",
    "initial_state",
    "kernel_flags",
    "kernel_parameters",
    "load_trajectory",
    "reference_pressure",
    "restore_state",
    "run_samples",
    "start_samples",
]


class Measurements(NamedTuple):
    """One sample of the controller's inputs (SI units, gauge pressures)."""

    boom_angle: float  # theta1 [rad]
    pressure_a: float  # p_A [Pa]
    pressure_b: float  # p_B [Pa]
    pressure_pump_a: float  # p_PA [Pa]
    pressure_accumulator: float  # p_acc [Pa]
    motor_speed: float  # omega_act [rad/s]
    active_holding: bool  # the AHI: False asks for passive holding (Table 9.2)


@dataclass(slots=True)
class Commands:
    """One sample of the controller's outputs; every speed in rad/s, pressures in Pa."""

    motor_speed_reference: float = 0.0
    pocv_open: bool = True
    boom_angle_reference: float = 0.0
    cylinder_position_reference: float = 0.0
    mode: int = int(Mode.POSITION)
    mode_change_reason: int = 0
    pressure_reference: float = 0.0
    closing_pressure: float = 0.0  # p_A,con
    position_feedback: float = 0.0
    velocity_feedforward: float = 0.0
    pressure_feedback: float = 0.0  # -p_D, as it enters omega_ref
    pressure_control: float = 0.0
    flow_feedforward: float = 0.0
    pressure_feedforward: float = 0.0
    head_start: float = 0.0
    open_loop: float = 0.0
    compressibility_feedforward: float = 0.0
    leakage_feedforward: float = 0.0  # m_hat leakage speed in PRESSURE and REOPENING
    estimated_leakage_multiplier: float = 1.0  # m_hat
    controller_warning: int = 0  # bits of mode_logic.Fallback
    estimated_flow_gain_raising: float = 1.0  # g_raise (flow_gain_estimation.py)
    estimated_flow_gain_lowering: float = 1.0  # g_lower


_OPEN_LOOP, _POSITION, _HOLDING, _PRESSURE, _REOPENING, _AFTER_HOLD, _SAFE = (float(int(m)) for m in Mode)

# state (the FMU state: this order is the saved one)
_S_SAMPLE, _S_POSITION, _S_HPPF, _S_PRESSURE = 0, 1, 2, 3
_S_LOGIC = 4  # the mode logic's LOGIC_STATE_COUNT values (mode_logic.MODE, ...)
_S_MODE = _S_LOGIC + _LOGIC_MODE
_S_MODE_START = _S_LOGIC + _LOGIC_MODE_START_TIME
_S_CLOSING = _S_LOGIC + _LOGIC_CLOSING_PRESSURE
_S_FFF_TARGET = _S_LOGIC + LOGIC_STATE_COUNT
_S_FFF_PILOT, _S_FFF_TIME = _S_FFF_TARGET + 1, _S_FFF_TARGET + 2
_S_VALVES_WERE_OPEN, _S_FFF_STARTED, _S_START_ANGLE, _S_MULTIPLIER = 13, 14, 15, 16
_S_PREVIOUS_ANGLE, _S_ANGULAR_VELOCITY, _S_REST_SAMPLES, _S_HAS_MOVED = 17, 18, 19, 20
_S_FLOW_GAIN_WINDOW = 21  # flow_gain_estimation's window, WINDOW_SIZE values
_S_GAIN_RAISING = _S_FLOW_GAIN_WINDOW + WINDOW_SIZE  # g_raise
_S_GAIN_LOWERING = _S_GAIN_RAISING + 1  # g_lower
_S_TRAJECTORY_LAG = _S_GAIN_LOWERING + 1  # t - tau [s]: how far the trajectory's clock is behind time
_S_TRAJECTORY_RATE = _S_TRAJECTORY_LAG + 1  # r = d tau/dt [-] of the last sample
_S_COMPLIANCE = _S_TRAJECTORY_RATE + 1  # s: the oil's compliance against the assumed (flow_gain_estimation)
STATE_COUNT = 36
assert _S_COMPLIANCE + 1 == STATE_COUNT
assert _S_FFF_TIME + 1 == _S_VALVES_WERE_OPEN

# parameters
(
    _P_SAMPLE_TIME,
    _P_ANGLE_LOW,
    _P_ANGLE_HIGH,
    _P_PRESSURE_LOW,
    _P_PRESSURE_HIGH,
    _P_SPEED_LOW,
    _P_SPEED_HIGH,
    _P_AB,
    _P_AC,
    _P_OFFSET,
    _P_CYLINDER_MIN,
    _P_POSITION_GAIN,
    _P_POSITION_A,
    _P_POSITION_B,
    _P_POSITION_C,
    _P_POSITION_D,
    _P_HPPF_A,
    _P_HPPF_B,
    _P_HPPF_C,
    _P_HPPF_D,
    _P_PRESSURE_GAIN_FACTOR,
    _P_PRESSURE_A,
    _P_PRESSURE_B,
    _P_PRESSURE_C,
    _P_PRESSURE_D,
    _P_FFF_SCALE,
    _P_FFF_FLOW_GAIN,
    _P_FFF_VOLUME,
    _P_FFF_SPOOL_TIME_CONSTANT,
    _P_LEAKAGE_FACTOR,
    _P_VELOCITY_FACTOR,
    _P_SETTLING_SAMPLES,
    _P_PFF_GAIN,
    _P_HEAD_START,
    _P_SPEED_LIMIT,  # the motor speed reference's, the position PI's and the pressure controller's limit
    _P_OPEN_LOOP_SPEED,
    _P_OPEN_LOOP_SEGMENT,
    _P_INERTIA,  # the rigid boom: RigidBoomModel.friction_and_inertia(), six values
    _P_DEAD_VOLUME,  # RigidBoomModel.volumes(), three values
    _P_HOLD_WINDOW_START,
    _P_HOLD_WINDOW_END,
    _P_SWITCHING,  # mode_logic.switching_parameters(), SWITCHING_PARAMETER_COUNT values
) = (*range(37), 37, 43, 46, 47, 48)
# FlowGainEstimator's factor, largest change per sample and bounds
_P_GAIN_FACTOR = _P_SWITCHING + SWITCHING_PARAMETER_COUNT
_P_GAIN_CHANGE, _P_GAIN_LOW, _P_GAIN_HIGH = _P_GAIN_FACTOR + 1, _P_GAIN_FACTOR + 2, _P_GAIN_FACTOR + 3
# the trajectory rate (trajectories.trajectory_rate_target): the planned peak motor speed [rad/s] (the knot
# table's, load_trajectory), the headroom [rad/s] and the largest change of r per sample
_P_PLANNED_PEAK, _P_RATE_HEADROOM, _P_RATE_CHANGE = _P_GAIN_HIGH + 1, _P_GAIN_HIGH + 2, _P_GAIN_HIGH + 3
_P_COUNT = _P_RATE_CHANGE + 1

# flags
(
    _F_POSITION_KIND,  # position_controllers.PROPORTIONAL, PROPORTIONAL_INTEGRAL or LEAD
    _F_PRESSURE_KIND,  # 0 none, 1 P, 2 PI
    _F_SCHEDULED,
    _F_LEAKAGE_ESTIMATION,
    _F_PRESSURE_FEEDBACK,
    _F_PASSIVE_FEEDBACK,
    _F_VELOCITY_FEEDFORWARD,
    _F_LEAKAGE_COMPENSATION,
    _F_REFERENCE_PRESSURE_FEEDBACK,
    _F_COMPRESSIBILITY_FEEDFORWARD,
    _F_USES_REFERENCE_PRESSURE,
    _F_HOLD_FROM_TRAJECTORY,
    _F_REOPENING_FEEDFORWARD,  # ReopeningFeedforwardVariant
    _F_PFF_SQUARE_ROOT,
    _F_TRAJECTORY_KIND,  # 0 none, else the kind of trajectories.sample_knots
    _F_KNOTS,
    _F_STARTED,  # 1: the first sample's start (in Python) is done, or the state is past it
    _F_FLOW_GAIN_ESTIMATION,
    _F_TRAJECTORY_RATE,  # the trajectory's clock runs at the rate r (the flow gain estimate, no Table 9.1)
    _F_COUNT,
) = range(20)

_NO_TRAJECTORY = 0
_FLOW, _PRESSURE_FF = int(ReopeningFeedforwardVariant.FLOW), int(ReopeningFeedforwardVariant.PRESSURE)

# commands: the fields of Commands, in their order
COMMAND_FIELDS = tuple(Commands.__dataclass_fields__)
COMMAND_COUNT = len(COMMAND_FIELDS)
(
    _C_MOTOR_SPEED,
    _C_POCV_OPEN,
    _C_ANGLE_REFERENCE,
    _C_POSITION_REFERENCE,
    _C_MODE,
    _C_REASON,
    _C_PRESSURE_REFERENCE,
    _C_CLOSING_PRESSURE,
    _C_POSITION_FEEDBACK,
    _C_VFF,
    _C_PRESSURE_FEEDBACK,
    _C_PRESSURE_CONTROL,
    _C_FFF,
    _C_PFF,
    _C_HEAD_START,
    _C_OPEN_LOOP,
    _C_COMPRESSIBILITY,
    _C_LEAKAGE,
    _C_MULTIPLIER,
    _C_WARNING,
    _C_GAIN_RAISING,
    _C_GAIN_LOWERING,
) = range(22)
assert COMMAND_COUNT == 22

# io: the measurements, the commands, the mode changes (run_samples)
MEASUREMENT_COUNT = len(Measurements._fields)
MEASUREMENTS = slice(0, MEASUREMENT_COUNT)
COMMANDS = slice(MEASUREMENT_COUNT, MEASUREMENT_COUNT + COMMAND_COUNT)
CHANGES_START = MEASUREMENT_COUNT + COMMAND_COUNT

# The shared geometry formulas are plain float functions, compiled here (eq 4.39, 4.41).
_cylinder_length = njit(cache=True)(cylinder_length_from_angle)
_length_rate_per_angle = njit(cache=True)(length_rate_per_angle)


# ----------------------------------------------------------------------------------------------------------
@njit(cache=True)
def reference_pressure(parameters, trajectory_kind, trajectory, knots, time, rod_side_pressure):
    """p_A,ref [Pa] of the rigid boom along the reference at ``time`` [s] (reference_pressure.py)."""
    angle, velocity, acceleration = sample_knots(trajectory_kind, trajectory, knots, time)
    lever_arm = _length_rate_per_angle(angle, parameters[_P_AB], parameters[_P_AC], parameters[_P_OFFSET])
    return _chamber_pressure(parameters, angle, velocity, acceleration, lever_arm, rod_side_pressure)


@njit(cache=True)
def _rate_reference_pressure(parameters, kind, trajectory, knots, trajectory_time, rate, rate_change, p_b):
    """p_A,ref [Pa] of the rigid boom at the coming sample of a trajectory whose clock runs at ``rate`` (its
    change ``rate_change`` [1/s] held): at tau + r T, velocity r theta', acceleration r^2 theta'' + r_dot
    theta'."""
    tau = trajectory_time + rate * parameters[_P_SAMPLE_TIME]
    angle, velocity, acceleration = sample_knots(kind, trajectory, knots, tau)
    acceleration = rate * rate * acceleration + rate_change * velocity
    velocity = rate * velocity
    lever_arm = _length_rate_per_angle(angle, parameters[_P_AB], parameters[_P_AC], parameters[_P_OFFSET])
    return _chamber_pressure(parameters, angle, velocity, acceleration, lever_arm, p_b)


@njit(cache=True)
def _advance_rate(state, parameters, angle, velocity, acceleration):
    """The trajectory rate r of this sample (trajectories.py) and the reference it gives: (theta(tau),
    r theta'(tau), r^2 theta''(tau) + r_dot theta'(tau), r, r_dot); the clock's lag grows by (1 - r) T.

    r aims at the rate whose planned peak motor speed the pump of the move's direction (its estimated flow
    gain) delivers within the speed limit less the headroom, and at 1 where the trajectory rests."""
    sample_time = parameters[_P_SAMPLE_TIME]
    target = 1.0
    if velocity != 0.0:
        lever_arm = _length_rate_per_angle(angle, parameters[_P_AB], parameters[_P_AC], parameters[_P_OFFSET])
        flow_gain = gain_of_direction(lever_arm * velocity, state[_S_GAIN_RAISING], state[_S_GAIN_LOWERING])
        target = trajectory_rate_target(
            flow_gain, parameters[_P_PLANNED_PEAK], parameters[_P_SPEED_LIMIT], parameters[_P_RATE_HEADROOM]
        )
    previous = state[_S_TRAJECTORY_RATE]
    rate = next_trajectory_rate(previous, target, parameters[_P_RATE_CHANGE])
    rate_change = (rate - previous) / sample_time
    state[_S_TRAJECTORY_RATE] = rate
    state[_S_TRAJECTORY_LAG] += (1.0 - rate) * sample_time
    return angle, rate * velocity, rate * rate * acceleration + rate_change * velocity, rate, rate_change


@njit(cache=True)
def _chamber_pressure(parameters, angle, velocity, acceleration, lever_arm, rod_side_pressure):
    """p_A,ref [Pa] of the rigid boom of ``parameters`` at this reference point (eq 4.28, 4.29)."""
    return rigid_boom_chamber_pressure(
        parameters[_P_INERTIA],
        parameters[_P_INERTIA + 1],  # G
        parameters[_P_INERTIA + 2],  # B_omega
        parameters[_P_INERTIA + 3],  # tau_cou,P
        parameters[_P_INERTIA + 4],  # tau_cou,N
        parameters[_P_INERTIA + 5],  # the friction's velocity band
        angle,
        velocity,
        acceleration,
        lever_arm,
        rod_side_pressure,
    )


@njit(cache=True)
def _position_control(
    state, parameters, flags, commands, m, angle_error, velocity_reference, with_vff, hppf_input, flow_gain
):
    """The position modes' speed: VFF (eq 7.2), HPPF (eq 7.6, 7.11), passive feedback (appendix H), C(e);
    ``flow_gain`` the pump's estimated flow gain for the VFF's direction (1: the model's)."""
    if with_vff and flags[_F_VELOCITY_FEEDFORWARD]:
        multiplier = state[_S_MULTIPLIER] if flags[_F_LEAKAGE_ESTIMATION] else 1.0
        commands[_C_VFF] = velocity_feedforward(
            velocity_reference, m[3], m[2], m[4], flags[_F_LEAKAGE_COMPENSATION] != 0, multiplier, flow_gain
        )
    if flags[_F_PRESSURE_FEEDBACK]:
        damping, state[_S_HPPF] = first_order_step(
            parameters[_P_HPPF_A],
            parameters[_P_HPPF_B],
            parameters[_P_HPPF_C],
            parameters[_P_HPPF_D],
            state[_S_HPPF],
            hppf_input,
        )
        commands[_C_PRESSURE_FEEDBACK] = -damping  # p_D is subtracted (eq 7.11)
    if flags[_F_PASSIVE_FEEDBACK]:
        commands[_C_PRESSURE_FEEDBACK] += passive_pressure_feedback(m[1], PASSIVE_FEEDBACK_GAIN)
    others = (
        commands[_C_VFF]
        + commands[_C_COMPRESSIBILITY]
        + commands[_C_PRESSURE_FEEDBACK]
        + commands[_C_FFF]
        + commands[_C_PFF]
        + commands[_C_LEAKAGE]
    )
    commands[_C_POSITION_FEEDBACK], state[_S_POSITION] = position_control(
        flags[_F_POSITION_KIND],
        parameters[_P_POSITION_GAIN],
        parameters[_P_POSITION_A],
        parameters[_P_POSITION_B],
        parameters[_P_POSITION_C],
        parameters[_P_POSITION_D],
        parameters[_P_SPEED_LIMIT],
        state[_S_POSITION],
        angle_error,
        others,
    )


@njit(cache=True)
def _learn_flow_gain(state, parameters, flags, m, angle, balance_holds):
    """The flow gain's window after this sample, and g_raise or g_lower learnt from its reading while the boom
    moves in it (``balance_holds``: position modes, POCVs open now and before)."""
    multiplier = state[_S_MULTIPLIER] if flags[_F_LEAKAGE_ESTIMATION] else 1.0
    delivered_speed = m[5] - multiplier * nominal_leakage_speed(m[3], m[2], m[4])
    position = (
        _cylinder_length(angle, parameters[_P_AB], parameters[_P_AC], parameters[_P_OFFSET])
        - parameters[_P_CYLINDER_MIN]
    )
    window = state[_S_FLOW_GAIN_WINDOW : _S_FLOW_GAIN_WINDOW + WINDOW_SIZE]
    if not next_window(window, balance_holds, delivered_speed, position, m[1], m[3]):
        return
    compression = window_compression_angle(
        window,
        parameters[_P_DEAD_VOLUME],
        parameters[_P_DEAD_VOLUME + 1],
        parameters[_P_DEAD_VOLUME + 2],
        position,
        m[1],
        m[3],
    )
    travel = position - window[WINDOW_START_POSITION]
    measured = window_reading(window, travel, compression, delivered_speed, parameters[_P_SAMPLE_TIME])
    if not abs(delivered_speed) >= MINIMUM_DELIVERED_SPEED:
        return  # at rest the window's sum gathers only the leakage estimate's error
    index = _S_GAIN_RAISING if window[WINDOW_DIRECTION] > 0.0 else _S_GAIN_LOWERING
    state[index] = learned_flow_gain(
        parameters[_P_GAIN_FACTOR],
        parameters[_P_GAIN_CHANGE],
        parameters[_P_GAIN_LOW],
        parameters[_P_GAIN_HIGH],
        state[index],
        measured,
    )
    state[_S_COMPLIANCE] = learned_flow_gain(
        parameters[_P_GAIN_FACTOR],
        parameters[_P_GAIN_CHANGE],
        COMPLIANCE_BOUNDS[0],
        COMPLIANCE_BOUNDS[1],
        state[_S_COMPLIANCE],
        window_compliance(window),
    )


@njit(cache=True)
def _sensor_fault(parameters, m):
    """Index into mode_logic.SENSOR_NAMES of the first measurement outside its physical range (-1: none)."""
    if not parameters[_P_ANGLE_LOW] <= m[0] <= parameters[_P_ANGLE_HIGH]:  # also catches NaN
        return 0
    low = parameters[_P_PRESSURE_LOW]
    high = parameters[_P_PRESSURE_HIGH]
    for index in range(1, 5):
        if not low <= m[index] <= high:
            return index
    if not parameters[_P_SPEED_LOW] <= m[5] <= parameters[_P_SPEED_HIGH]:
        return 5
    return -1


@njit(cache=True)
def _sample(state, parameters, flags, trajectory, m, commands):
    """One sample of the supervisor after its first (measurements ``m``; the commands into ``commands``)."""
    sample_time = parameters[_P_SAMPLE_TIME]
    time = state[_S_SAMPLE] * sample_time
    for i in range(COMMAND_COUNT):
        commands[i] = 0.0
    angle = m[0]
    p_a = m[1]
    p_b = m[2]
    p_pa = m[3]
    p_acc = m[4]
    motor_speed = m[5]
    fault = _sensor_fault(parameters, m)

    # Reference (section 7.1) at the trajectory's clock, and its cylinder-position form (eq 4.39, 4.41).
    trajectory_kind = flags[_F_TRAJECTORY_KIND]
    trajectory_time, rate, rate_change = time, 1.0, 0.0
    if trajectory_kind == _NO_TRAJECTORY:
        angle_reference, velocity_reference, acceleration_reference = angle, 0.0, 0.0
        hold_requested = False
    else:
        if flags[_F_TRAJECTORY_RATE]:
            trajectory_time = time - state[_S_TRAJECTORY_LAG]
        angle_reference, velocity_reference, acceleration_reference = sample_knots(
            trajectory_kind, trajectory, flags[_F_KNOTS], trajectory_time
        )
        if flags[_F_TRAJECTORY_RATE]:
            angle_reference, velocity_reference, acceleration_reference, rate, rate_change = _advance_rate(
                state, parameters, angle_reference, velocity_reference, acceleration_reference
            )
        hold_requested = (
            flags[_F_HOLD_FROM_TRAJECTORY] != 0
            and trajectory_kind == ACCELERATION_RAMPS  # the benchmark's hold window
            and parameters[_P_HOLD_WINDOW_START] <= trajectory_time < parameters[_P_HOLD_WINDOW_END]
        )
    ab = parameters[_P_AB]
    ac = parameters[_P_AC]
    offset = parameters[_P_OFFSET]
    commands[_C_ANGLE_REFERENCE] = angle_reference
    commands[_C_POSITION_REFERENCE] = (
        _cylinder_length(angle_reference, ab, ac, offset) - parameters[_P_CYLINDER_MIN]
    )
    lever_arm_reference = _length_rate_per_angle(angle_reference, ab, ac, offset)  # dx/dtheta1 (eq 4.41)
    cylinder_velocity_reference = lever_arm_reference * velocity_reference
    angle_error = angle_reference - angle
    active_holding = m[6] != 0.0 and not hold_requested
    angular_velocity = angular_velocity_step(
        parameters[_P_VELOCITY_FACTOR],
        sample_time,
        state[_S_PREVIOUS_ANGLE],
        state[_S_ANGULAR_VELOCITY],
        angle,
    )
    state[_S_PREVIOUS_ANGLE] = angle
    state[_S_ANGULAR_VELOCITY] = angular_velocity
    at_rest = abs(angular_velocity) < REST_ANGULAR_VELOCITY
    if velocity_reference == 0.0:
        state[_S_REST_SAMPLES] += 1.0
    else:
        state[_S_REST_SAMPLES] = 0.0
        state[_S_HAS_MOVED] = 1.0

    # The active controller (Tables 9.1, 9.2, 11.1).
    reference_at_rest = velocity_reference == 0.0
    mode = mode_update(
        state,
        _S_LOGIC,
        parameters,
        _P_SWITCHING,
        time,
        active_holding,
        angle_error,
        p_a,
        p_pa,
        fault,
        at_rest,
        reference_at_rest,
    )
    valves_open = pocvs_open(state, _S_LOGIC, parameters, _P_SWITCHING, time)

    # The leakage estimate learns while the boom rests with the POCVs open (leakage_estimation.py).
    if (
        flags[_F_LEAKAGE_ESTIMATION]
        and (mode == _POSITION or mode == _AFTER_HOLD)
        and state[_S_VALVES_WERE_OPEN] != 0.0  # not in the sample the POCVs reopen (the clock restarts there)
        and state[_S_REST_SAMPLES] > 0.0
        and (
            state[_S_HAS_MOVED] == 0.0  # before the first move the boom rests as it started
            or (
                state[_S_REST_SAMPLES] >= parameters[_P_SETTLING_SAMPLES]
                and abs(angular_velocity) < STATIC_ANGULAR_VELOCITY
            )
        )
    ):
        piston_velocity = _length_rate_per_angle(angle, ab, ac, offset) * angular_velocity  # eq 4.41
        state[_S_MULTIPLIER] = learned_multiplier(
            parameters[_P_LEAKAGE_FACTOR],
            state[_S_MULTIPLIER],
            motor_speed,
            piston_velocity,
            p_pa,
            p_b,
            p_acc,
        )

    # Options beyond the thesis (reference_pressure.py): p_A,ref of a rigid boom along the reference.
    hppf_input = p_a
    if flags[_F_USES_REFERENCE_PRESSURE] and (mode == _POSITION or mode == _AFTER_HOLD or mode == _REOPENING):
        pressure_reference = _chamber_pressure(
            parameters, angle_reference, velocity_reference, acceleration_reference, lever_arm_reference, p_b
        )
        commands[_C_PRESSURE_REFERENCE] = pressure_reference
        if flags[_F_REFERENCE_PRESSURE_FEEDBACK]:
            hppf_input = p_a - pressure_reference
        if flags[_F_COMPRESSIBILITY_FEEDFORWARD] and mode != _REOPENING:
            if flags[_F_TRAJECTORY_RATE]:
                coming = _rate_reference_pressure(
                    parameters,
                    trajectory_kind,
                    trajectory,
                    flags[_F_KNOTS],
                    trajectory_time,
                    rate,
                    rate_change,
                    p_b,
                )
            else:
                coming = reference_pressure(
                    parameters, trajectory_kind, trajectory, flags[_F_KNOTS], time + sample_time, p_b
                )
            rate = (coming - pressure_reference) / sample_time  # mean rate over the coming sample
            commands[_C_COMPRESSIBILITY] = compressibility_speed(
                parameters[_P_DEAD_VOLUME],
                parameters[_P_DEAD_VOLUME + 1],  # V_PA
                parameters[_P_DEAD_VOLUME + 2],  # the air fraction
                commands[_C_POSITION_REFERENCE],
                pressure_reference,
                rate,
            )
    # The feed-forwards' flows become motor speeds with the estimated flow gain of their direction.
    flow_gain = 1.0
    if flags[_F_FLOW_GAIN_ESTIMATION]:
        piston_speed = (
            cylinder_velocity_reference * PISTON_AREA / (DISPLACEMENT_PER_RADIAN * VOLUMETRIC_EFFICIENCY)
        )
        compressibility = state[_S_COMPLIANCE] * commands[_C_COMPRESSIBILITY]
        flow_gain = gain_of_direction(
            piston_speed + compressibility, state[_S_GAIN_RAISING], state[_S_GAIN_LOWERING]
        )
        commands[_C_COMPRESSIBILITY] = compressibility / flow_gain
    valves_were_open = state[_S_VALVES_WERE_OPEN] != 0.0
    if valves_open and not valves_were_open:
        # The HPPF restarts without a kick; the pressures settle after a reopening as after a move.
        state[_S_HPPF] = first_order_rest_state(parameters[_P_HPPF_A], parameters[_P_HPPF_B], hppf_input)
        state[_S_REST_SAMPLES] = 0.0
    state[_S_VALVES_WERE_OPEN] = 1.0 if valves_open else 0.0

    # The speed reference of the mode (Table 11.1).
    if mode == _POSITION or mode == _AFTER_HOLD:
        _position_control(
            state,
            parameters,
            flags,
            commands,
            m,
            angle_error,
            cylinder_velocity_reference,
            True,
            hppf_input,
            flow_gain,
        )
    elif mode == _PRESSURE:
        commands[_C_PRESSURE_REFERENCE] = p_a  # Table 11.1: the reference is p_A
        kind = flags[_F_PRESSURE_KIND]
        if kind != 0:
            if state[_S_MODE_START] == time:
                state[_S_PRESSURE] = 0.0  # each pressure build-up starts with an empty integrator
            commands[_C_PRESSURE_CONTROL], state[_S_PRESSURE] = pressure_control(
                flags[_F_SCHEDULED] != 0,
                kind == 2,
                parameters[_P_PRESSURE_GAIN_FACTOR],
                parameters[_P_PRESSURE_A],
                parameters[_P_PRESSURE_B],
                parameters[_P_PRESSURE_C],
                parameters[_P_PRESSURE_D],
                parameters[_P_SPEED_LIMIT],
                state[_S_PRESSURE],
                p_a - p_pa,
                effective_bulk_modulus(p_pa),  # beta_PA (eq 4.26)
            )
        if flags[_F_LEAKAGE_ESTIMATION]:  # the leak at the pressure to reach; p_PB sits at p_acc
            commands[_C_LEAKAGE] = state[_S_MULTIPLIER] * nominal_leakage_speed(p_a, p_acc, p_acc)
    elif mode == _REOPENING:
        closing = state[_S_CLOSING]
        commands[_C_PRESSURE_REFERENCE] = closing
        if not valves_open:
            # chapter 13: the motor starts before the POCVs open
            commands[_C_HEAD_START] = parameters[_P_HEAD_START]
            state[_S_FFF_STARTED] = 0.0
        else:
            feedforward = flags[_F_REOPENING_FEEDFORWARD]
            if feedforward == _FLOW:
                if state[_S_FFF_STARTED] == 0.0:
                    state[_S_FFF_TARGET] = closing
                    state[_S_FFF_PILOT] = flow_feedforward_start(closing, p_acc)
                    state[_S_FFF_TIME] = 0.0
                    state[_S_FFF_STARTED] = 1.0
                commands[_C_FFF], state[_S_FFF_PILOT] = flow_feedforward(
                    parameters[_P_FFF_SCALE],
                    parameters[_P_FFF_FLOW_GAIN],
                    parameters[_P_FFF_VOLUME],
                    parameters[_P_FFF_SPOOL_TIME_CONSTANT],
                    parameters[_P_DEAD_VOLUME + 2],  # the assumed air fraction, the pilot's oil
                    state[_S_FFF_TARGET],
                    state[_S_FFF_PILOT],
                    state[_S_FFF_TIME],
                    sample_time,
                )
                state[_S_FFF_TIME] += sample_time
                if flags[_F_FLOW_GAIN_ESTIMATION]:  # the pilot holds the chambers' oil (s); the pump raises
                    commands[_C_FFF] = state[_S_COMPLIANCE] * commands[_C_FFF] / state[_S_GAIN_RAISING]
            elif feedforward == _PRESSURE_FF:
                commands[_C_PFF] = pressure_feedforward(
                    closing, p_a, parameters[_P_PFF_GAIN], flags[_F_PFF_SQUARE_ROOT] != 0
                )
            if flags[_F_LEAKAGE_ESTIMATION]:  # no VFF in interval 4, but the pump still leaks
                commands[_C_LEAKAGE] = state[_S_MULTIPLIER] * nominal_leakage_speed(p_pa, p_b, p_acc)
            # Table 11.1, interval 4: position control and HPPF on, VFF off.
            _position_control(state, parameters, flags, commands, m, angle_error, 0.0, False, hppf_input, 1.0)
    elif mode == _OPEN_LOOP:
        commands[_C_OPEN_LOOP] = open_loop_speed(
            time, parameters[_P_OPEN_LOOP_SPEED], parameters[_P_OPEN_LOOP_SEGMENT]
        )
    # HOLDING and SAFE: every contribution stays 0.

    total = (
        commands[_C_POSITION_FEEDBACK]
        + commands[_C_VFF]
        + commands[_C_PRESSURE_FEEDBACK]
        + commands[_C_PRESSURE_CONTROL]
        + commands[_C_FFF]
        + commands[_C_PFF]
        + commands[_C_HEAD_START]
        + commands[_C_OPEN_LOOP]
        + commands[_C_COMPRESSIBILITY]
        + commands[_C_LEAKAGE]
    )
    limit = parameters[_P_SPEED_LIMIT]
    commands[_C_MOTOR_SPEED] = limit if total > limit else (-limit if total < -limit else total)
    if flags[_F_FLOW_GAIN_ESTIMATION]:
        moving_freely = (mode == _POSITION or mode == _AFTER_HOLD) and valves_open and valves_were_open
        _learn_flow_gain(state, parameters, flags, m, angle, moving_freely)
    commands[_C_POCV_OPEN] = 1.0 if valves_open else 0.0
    commands[_C_MODE] = mode
    commands[_C_REASON] = state[_S_LOGIC + _LOGIC_REASON]
    commands[_C_CLOSING_PRESSURE] = state[_S_CLOSING]
    commands[_C_MULTIPLIER] = state[_S_MULTIPLIER]
    commands[_C_WARNING] = state[_S_LOGIC + _LOGIC_WARNINGS]
    commands[_C_GAIN_RAISING] = state[_S_GAIN_RAISING]
    commands[_C_GAIN_LOWERING] = state[_S_GAIN_LOWERING]
    state[_S_SAMPLE] += 1.0
    return mode


@njit(cache=True)
def run_samples(state, parameters, flags, trajectory, io, samples, previous_mode):
    """Run ``samples`` samples with the measurements held; return the number of mode changes.

    ``io`` holds the measurements (:data:`MEASUREMENTS`: the fields of Measurements, AHI as 0 or 1), then the
    commands (:data:`COMMANDS`: the fields of Commands) the last sample gave, then one row of four for
    each mode change (sample index, mode before, mode after, reason), the mode before the first sample being
    ``previous_mode``; it has room for ``samples`` rows. Returns -1 and runs nothing if the first sample is
    due: its start is Python's (``Supervisor.run``).
    """
    if samples > 0 and flags[_F_STARTED] == 0:
        return -1
    measurements = io[MEASUREMENTS]
    commands = io[COMMANDS]
    count = 0
    for sample in range(samples):
        mode = _sample(state, parameters, flags, trajectory, measurements, commands)
        if mode != previous_mode:
            row = CHANGES_START + 4 * count
            io[row] = sample
            io[row + 1] = previous_mode
            io[row + 2] = mode
            io[row + 3] = commands[_C_REASON]
            count += 1
            previous_mode = mode
    return count


@njit(cache=True)
def start_samples(state, parameters, flags, trajectory, io):
    """The first sample's start, once the trajectory starts where the boom is: the HPPF at rest on the
    first p_A (on p_A - p_A,ref with the reference-pressure feedback), so that it starts without a kick."""
    m = io[MEASUREMENTS]
    if math.isfinite(m[1]):
        start = m[1]
        if flags[_F_USES_REFERENCE_PRESSURE] and flags[_F_REFERENCE_PRESSURE_FEEDBACK]:
            start -= reference_pressure(
                parameters, flags[_F_TRAJECTORY_KIND], trajectory, flags[_F_KNOTS], 0.0, m[2]
            )
        state[_S_HPPF] = first_order_rest_state(parameters[_P_HPPF_A], parameters[_P_HPPF_B], start)
    flags[_F_STARTED] = 1


# ----------------------------------------------------------------------------------------------------------
SAMPLE_COUNT_INDEX = _S_SAMPLE
"""Where the state vector holds the number of samples run."""

START_ANGLE_INDEX = _S_START_ANGLE
"""Where the state vector holds the benchmark's start angle [rad] (NaN without a benchmark)."""


def restore_state(state: np.ndarray, flags: np.ndarray, values: np.ndarray) -> None:
    """Load a saved state vector of the right length; the first sample's start is due if it is the start's."""
    state[:] = values
    flags[_F_STARTED] = state[_S_SAMPLE] != 0.0


def commands_of(values: np.ndarray) -> Commands:
    """The :class:`Commands` of a command vector (the kernel's order and types)."""
    fields = values.tolist()
    fields[_C_POCV_OPEN] = fields[_C_POCV_OPEN] != 0.0
    for index in (_C_MODE, _C_REASON, _C_WARNING):
        fields[index] = int(fields[index])
    return Commands(*fields)


def switching_settings(settings: ControllerSettings) -> SwitchingSettings:
    """The mode logic's settings from the controller's."""
    return SwitchingSettings(
        time_based=settings.time_based_switching,
        reopening_feedforward=settings.reopening_feedforward != ReopeningFeedforwardVariant.NONE,
        pressure_control=settings.pressure_controller != PressureControllerVariant.NONE,
        t1=settings.t1,
        t2=settings.t2,
        t3=settings.t3,
        opening_delay=settings.opening_delay,
        reopening_min_duration=settings.reopening_min_duration,
        reopening_max_duration=settings.reopening_max_duration,
        open_loop=settings.trajectory == TrajectoryVariant.OPEN_LOOP_STEPS,
        hold_entry_timeout=settings.hold_entry_timeout,
        pressure_build_up_timeout=settings.pressure_build_up_timeout,
    )


def kernel_parameters(settings: ControllerSettings, sample_time: float, geometry: BoomGeometry) -> np.ndarray:
    """The parameter vector of checked ``settings``: each concept's coefficients as its class computes them
    (the discretised controllers and filters, the estimate's and the filter's factors, ...)."""
    method = DISCRETISATION_METHODS[settings.discretisation]
    values = np.zeros(_P_COUNT)
    values[_P_SAMPLE_TIME] = sample_time
    values[_P_ANGLE_LOW], values[_P_ANGLE_HIGH] = settings.boom_angle_range
    values[_P_PRESSURE_LOW], values[_P_PRESSURE_HIGH] = settings.pressure_range
    values[_P_SPEED_LOW], values[_P_SPEED_HIGH] = settings.motor_speed_range
    values[_P_AB], values[_P_AC], values[_P_OFFSET] = geometry.triangle
    values[_P_CYLINDER_MIN] = geometry.cylinder_min_length
    design = POSITION_CONTROLLER_DESIGNS[settings.position_controller]
    position = PositionController(design, method, sample_time)
    values[_P_POSITION_GAIN] = position.proportional_gain
    if position.section is not None:
        section = position.section
        values[_P_POSITION_A : _P_POSITION_D + 1] = section.a, section.b, section.c, section.d
    hppf = HighPassPressureFeedback(
        settings.pressure_feedback_gain, settings.pressure_feedback_corner, method, sample_time
    ).section
    values[_P_HPPF_A : _P_HPPF_D + 1] = hppf.a, hppf.b, hppf.c, hppf.d
    pressure_design = PRESSURE_CONTROLLER_DESIGNS[settings.pressure_controller]
    if pressure_design is not None:
        pressure = PressureController(pressure_design, settings.pressure_gain_reduction, method, sample_time)
        values[_P_PRESSURE_GAIN_FACTOR] = pressure.gain_factor
        if pressure.section is not None:
            section = pressure.section
            values[_P_PRESSURE_A : _P_PRESSURE_D + 1] = section.a, section.b, section.c, section.d
    flow = ReopeningFlowFeedForward(
        settings.flow_feedforward_scale,
        settings.pilot_valve_flow_gain,
        settings.pilot_volume,
        settings.pilot_spool_time_constant,
    )
    values[_P_FFF_SCALE : _P_FFF_SPOOL_TIME_CONSTANT + 1] = (
        flow.scale,
        flow.flow_gain,
        flow.volume,
        flow.spool_time_constant,
    )
    values[_P_LEAKAGE_FACTOR] = LeakageEstimator(sample_time, settings.leakage_estimate_time_constant).factor
    values[_P_VELOCITY_FACTOR] = AngularVelocityFilter(sample_time).factor
    values[_P_SETTLING_SAMPLES] = round(REST_SETTLING_TIME / sample_time)
    values[_P_PFF_GAIN] = settings.pressure_feedforward_gain
    values[_P_HEAD_START] = settings.head_start_speed
    values[_P_SPEED_LIMIT] = settings.speed_limit
    values[_P_OPEN_LOOP_SPEED] = settings.open_loop_step_speed
    values[_P_OPEN_LOOP_SEGMENT] = settings.open_loop_segment_duration
    values[_P_INERTIA : _P_INERTIA + 6] = settings.rigid_boom.friction_and_inertia()
    values[_P_DEAD_VOLUME : _P_DEAD_VOLUME + 3] = settings.rigid_boom.volumes()
    values[_P_SWITCHING : _P_SWITCHING + SWITCHING_PARAMETER_COUNT] = switching_parameters(
        switching_settings(settings)
    )
    flow_gain = FlowGainEstimator(
        sample_time,
        settings.flow_gain_time_constant,
        settings.flow_gain_rate_limit,
        (settings.flow_gain_min, settings.flow_gain_max),
    )
    values[_P_GAIN_FACTOR : _P_GAIN_HIGH + 1] = (
        flow_gain.factor,
        flow_gain.largest_change,
        flow_gain.lowest,
        flow_gain.highest,
    )
    values[_P_RATE_HEADROOM] = settings.trajectory_rate_headroom
    values[_P_RATE_CHANGE] = settings.trajectory_rate_change_limit * sample_time
    return values


def kernel_flags(settings: ControllerSettings, uses_reference_pressure: bool) -> np.ndarray:
    """The flag vector of checked ``settings`` (the trajectory's entries are :func:`load_trajectory`'s)."""
    values = np.zeros(_F_COUNT, dtype=np.int64)
    values[_F_POSITION_KIND] = POSITION_CONTROLLER_DESIGNS[settings.position_controller].kind
    pressure = PRESSURE_CONTROLLER_DESIGNS[settings.pressure_controller]
    values[_F_PRESSURE_KIND] = 0 if pressure is None else (2 if pressure.integral else 1)
    values[_F_SCHEDULED] = pressure is not None and pressure.scheduled
    values[_F_LEAKAGE_ESTIMATION] = settings.leakage_estimation
    values[_F_PRESSURE_FEEDBACK] = settings.pressure_feedback
    values[_F_PASSIVE_FEEDBACK] = settings.passive_pressure_feedback
    values[_F_VELOCITY_FEEDFORWARD] = settings.velocity_feedforward
    values[_F_LEAKAGE_COMPENSATION] = settings.leakage_compensation
    values[_F_REFERENCE_PRESSURE_FEEDBACK] = settings.reference_pressure_feedback
    values[_F_COMPRESSIBILITY_FEEDFORWARD] = settings.compressibility_feedforward
    values[_F_USES_REFERENCE_PRESSURE] = uses_reference_pressure
    values[_F_HOLD_FROM_TRAJECTORY] = settings.hold_request_from_trajectory
    values[_F_REOPENING_FEEDFORWARD] = settings.reopening_feedforward
    values[_F_PFF_SQUARE_ROOT] = settings.pressure_feedforward_square_root
    values[_F_FLOW_GAIN_ESTIMATION] = settings.flow_gain_estimation
    values[_F_TRAJECTORY_RATE] = settings.flow_gain_estimation and not settings.time_based_switching
    return values


def load_trajectory(parameters: np.ndarray, flags: np.ndarray, trajectory) -> np.ndarray:
    """The knot table of ``trajectory`` (None: the reference is the measured angle); its kind, length, hold
    window and planned peak motor speed written into ``flags`` and ``parameters``."""
    if trajectory is None:
        flags[_F_TRAJECTORY_KIND], table = _NO_TRAJECTORY, np.zeros((4, 1))
        flags[_F_TRAJECTORY_RATE] = 0
    else:
        flags[_F_TRAJECTORY_KIND], table = trajectory.knot_table()
        if trajectory.hold_window is not None:
            parameters[_P_HOLD_WINDOW_START], parameters[_P_HOLD_WINDOW_END] = trajectory.hold_window
        contiguous = np.ascontiguousarray(table, dtype=np.float64)
        parameters[_P_PLANNED_PEAK] = _planned_peak_motor_speed(
            parameters, flags[_F_TRAJECTORY_KIND], contiguous, table.shape[1]
        )
    flags[_F_KNOTS] = table.shape[1]
    return np.ascontiguousarray(table, dtype=np.float64)


PEAK_GRID_POINTS = 100_000
"""The most sample times at which :func:`_planned_peak_motor_speed` reads a trajectory."""


@njit(cache=True)
def _planned_peak_motor_speed(parameters, kind, table, knots):
    """[rad/s] the largest volumetric motor speed A_p |dx/dtheta1 theta1_dot| /(K_V eta_p) the trajectory
    plans, on a grid of at most PEAK_GRID_POINTS times over its knots (1 ms where that is finer) and at the
    knots themselves (for the benchmark: 1000 or 2800 rpm)."""
    start, end = table[0, 0], table[0, knots - 1]
    spacing = max(parameters[_P_SAMPLE_TIME], (end - start) / PEAK_GRID_POINTS)
    points = int((end - start) / spacing) + 1
    peak = 0.0
    for index in range(points + knots):
        time = start + index * spacing if index < points else table[0, index - points]
        angle, velocity, _ = sample_knots(kind, table, knots, time)
        lever_arm = _length_rate_per_angle(angle, parameters[_P_AB], parameters[_P_AC], parameters[_P_OFFSET])
        peak = max(peak, abs(lever_arm * velocity))
    return peak * PISTON_AREA / (DISPLACEMENT_PER_RADIAN * VOLUMETRIC_EFFICIENCY)


def initial_state(settings: ControllerSettings, start_angle: float) -> np.ndarray:
    """The state vector at the start; ``start_angle`` the benchmark's start (NaN: no benchmark)."""
    state = np.zeros(STATE_COUNT)
    state[_S_LOGIC : _S_LOGIC + LOGIC_STATE_COUNT] = initial_logic_state(switching_settings(settings))
    state[_S_VALVES_WERE_OPEN] = 1.0
    state[_S_START_ANGLE] = start_angle
    state[_S_MULTIPLIER] = 1.0
    state[_S_PREVIOUS_ANGLE] = math.nan
    state[_S_GAIN_RAISING] = 1.0
    state[_S_GAIN_LOWERING] = 1.0
    state[_S_TRAJECTORY_RATE] = 1.0
    state[_S_COMPLIANCE] = 1.0
    return state

"""The motor-hydraulics model as one object: state, inputs, one communication step, outputs.

:class:`HydraulicsModel` is what the FMU class and the tests use. One call of :meth:`HydraulicsModel.step`
plans the exact motor motion over the step (motor.py), integrates the circuit with SDIRK2 (integrator.py),
and computes the outputs, all inside one compiled kernel (:func:`advance_kernel`).

The model state is one float64 array (``STATE_SIZE`` values):

    0-6    the circuit states (circuit.py: p_A, p_B, p_PA, p_PB, p_acc, p_3/2, x_v)
    7-10   the energy integrals (energy.py)
    11-12  motor speed omega [rad/s] and acceleration alpha [rad/s^2]
    13-31  the energy audit's integrals (energy_audit.py; the last, the proportional valve's, stays 0 in the
           pump-controlled crane)
    32     the piston position [m] where the last step left it, x_k + xdot_k h (for the stored energy)
    33     the valve-controlled crane's supply pressure p_S [Pa] over the coming step (its load-sensing
           supply's state, load_sensing.py; ``supply_pressure`` with a constant-pressure supply)

plus, with an input delay, the history of the speed reference. Inputs are held over a communication step
(the speed reference and the POCV command), and the piston moves with its input velocity:
x(t) = x_k + xdot_k (t - t_k).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import circuit, energy, energy_audit, load_sensing
from .circuit import STATE_COUNT
from .energy import ENERGY_COUNT, powers
from .energy_audit import AUDIT_COUNT, position_jump_energy, stored_energies
from .integrator import STEP_OK, integrate_step, new_workspace
from .motor import MAXIMUM_SEGMENTS, SEGMENT_COLUMNS, motor_state_at, plan_motor_motion
from .parameters import (
    CYLINDER_STROKE,
    LINE_SUPPLY,
    LOAD_SENSING_SUPPLY,
    MOTOR_INPUT_DELAY,
    MOTOR_SPEED_LIMIT,
    PARAMETERS,
    PUMP_CONTROLLED,
    SUPPLY_MODE,
    SUPPLY_PRESSURE,
    VALVE_CONTROLLED,
    parameter_array,
)
from .proportional_valve import valve_operating_point
from .seal_friction import rod_force, seal_friction_force

__all__ = [
    "OUTPUT_NAMES",
    "SHARED_OUTPUT_NAMES",
    "STATE_SIZE",
    "VALVE_OUTPUT_NAMES",
    "HydraulicsInputError",
    "HydraulicsModel",
    "HydraulicsStepError",
    "ValveHydraulicsModel",
    "advance_kernel",
]

ENERGY_OFFSET = STATE_COUNT
MOTOR_SPEED = STATE_COUNT + ENERGY_COUNT
MOTOR_ACCELERATION = MOTOR_SPEED + 1
AUDIT_OFFSET = MOTOR_ACCELERATION + 1
PISTON_POSITION = AUDIT_OFFSET + AUDIT_COUNT
SUPPLY_PRESSURE_NOW = PISTON_POSITION + 1
STATE_SIZE = SUPPLY_PRESSURE_NOW + 1

POSITION_MARGIN = 0.005
"""[m] the piston position may leave [0, L_c] by this much (end-stop contact in the mechanics)."""
MAXIMUM_STEP_SIZE = 1.0
"""[s] longest communication step accepted (1000 nominal sub-steps)."""
VELOCITY_LIMIT = 5.0
"""[m/s] largest accepted piston speed (the pump's 3000 rpm give about 0.15 m/s)."""

SHARED_OUTPUT_NAMES = (
    "cylinder_force",
    "pressure_A",
    "pressure_B",
    "pressure_pump_A",
    "pressure_pump_B",
    "pressure_accumulator",
    "motor_speed",
    "motor_shaft_power",
    "hydraulic_power_A",
    "hydraulic_power_B",
    *energy.ENERGY_NAMES,
    "pressure_pilot",
    "spool_position",
    "motor_acceleration",
    "seal_friction_force",
    *energy_audit.AUDIT_NAMES,
    *energy_audit.STORED_ENERGY_NAMES,
)
"""The outputs both cranes have, first in their tables."""
OUTPUT_NAMES = SHARED_OUTPUT_NAMES
"""The pump-controlled crane's outputs."""
VALVE_OUTPUT_NAMES = (
    *SHARED_OUTPUT_NAMES,
    "proportional_valve_opening",
    "supply_flow",
    *energy_audit.VALVE_AUDIT_NAMES,
    "pressure_supply",
)
"""The valve-controlled crane's outputs: the shared ones, then the valve's and its supply's own."""
_AUDIT_OUTPUT = SHARED_OUTPUT_NAMES.index(energy_audit.AUDIT_NAMES[0])
_AUDIT_OUTPUT_COUNT = len(energy_audit.AUDIT_NAMES)
_OUTPUT_COUNT = len(SHARED_OUTPUT_NAMES)


class HydraulicsInputError(ValueError):
    """An input or initial value that the model refuses; the message names it and its allowed range."""


class HydraulicsStepError(RuntimeError):
    """A communication step the integrator could not complete."""


@njit(cache=True)
def write_outputs(state, parameters, velocity, outputs):
    """Fill ``outputs`` (in the order of OUTPUT_NAMES, VALVE_OUTPUT_NAMES in the valve-controlled crane) from
    the model state and the piston velocity [m/s] of the last step's input (the seals' friction)."""
    y = state[:STATE_COUNT]
    speed = state[MOTOR_SPEED]
    shaft, power_A, power_B = powers(y, speed, parameters)
    outputs[0] = rod_force(velocity, y[circuit.PRESSURE_A], y[circuit.PRESSURE_B], parameters)
    outputs[1] = y[circuit.PRESSURE_A]
    outputs[2] = y[circuit.PRESSURE_B]
    outputs[3] = y[circuit.PRESSURE_PUMP_A]
    outputs[4] = y[circuit.PRESSURE_PUMP_B]
    outputs[5] = y[circuit.PRESSURE_ACCUMULATOR]
    outputs[6] = speed
    outputs[7] = shaft
    outputs[8] = power_A
    outputs[9] = power_B
    for k in range(ENERGY_COUNT):
        outputs[10 + k] = state[ENERGY_OFFSET + k]
    outputs[14] = y[circuit.PRESSURE_PILOT]
    outputs[15] = y[circuit.SPOOL_POSITION]
    outputs[16] = state[MOTOR_ACCELERATION]
    outputs[17] = seal_friction_force(velocity, y[circuit.PRESSURE_A], y[circuit.PRESSURE_B], parameters)
    for k in range(_AUDIT_OUTPUT_COUNT):
        outputs[_AUDIT_OUTPUT + k] = state[AUDIT_OFFSET + k]
    oil, accumulator = stored_energies(y, state[PISTON_POSITION], parameters)
    outputs[_AUDIT_OUTPUT + _AUDIT_OUTPUT_COUNT] = oil
    outputs[_AUDIT_OUTPUT + _AUDIT_OUTPUT_COUNT + 1] = accumulator
    if parameters[LINE_SUPPLY] == VALVE_CONTROLLED:  # VALVE_OUTPUT_NAMES
        opening, _, supply_flow = valve_operating_point(
            y[circuit.PRESSURE_PUMP_A],
            y[circuit.PRESSURE_PUMP_B],
            y[circuit.PRESSURE_ACCUMULATOR],
            speed,
            parameters,
        )
        outputs[_OUTPUT_COUNT] = opening
        outputs[_OUTPUT_COUNT + 1] = supply_flow
        outputs[_OUTPUT_COUNT + 2] = state[AUDIT_OFFSET + energy_audit.PROPORTIONAL_VALVE_THROTTLING]
        outputs[_OUTPUT_COUNT + 3] = state[SUPPLY_PRESSURE_NOW]


@njit(cache=True)
def advance_kernel(
    state,
    parameters,
    segments,
    change_times,
    change_references,
    change_count,
    step_start,
    step_size,
    position,
    velocity,
    command,
    outputs,
    workspace,
    statistics,
):
    """One communication step of the whole model; returns 0, or 1 (integrator) or 2 (motor) on failure.

    On failure ``state`` is unchanged. With a load-sensing supply the step's kernels see the supply pressure
    of the state (a copy of the parameters holds it as ``supply_pressure``), which then follows its lag.
    """
    step_parameters = kernel_parameters(state, parameters)
    end = step_start + step_size
    count = plan_motor_motion(
        state[MOTOR_SPEED],
        state[MOTOR_ACCELERATION],
        step_start,
        end,
        change_times,
        change_references,
        change_count,
        parameters,
        segments,
    )
    if count < 0:
        return 2
    y = state[:STATE_COUNT]
    energies = state[ENERGY_OFFSET : ENERGY_OFFSET + ENERGY_COUNT]
    audit = state[AUDIT_OFFSET : AUDIT_OFFSET + AUDIT_COUNT]
    jump = position_jump_energy(y, state[PISTON_POSITION], position, parameters)
    status, substeps, iterations = integrate_step(
        y,
        energies,
        audit,
        step_start,
        step_size,
        segments,
        count,
        position,
        velocity,
        command,
        step_parameters,
        workspace,
    )
    statistics[0] = substeps
    statistics[1] = iterations
    if status != STEP_OK:
        return 1
    speed, acceleration = motor_state_at(segments, count, end, parameters)
    state[MOTOR_SPEED] = speed
    state[MOTOR_ACCELERATION] = acceleration
    audit[energy_audit.SWEPT_COMPRESSION] += jump
    state[PISTON_POSITION] = position + velocity * step_size
    if _has_load_sensing_supply(parameters):
        set_point = load_sensing.supply_set_point(y, speed, step_parameters, parameters[SUPPLY_PRESSURE])
        state[SUPPLY_PRESSURE_NOW] = load_sensing.lagged_supply_pressure(
            state[SUPPLY_PRESSURE_NOW], set_point, step_size, parameters
        )
        step_parameters[SUPPLY_PRESSURE] = state[SUPPLY_PRESSURE_NOW]
    write_outputs(state, step_parameters, velocity, outputs)
    return 0


@njit(cache=True)
def _has_load_sensing_supply(parameters) -> bool:
    return parameters[LINE_SUPPLY] == VALVE_CONTROLLED and parameters[SUPPLY_MODE] == LOAD_SENSING_SUPPLY


@njit(cache=True)
def kernel_parameters(state, parameters):
    """The parameters the circuit's kernels see over a step: ``parameters`` itself, or with a load-sensing
    supply a copy whose ``supply_pressure`` is the state's p_S."""
    if not _has_load_sensing_supply(parameters):
        return parameters
    step_parameters = parameters.copy()
    step_parameters[SUPPLY_PRESSURE] = state[SUPPLY_PRESSURE_NOW]
    return step_parameters


@njit(cache=True)
def settled_supply_pressure(state, parameters) -> float:
    """[Pa] p_S at the start: ``supply_pressure`` with a constant-pressure supply, the load-sensing supply's
    set point at the start state otherwise (the spool's opening taken at the cut-off pressure; at rest, with
    no demand, the standby p_T + dp_LS)."""
    cut_off = parameters[SUPPLY_PRESSURE]
    if not _has_load_sensing_supply(parameters):
        return cut_off
    return load_sensing.supply_set_point(state[:STATE_COUNT], state[MOTOR_SPEED], parameters, cut_off)


@dataclass
class InitialState:
    """Initial values: circuit pressures [Pa gauge], spool position [-], motor speed [rad/s], and the piston
    position [m] the stored energy is counted at."""

    pressure_A: float = 75.0e5
    pressure_B: float = 3.0e5
    pressure_pump_A: float = 75.0e5
    pressure_pump_B: float = 3.0e5
    pressure_accumulator: float = 3.0e5
    pressure_pilot: float = 75.0e5
    spool_position: float = 1.0
    motor_speed: float = 0.0
    motor_acceleration: float = 0.0
    cylinder_position: float = 0.25

    def as_array(self) -> np.ndarray:
        state = np.zeros(STATE_SIZE)
        state[:STATE_COUNT] = (
            self.pressure_A,
            self.pressure_B,
            self.pressure_pump_A,
            self.pressure_pump_B,
            self.pressure_accumulator,
            self.pressure_pilot,
            self.spool_position,
        )
        state[MOTOR_SPEED] = self.motor_speed
        state[MOTOR_ACCELERATION] = self.motor_acceleration
        state[PISTON_POSITION] = self.cylinder_position
        return state


class HydraulicsModel:
    """The motor-hydraulics model (thesis chapter 4, docs/hydraulics.md): parameters, state, inputs, a step.

    ``parameters``: overrides of the defaults in parameters.PARAMETERS, by name.
    ``initial``: initial values (InitialState or the array from equilibrium.equilibrium_state).
    The class attributes choose the crane: the pump drives the lines here, a proportional valve in
    :class:`ValveHydraulicsModel`.
    """

    line_supply: float = PUMP_CONTROLLED
    output_names: tuple[str, ...] = OUTPUT_NAMES

    def __init__(
        self,
        parameters: dict[str, float] | None = None,
        initial: InitialState | np.ndarray | None = None,
        start_time: float = 0.0,
    ) -> None:
        try:
            self.parameters = parameter_array({**(parameters or {}), "line_supply": self.line_supply})
        except ValueError as error:
            raise HydraulicsInputError(str(error)) from error
        state = initial.as_array() if isinstance(initial, InitialState) else initial
        # one block of memory holds the state, the outputs and the time (one copy saves an FMU state)
        self._output_count = len(self.output_names)
        self._memory = np.zeros(STATE_SIZE + self._output_count + 1)
        self.state = self._memory[:STATE_SIZE]
        state = InitialState().as_array() if state is None else np.asarray(state, dtype=np.float64)
        if state.shape != (STATE_SIZE,):
            raise HydraulicsInputError(f"the initial state must be {STATE_SIZE} finite numbers")
        self.state[:] = state
        self._check_initial_state()
        self.time = float(start_time)
        self.outputs = self._memory[STATE_SIZE : STATE_SIZE + self._output_count]
        self._segments = np.zeros((MAXIMUM_SEGMENTS, SEGMENT_COLUMNS))
        self._workspace = new_workspace()
        self.statistics = np.zeros(2)
        """Sub-steps and Newton iterations of the last step."""
        self._delay = float(self.parameters[MOTOR_INPUT_DELAY])
        # reference history for the input delay: (time the reference was given, value)
        self._history_times: list[float] = []
        self._history_values: list[float] = []
        self._history_before = float(self.state[MOTOR_SPEED])  # the reference assumed before the start
        ranges = self.input_ranges()
        self._speed_range = ranges["motor_speed_reference"]
        self._position_range = ranges["cylinder_position"]
        self._change_times = np.zeros(2)
        self._change_references = np.zeros(2)
        self.state[SUPPLY_PRESSURE_NOW] = settled_supply_pressure(self.state, self.parameters)
        write_outputs(self.state, kernel_parameters(self.state, self.parameters), 0.0, self.outputs)

    # ------------------------------------------------------------------------------------------------
    def _check_initial_state(self) -> None:
        if self.state.shape != (STATE_SIZE,) or not np.all(np.isfinite(self.state)):
            raise HydraulicsInputError(f"the initial state must be {STATE_SIZE} finite numbers")
        limit = self.parameters[MOTOR_SPEED_LIMIT]
        if abs(self.state[MOTOR_SPEED]) > limit:
            raise HydraulicsInputError(
                f"initial motor_speed = {float(self.state[MOTOR_SPEED])!r} rad/s is outside "
                f"[{-float(limit)!r}, {float(limit)!r}] rad/s"
            )
        names = circuit.STATE_NAMES
        for index in range(circuit.PRESSURE_COUNT):
            if not -1.0e5 <= self.state[index] <= 1.0e8:
                raise HydraulicsInputError(
                    f"initial {names[index]} = {float(self.state[index])!r} Pa is outside "
                    "[-100000.0, 100000000.0] Pa"
                )
        if not 0.0 <= self.state[circuit.SPOOL_POSITION] <= 1.0:
            raise HydraulicsInputError(
                f"initial spool_position = {self.state[circuit.SPOOL_POSITION]!r} is outside [0.0, 1.0]"
            )

    def input_ranges(self) -> dict[str, tuple[float, float]]:
        """Allowed range of each real input, in SI units."""
        limit = float(self.parameters[MOTOR_SPEED_LIMIT])
        stroke = float(self.parameters[CYLINDER_STROKE])
        return {
            "motor_speed_reference": (-limit, limit),
            "cylinder_position": (-POSITION_MARGIN, stroke + POSITION_MARGIN),
            "cylinder_velocity": (-VELOCITY_LIMIT, VELOCITY_LIMIT),
        }

    def check_inputs(
        self, motor_speed_reference: float, cylinder_position: float, cylinder_velocity: float
    ) -> None:
        """Raise HydraulicsInputError naming the first input that is not finite or out of its range."""
        low_speed, high_speed = self._speed_range
        low_position, high_position = self._position_range
        # a NaN fails every comparison, an infinity the range: both reach the message
        if (
            low_speed <= motor_speed_reference <= high_speed
            and low_position <= cylinder_position <= high_position
            and -VELOCITY_LIMIT <= cylinder_velocity <= VELOCITY_LIMIT
        ):
            return
        values = {
            "motor_speed_reference": motor_speed_reference,
            "cylinder_position": cylinder_position,
            "cylinder_velocity": cylinder_velocity,
        }
        units = {"motor_speed_reference": "rad/s", "cylinder_position": "m", "cylinder_velocity": "m/s"}
        for name, (low, high) in self.input_ranges().items():
            value = values[name]
            if not (math.isfinite(value) and low <= value <= high):
                raise HydraulicsInputError(
                    f"{name} = {value!r} is outside its allowed range [{low!r}, {high!r}] {units[name]}"
                )

    # ------------------------------------------------------------------------------------------------
    def _reference_changes(self, step_size: float, reference: float) -> int:
        """Fill the piecewise-constant (delayed) speed reference over the coming step; return its count."""
        if self._delay == 0.0:
            self._change_times[0] = self.time
            self._change_references[0] = reference
            return 1
        self._history_times.append(self.time)
        self._history_values.append(reference)
        delay = self._delay
        start, end = self.time, self.time + step_size
        # drop the entries superseded before the step starts
        while len(self._history_times) > 1 and self._history_times[1] + delay <= start:
            self._history_before = self._history_values[0]
            del self._history_times[0], self._history_values[0]
        times = [start]
        values = [self._history_before]
        for given, value in zip(self._history_times, self._history_values, strict=True):
            active = given + delay
            if active <= start:
                values[0] = value
            elif active < end:
                times.append(active)
                values.append(value)
        if len(times) > self._change_times.shape[0]:
            self._change_times = np.zeros(len(times))
            self._change_references = np.zeros(len(times))
        self._change_times[: len(times)] = times
        self._change_references[: len(times)] = values
        return len(times)

    def step(
        self,
        step_size: float,
        motor_speed_reference: float,
        pocv_open: bool,
        cylinder_position: float,
        cylinder_velocity: float,
    ) -> np.ndarray:
        """Advance by ``step_size`` [s] with the inputs held; return the outputs (in OUTPUT_NAMES order).

        Raises HydraulicsInputError for a bad input or step size and HydraulicsStepError if the integrator
        fails; the state is then unchanged.
        """
        if not 0.0 < step_size <= MAXIMUM_STEP_SIZE:
            raise HydraulicsInputError(
                f"step_size = {step_size!r} s is outside its allowed range (0.0, {MAXIMUM_STEP_SIZE!r}] s"
            )
        self.check_inputs(motor_speed_reference, cylinder_position, cylinder_velocity)
        saved_history = (list(self._history_times), list(self._history_values), self._history_before)
        changes = self._reference_changes(step_size, float(motor_speed_reference))
        status = advance_kernel(
            self.state,
            self.parameters,
            self._segments,
            self._change_times,
            self._change_references,
            changes,
            self.time,
            step_size,
            float(cylinder_position),
            float(cylinder_velocity),
            1.0 if pocv_open else 0.0,
            self.outputs,
            self._workspace,
            self.statistics,
        )
        if status != 0:
            self._history_times, self._history_values, self._history_before = saved_history
            what = (
                "the Newton iteration did not converge"
                if status == 1
                else "the motor motion table overflowed"
            )
            raise HydraulicsStepError(
                f"the hydraulics step from t = {self.time!r} s of {step_size!r} s failed: {what} "
                "(even with 1/1024 of the nominal sub-step)"
            )
        self.time += step_size
        return self.outputs

    def output(self, name: str) -> float:
        """The current value of an output, by name (OUTPUT_NAMES)."""
        return float(self.outputs[self.output_names.index(name)])

    # ------------------------------------------------------------------------------------------------
    def state_arrays(self) -> dict[str, np.ndarray]:
        """Copies of everything that defines the model's future (for FMU get/set state).

        One array: the state, the outputs, the time; plus the reference history if there is a delay.
        """
        self._memory[STATE_SIZE + self._output_count] = self.time
        arrays = {"memory": self._memory.copy()}
        if self._delay > 0.0:
            arrays["history"] = np.array([self._history_times, self._history_values]).reshape(2, -1)
            arrays["history_before"] = np.array([self._history_before])
        return arrays

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore a state from :meth:`state_arrays`."""
        self._memory[:] = arrays["memory"]
        self.time = float(self._memory[STATE_SIZE + self._output_count])
        if "history" in arrays:
            history = np.asarray(arrays["history"]).reshape(2, -1)
            self._history_times = [float(value) for value in history[0]]
            self._history_values = [float(value) for value in history[1]]
            self._history_before = float(arrays["history_before"][0])


class ValveHydraulicsModel(HydraulicsModel):
    """The valve-controlled crane's hydraulics (proportional_valve.py, docs/valve-control.md): the same
    circuit, inputs and outputs, with a proportional valve from a constant-pressure supply in the pump's
    place; the speed reference stands for the flow demand K_V eta_p omega. Its further outputs are
    VALVE_OUTPUT_NAMES' last four. ``supply_mode`` chooses the supply: constant pressure (the default) or
    load sensing (load_sensing.py)."""

    line_supply = VALVE_CONTROLLED
    output_names = VALVE_OUTPUT_NAMES

    @property
    def supply_pressure(self) -> float:
        """[Pa] the supply pressure p_S over the coming step (gauge)."""
        return float(self.state[SUPPLY_PRESSURE_NOW])


def parameter_names() -> tuple[str, ...]:
    """Names of all model parameters."""
    return tuple(spec.name for spec in PARAMETERS)

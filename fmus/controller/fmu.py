"""The co-simulation FMU of the crane's supervisory controller (thesis chapters 7-13), both editions.

Only declarations and calls into the ``controller`` package; the controller is ``supervisor.Supervisor``,
whose samples run as one compiled kernel (``compiled_supervisor``).
Discrete time, sampled every 1 ms; a communication step of N ms runs N samples with the inputs held.
"""

from __future__ import annotations

import math
import operator

import numpy as np

from ..common.fmu_support import CraneFmu, ModelError, samples_in_step
from .compiled_supervisor import COMMAND_FIELDS
from .fmu_variables import OUTPUT_FIELDS, OUTPUTS, VARIABLES, controller_settings_of
from .mode_logic import FALLBACK_OF_REASON, FALLBACK_TEXTS, SENSOR_NAMES, Mode
from .rig_constants import SAMPLE_TIME
from .supervisor import ControllerError, ControllerSettings, Measurements, Supervisor

# the outputs, in the order of their declarations, are the first fields of the supervisor's command vector
# (supervisor.Commands)
assert tuple(output.name for output in OUTPUTS) == tuple(OUTPUT_FIELDS)
assert tuple(OUTPUT_FIELDS.values()) == COMMAND_FIELDS[: len(OUTPUTS)]
_OUTPUT_COUNT = len(OUTPUTS)
_POCV_OPEN, _MODE, _REASON, _WARNING = (
    COMMAND_FIELDS.index(name) for name in ("pocv_open", "mode", "mode_change_reason", "controller_warning")
)
_read_measurements = operator.attrgetter(
    "boom_angle",
    "pressure_A",
    "pressure_B",
    "pressure_pump_A",
    "pressure_accumulator",
    "motor_speed",
    "active_holding",
)


class CraneController(CraneFmu):
    """Supervisory controller: trajectories, position/pressure controllers, feed-forwards, mode logic."""

    sample_time = SAMPLE_TIME
    maximum_step_size = 1.0  # [s] 1000 samples; longer steps are refused
    model_version = "5"  # 5: the state holds the trajectory's clock lag and rate (4: the flow gain estimates)

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.author = "crane-cosim"
        self.description = "Supervisory controller of the pump-controlled crane (discrete, 1 ms)"
        self.declare(VARIABLES)
        self._supervisor: Supervisor | None = None

    # ------------------------------------------------------------------------------------------------------
    def _settings(self) -> ControllerSettings:
        return controller_settings_of(self)

    def initialize_model(self) -> None:
        try:
            self._supervisor = Supervisor(self._settings(), self.sample_time)
        except ControllerError as error:
            raise ModelError(str(error)) from error

    def advance(self, current_time: float, step_size: float) -> None:
        samples = samples_in_step(current_time, step_size, self.sample_time)
        if samples == 0:  # a step shorter than the sample time: the commands are held
            return
        supervisor = self._supervisor
        supervisor.measurements[:] = _read_measurements(self)  # the active-holding input becomes 0.0 or 1.0
        changes = supervisor.run(samples, float(self.mode))
        if changes:
            self._report_mode_changes(current_time, changes)
        # The outputs are one list from the command vector (in the order of their declarations), its Boolean
        # and Integer outputs converted.
        values = supervisor.commands[:_OUTPUT_COUNT].tolist()
        values[_POCV_OPEN] = values[_POCV_OPEN] != 0.0
        values[_MODE] = int(values[_MODE])
        values[_REASON] = int(values[_REASON])
        values[_WARNING] = int(values[_WARNING])
        self.write_outputs(values)

    def _report_mode_changes(self, current_time: float, count: int) -> None:
        supervisor = self._supervisor
        measured = supervisor.measurements.tolist()
        measurements = Measurements(*measured[:6], measured[6] != 0.0)
        first_sample_time = math.ceil(current_time / self.sample_time - 1e-6) * self.sample_time
        for sample, previous_mode, mode, reason in supervisor.changes[:count].tolist():
            time = first_sample_time + int(sample) * self.sample_time
            self._report_mode_change(time, int(previous_mode), int(mode), int(reason), measurements)

    def _report_mode_change(self, time, previous_mode, mode, reason, measurements) -> None:
        if mode == Mode.SAFE:
            index = reason - 10
            name = SENSOR_NAMES[index] if 0 <= index < len(SENSOR_NAMES) else "a sensor"
            value = measurements[index] if 0 <= index < len(SENSOR_NAMES) else math.nan
            self.log_warning(
                f"t = {time:.3f} s: {name} = {value!r} is outside its physical range; SAFE mode "
                f"(motor speed 0, POCVs closed) until reset; {self._physical_range_text(index)}"
            )
        elif reason in FALLBACK_OF_REASON:
            fallback = FALLBACK_OF_REASON[reason]
            self.log_warning(
                f"t = {time:.3f} s: mode {Mode(previous_mode).name} -> {Mode(mode).name} "
                f"(reason {reason}): {FALLBACK_TEXTS[fallback]}; "
                f"adds {int(fallback)} to controller_warning"
            )
        else:
            self.log(
                f"t = {time:.3f} s: mode {Mode(previous_mode).name} -> {Mode(mode).name} (reason {reason})"
            )

    def _physical_range_text(self, index: int) -> str:
        """The physical range of the measurement SENSOR_NAMES[index] and the parameters that set it."""
        if index == 0:
            low, high, unit, names = self.boom_angle_min, self.boom_angle_max, "rad", "boom_angle_min/max"
        elif index == len(SENSOR_NAMES) - 1:
            low, high, unit, names = -self.motor_speed_max, self.motor_speed_max, "rad/s", "motor_speed_max"
        elif 0 < index < len(SENSOR_NAMES) - 1:
            low, high, unit, names = self.pressure_min, self.pressure_max, "Pa", "pressure_min/max"
        else:
            return "physical range unknown"
        return f"allowed range [{low!r}, {high!r}] {unit} (parameters {names})"

    def state_arrays(self) -> dict[str, np.ndarray]:
        if self._supervisor is None:
            return {}
        return {"supervisor": self._supervisor.state_vector()}

    def checkpoint(self) -> np.ndarray | None:
        return None if self._supervisor is None else self._supervisor.state.copy()  # one array copy

    def restore(self, checkpoint: list[float] | None) -> None:
        if checkpoint is not None:
            self._supervisor.load_state_vector(checkpoint)

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        if self._supervisor is not None and "supervisor" in arrays:
            self._supervisor.load_state_vector(arrays["supervisor"])

"""The motor-hydraulics FMU: motor speed reference and POCV command in, cylinder force and pressures out.

Only declarations and calls into the ``hydraulics`` package live here (docs/hydraulics.md).
"""

import numpy as np

from ..common.fmu_support import CraneFmu, ModelError
from .fmu_variables import START_PARAMETERS, VARIABLES, initial_state_of
from .parameters import PARAMETERS, parameter_array
from .simulation import (
    HydraulicsInputError,
    HydraulicsModel,
    HydraulicsStepError,
)


class CraneHydraulics(CraneFmu):
    """Servo motor, pump and hydraulic circuit of the crane test rig (thesis 4.1-4.2, appendices D, I)."""

    author = "crane-cosim"
    description = (
        "Motor-hydraulics of the pump-controlled crane test rig (thesis 4.1-4.2, appendices D and I)"
    )
    # 3: the state holds the seals' friction energy besides the no-load, pressure-friction and rotor
    # integrals (the audit's 19 integrals)
    model_version = "3"
    can_handle_variable_step = True  # any step: ceil(step / maximum_substep) SDIRK2 sub-steps
    # what a crane with other hydraulics on the same circuit changes (fmus/valve_hydraulics)
    variables = VARIABLES
    model_class = HydraulicsModel
    model_parameters = tuple(spec.name for spec in PARAMETERS)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare(self.variables)
        self._model = None
        self._start: tuple[tuple, HydraulicsModel] | None = None  # (what it was built from, the start model)

    def update_initial_outputs(self):
        """In initialisation mode: the outputs of the start state (the rest state in mode 1), so that a host
        exchanging values then passes the force the first step will apply on to the mechanics, not 0 N.
        The same model, built once for the current parameters and inputs, is the one the steps start from."""
        if self._first_problem(self._checked_parameters) or self._first_problem(self._checked_inputs):
            return  # reported at fmi2ExitInitializationMode
        try:
            self._write_outputs(self._start_model().outputs)
        except (HydraulicsInputError, HydraulicsStepError, ValueError, RuntimeError):
            pass  # reported at fmi2ExitInitializationMode, where the same model is built again

    def _start_model(self) -> HydraulicsModel:
        """The model at its start state for the current parameters and inputs (built when they changed)."""
        made_from = (
            tuple(getattr(self, name) for name in self._parameter_names),
            self.cylinder_position,
            bool(self.pocv_open),
        )
        if self._start is not None and self._start[0] == made_from:
            return self._start[1]
        overrides = self._model_overrides()
        initial = initial_state_of(
            {variable.name: getattr(self, variable.name) for variable in START_PARAMETERS},
            parameter_array({**overrides, "line_supply": self.model_class.line_supply}),
            self.cylinder_position,
            bool(self.pocv_open),
        )
        model = self.model_class(overrides, initial, start_time=0.0)
        self._start = (made_from, model)
        return model

    def _model_overrides(self) -> dict[str, float]:
        return {name: getattr(self, name) for name in self.model_parameters}

    def initialize_model(self):
        try:
            self._model = self._start_model()
            self._start = None  # the model steps from here on
            # compile (or load from the numba cache) now, not in the first step, on a throwaway copy
            warm_up = self.model_class(self._model_overrides(), self._model.state.copy())
            warm_up.step(1.0e-3, 0.0, bool(self.pocv_open), self.cylinder_position, 0.0)
        except (HydraulicsInputError, HydraulicsStepError, ValueError, RuntimeError) as error:
            raise ModelError(f"hydraulics initialisation failed: {error}") from error
        self._write_outputs(self._model.outputs)

    def advance(self, current_time, step_size):
        try:
            outputs = self._model.step(
                step_size,
                self.motor_speed_reference,
                bool(self.pocv_open),
                self.cylinder_position,
                self.cylinder_velocity,
            )
        except (HydraulicsInputError, HydraulicsStepError) as error:
            raise ModelError(str(error)) from error
        self._write_outputs(outputs)

    def _write_outputs(self, outputs):
        # the kernel fills one value per output, in the order of the declarations (OUTPUT_NAMES)
        self.write_outputs(outputs.tolist())

    def state_arrays(self):
        return {} if self._model is None else self._model.state_arrays()

    def load_state_arrays(self, arrays):
        if self._model is not None and arrays:
            self._model.load_state_arrays({key: np.asarray(value) for key, value in arrays.items()})

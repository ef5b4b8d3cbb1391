"""The flow gain estimates as outputs of the controller FMU, both editions: declared with their unit and
description, and equal to the supervisor's ``Commands`` in a co-simulation that learns.

The run is the benchmark's robust controller with the estimate on and a pump at volumetric efficiency 0.9
(docs/controller.md, "Flow gain estimation": raising, the pump delivers 0.9 of the model's flow), through the
master to 0.6 s into the move up (it starts at about 4.4 s; g_raise learns from 4.5 s on). Its controller
inputs, recorded at each step, are replayed sample by sample into a :class:`Supervisor` of the same settings:
the controller is the first component of the Gauss-Seidel order, so a row holds the inputs it was stepped
with and the outputs that step gave.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from fmpy import read_model_description

from crane_scenarios.runner import scenario_options
from crane_scenarios.scenario import load_scenario
from fmus.controller.fmu_variables import INPUTS, OUTPUTS, VARIABLES, controller_settings_of
from fmus.controller.rig_constants import SAMPLE_TIME
from fmus.controller.supervisor import Measurements, Supervisor
from master import simulate

ESTIMATES = ("estimated_flow_gain_raising", "estimated_flow_gain_lowering")
DECLARED = {output.name: output for output in OUTPUTS}
EDITIONS = {"2.0": ("fmus", "crane.ssp", "Real"), "3.0": ("fmi3", "crane-fmi3.ssp", "Float64")}
STOP_TIME = 5.0  # [s] 0.6 s into the move up
LEARNING = {"controller.flow_gain_estimation": True, "hydraulics.pump_volumetric_efficiency": 0.9}


@pytest.mark.parametrize("edition", list(EDITIONS))
def test_both_editions_declare_the_estimates_as_outputs_with_unit_and_description(project_build, edition):
    folder, _, real_type = EDITIONS[edition]
    description = read_model_description(str(project_build / folder / "CraneController.fmu"))
    variables = {variable.name: variable for variable in description.modelVariables}
    for name in ESTIMATES:
        variable = variables[name]
        assert (variable.causality, variable.type, variable.unit) == ("output", real_type, "1")
        assert variable.description == DECLARED[name].description
        assert "relative to the identified 1.6e-06 m3/rad" in variable.description
        assert float(variable.start) == 1.0  # the estimate off, or before it has learnt
    assert "1" in {unit.name for unit in description.unitDefinitions}


def _learning_run(system):
    """The benchmark with the estimate learning, the controller's inputs and outputs recorded."""
    scenario = load_scenario("benchmark")
    parameters = {**scenario.parameters, **LEARNING}
    record = [f"controller.{variable.name}" for variable in (*INPUTS, *OUTPUTS)]
    options = scenario_options(scenario).replace(
        stop_time=STOP_TIME, parameters=parameters, record=tuple(record), progress=False
    )
    result = simulate(system, options)
    assert result.status == "completed", result.error
    return result, parameters


def _supervisor_of(parameters) -> Supervisor:
    """A supervisor with the settings the FMU makes from its parameters' start values and ``parameters``."""
    values = {variable.name: variable.start for variable in VARIABLES}
    values.update(
        {key.partition(".")[2]: v for key, v in parameters.items() if key.startswith("controller.")}
    )
    return Supervisor(controller_settings_of(SimpleNamespace(**values)), SAMPLE_TIME)


@pytest.mark.parametrize("edition", list(EDITIONS))
def test_the_outputs_are_the_supervisor_s_estimates_in_a_run_that_learns(project_build, edition):
    result, parameters = _learning_run(project_build / EDITIONS[edition][1])
    inputs = [result.column(f"controller.{variable.name}") for variable in INPUTS]
    supervisor = _supervisor_of(parameters)
    replayed = {name: [] for name in (*ESTIMATES, "motor_speed_reference")}
    for row in range(1, result.row_count):  # row 0 holds the start values, before the first sample
        measured = [float(column[row]) for column in inputs]
        commands = supervisor.step(Measurements(*measured[:6], measured[6] != 0.0))
        for name, values in replayed.items():
            values.append(getattr(commands, name))
    for name, values in replayed.items():  # bit for bit: the same kernel on the same inputs
        np.testing.assert_array_equal(result.column(f"controller.{name}")[1:], values, err_msg=name)
    raising = result.column("controller.estimated_flow_gain_raising")
    assert raising[int(4.4 / SAMPLE_TIME)] == 1.0  # not learnt before the move
    assert raising[-1] == pytest.approx(0.904, abs=0.01)  # the pump's 0.9, learnt in the move up
    assert set(result.column("controller.estimated_flow_gain_lowering")) == {1.0}  # no move down yet

"""The FMI 3.0 edition of the crane FMUs is the FMI 2.0 edition under FMI 3.0's names.

The same variables (names, causalities, variabilities, units, ranges, descriptions, start values; Real is
Float64 and Integer is Int32) plus the independent ``time``; the same steps, bit for bit, on the same
inputs; FMU state get, set, serialize and deserialize that rerun bit-identically; the same refusals
(fmi3Discard with a message that names the variable and its range). fmpy hosts both editions
(``fmpy.fmi2.FMU2Slave``, ``fmpy.fmi3.FMU3Slave``).
"""

from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description

from tests.fmi_host import FMI_DISCARD, FMI_OK, Fmu3Instance, FmuInstance, unpacked_folder

pytestmark = pytest.mark.duration(seconds=40)  # a scheduling hint (tests/conftest.py)

CRANE_FMUS = ["controller", "hydraulics", "mechanics", "rigid_boom", "valve_hydraulics"]
TYPE_IN_FMI3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
STEPS = 400  # 1 ms steps: 0.4 s of each FMU alone


def declared(fmu) -> dict[str, tuple]:
    """Each variable's declaration, with FMI 2.0 type names."""
    description = read_model_description(str(fmu))
    to_fmi2 = {fmi3: fmi2 for fmi2, fmi3 in TYPE_IN_FMI3.items()}
    return {
        v.name: (
            to_fmi2.get(v.type, v.type),
            v.causality,
            v.variability,
            v.unit,
            v.min,
            v.max,
            v.description,
            float(v.start) if v.type in ("Real", "Float64") and v.start is not None else v.start,
        )
        for v in description.modelVariables
        if v.causality != "independent"
    }


@pytest.mark.parametrize("name", CRANE_FMUS)
def test_the_editions_declare_the_same_variables(crane_fmu, name):
    two, three = crane_fmu(name, "2.0"), crane_fmu(name, "3.0")
    assert declared(three) == declared(two)
    description = read_model_description(str(three))
    assert description.fmiVersion == "3.0" and description.coSimulation is not None
    twin = read_model_description(str(two))
    assert (description.modelName, description.description, description.author) == (
        twin.modelName,
        twin.description,
        twin.author,
    )
    assert description.description and description.author
    time = description.modelVariables[0]
    assert (time.name, time.causality, time.type, time.unit, time.valueReference) == (
        "time",
        "independent",
        "Float64",
        "s",
        0,
    )
    flags = description.coSimulation  # fmpy's attribute names for both versions
    assert flags.canGetAndSetFMUstate and flags.canSerializeFMUstate
    with zipfile.ZipFile(three) as archive:
        xml = archive.read("modelDescription.xml").decode("utf-8")
    assert 'canGetAndSetFMUState="true"' in xml and 'canSerializeFMUState="true"' in xml  # FMI 3.0's names
    two_flags = read_model_description(str(two)).coSimulation
    assert flags.canHandleVariableCommunicationStepSize == two_flags.canHandleVariableCommunicationStepSize


def inputs_at(instance, step: int) -> dict[str, float | int | bool]:
    """A varying input for each Real input of the FMU: its start value plus a few percent of it (or of 1),
    alternating in sign with a 50 ms period; the Integer and Boolean inputs keep their start values."""
    values = {}
    for variable in instance.description.modelVariables:
        if variable.causality == "input" and variable.type in ("Real", "Float64"):
            start = float(variable.start)
            scale = abs(start) if start != 0.0 else 1e-3
            values[variable.name] = start + 0.02 * scale * math.sin(2.0 * math.pi * step / 50.0)
    return values


def outputs(instance) -> list[str]:
    return [v.name for v in instance.description.modelVariables if v.causality == "output"]


def run(instance, first: int, last: int) -> list[list]:
    trace = []
    names = outputs(instance)
    for step in range(first, last):
        assert instance.step(step * 1e-3, 1e-3, **inputs_at(instance, step)) == FMI_OK
        trace.append(instance.get(*names))
    return trace


@pytest.mark.parametrize("name", CRANE_FMUS)
def test_the_editions_step_bit_identically(crane_fmu, open_fmu, name):
    two_fmu, three_fmu = crane_fmu(name, "2.0"), crane_fmu(name, "3.0")
    two = open_fmu(two_fmu, "two", unpacked_folder(two_fmu))
    three = open_fmu(three_fmu, "three", unpacked_folder(three_fmu), Fmu3Instance)
    two.start()
    three.start()
    assert outputs(two) == outputs(three)
    assert three.get(*outputs(three)) == two.get(*outputs(two))  # after initialisation
    trace_two, trace_three = run(two, 0, STEPS), run(three, 0, STEPS)
    assert trace_three == trace_two
    assert trace_two[0] != trace_two[-1], "the inputs moved the outputs"
    assert three.get("time") == [STEPS * 1e-3]


@pytest.mark.parametrize("name", CRANE_FMUS)
def test_fmu_state_get_set_and_serialize_rerun_bit_identically(crane_fmu, open_fmu, name):
    fmu = crane_fmu(name, "3.0")
    folder = unpacked_folder(fmu)
    first = open_fmu(fmu, "first", folder, Fmu3Instance)
    first.start()
    run(first, 0, 100)
    state = first.fmu.getFMUState()
    serialized = first.fmu.serializeFMUState(state)
    original = run(first, 100, 300)
    first.fmu.setFMUState(state)
    again = run(first, 100, 300)
    second = open_fmu(fmu, "second", folder, Fmu3Instance)
    second.start()
    restored_state = second.fmu.deserializeFMUState(serialized)
    second.fmu.setFMUState(restored_state)
    restored = run(second, 100, 300)
    first.fmu.freeFMUState(state)
    second.fmu.freeFMUState(restored_state)
    assert original == again == restored
    assert original[0] != original[-1]


@pytest.mark.parametrize("name", CRANE_FMUS)
def test_a_nan_input_is_refused_with_fmi3_discard_and_the_outputs_are_kept(crane_fmu, open_fmu, name):
    fmu = crane_fmu(name, "3.0")
    instance = open_fmu(fmu, "nan", unpacked_folder(fmu), Fmu3Instance)
    instance.start()
    assert instance.step(0.0, 1e-3, **inputs_at(instance, 0)) == FMI_OK
    before = instance.get(*outputs(instance))
    name_of_input = next(iter(inputs_at(instance, 0)))
    assert instance.step(1e-3, 1e-3, **{name_of_input: math.nan}) == FMI_DISCARD
    assert instance.get(*outputs(instance)) == before
    status, message = instance.messages[-1]
    assert status == 3 and f"{name_of_input} = nan is not a finite number" in message  # fmi3Error
    assert instance.get("time") == [1e-3]


def test_a_parameter_out_of_range_refuses_every_step_with_its_name_and_range(crane_fmu, open_fmu):
    fmu = crane_fmu("mechanics", "3.0")
    instance = open_fmu(fmu, "range", unpacked_folder(fmu), Fmu3Instance)
    instance.start(ballast_mass=-1.0)
    assert instance.step(0.0, 1e-3) == FMI_DISCARD
    messages = " ".join(text for _, text in instance.messages)
    assert "ballast_mass = -1.0 is outside its allowed range" in messages and "kg" in messages


def test_the_fmi2_edition_answers_with_fmi2_names(crane_fmu, open_fmu):
    """One boundary, two vocabularies: the message of a late call names the edition's FMI function."""
    fmu = crane_fmu("mechanics", "2.0")
    instance = open_fmu(fmu, "names", unpacked_folder(fmu), FmuInstance)
    instance.start()
    instance.fmu.terminate()
    assert instance.step(0.0) == FMI_DISCARD
    fmu3 = crane_fmu("mechanics", "3.0")
    three = open_fmu(fmu3, "names3", unpacked_folder(fmu3), Fmu3Instance)
    three.start()
    three.fmu.terminate()
    assert three.step(0.0) == FMI_DISCARD
    assert three.messages[-1][1] == "doStep called after fmi3Terminate"
    assert np.isfinite(three.get("boom_angle")[0])

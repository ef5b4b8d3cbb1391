"""FMU state round trips at random (seeded) points, for each crane FMU, and states that must be refused.

fmi2GetFMUstate / fmi2SetFMUstate and fmi2SerializeFMUstate / fmi2DeSerializeFMUstate at four points drawn
with a fixed seed from a scripted run: the continuation from each restored state is bit-identical to the
original run, in the same instance, in a second initialised one, in one that is only instantiated and in
one started with other parameter values (the state brings its own). A state of another FMU, unreadable
bytes and states of the right model that do not read back are refused with an error message; every later
step is refused (fmi2Discard; pythonfmu 0.7 gives fmi2SetFMUstate no error status) until a good state is
set, and no call crashes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pytest

from tests.robustness.conftest import FMI_DISCARD, FMI_OK, SCRIPTED_INPUTS, STEP

if TYPE_CHECKING:
    from tests.robustness.conftest import RobustFmu

STEPS = 700
SEED = 20_240_915
MODELS = {"controller": "CraneController", "hydraulics": "CraneHydraulics", "mechanics": "CraneMechanics"}
IDENTITIES = {
    "controller": "CraneController/5",
    "hydraulics": "CraneHydraulics/3",
    "mechanics": "CraneMechanics/1",
}
"""model name / model_version of each FMU class, as written into its FMU state"""


OTHER_PARAMETERS = {
    "controller": {"position_controller": 1, "pressure_feedback_gain": 1e-6},
    "hydraulics": {"pump_leakage_multiplier": 3.0, "initial_cylinder_force": 20_000.0},
    "mechanics": {"inertia_model": "physical", "spring_damping": 2e4},
}


def output_names(instance: RobustFmu) -> list[str]:
    return [v.name for v in instance.description.modelVariables if v.causality == "output"]


def run(instance: RobustFmu, fmu_name: str, steps: range) -> list[list]:
    names = output_names(instance)
    rows = []
    for k in steps:
        assert instance.step(k * STEP, **SCRIPTED_INPUTS[fmu_name](k)) == FMI_OK, (fmu_name, k)
        rows.append(instance.get(*names))
    return rows


def started(open_fmu: Callable[..., RobustFmu], fmu_name: str, name: str, **parameters) -> RobustFmu:
    instance = open_fmu(fmu_name, name)
    assert instance.start(**parameters) == FMI_OK
    return instance


@pytest.mark.parametrize("fmu_name", list(MODELS))
def test_state_round_trips_at_random_points_continue_bit_identically(robust_open, fmu_name):
    points = sorted(
        np.random.default_rng(SEED).choice(np.arange(1, STEPS - 1), size=4, replace=False).tolist()
    )
    original = started(robust_open, fmu_name, "original")
    saved: dict[int, tuple] = {}
    rows: list[list] = []
    for point_start, point_end in zip([0, *points], [*points, STEPS], strict=True):
        rows += run(original, fmu_name, range(point_start, point_end))
        if point_end < STEPS:
            state = original.get_state()
            saved[point_end] = (state, original.serialize(state))
    assert len(saved) == 4 and rows[0] != rows[-1]
    second = started(robust_open, fmu_name, "second")
    bare = robust_open(fmu_name, "instantiated-only")  # neither set up for stepping nor initialised
    other = started(robust_open, fmu_name, "other-parameters", **OTHER_PARAMETERS[fmu_name])
    for point, (state, serialized) in saved.items():
        expected = rows[point:]
        assert original.set_state(state) == FMI_OK
        assert run(original, fmu_name, range(point, STEPS)) == expected, f"set state at step {point}"
        for target in (second, bare, other):
            copied = target.deserialize(serialized)
            logged = len(target.messages)
            assert target.set_state(copied) == FMI_OK
            target.free_state(copied)
            assert target.errors_since(logged) == []
            assert run(target, fmu_name, range(point, STEPS)) == expected, f"{target.name} at step {point}"
        original.free_state(state)


def serialized_state(instance: RobustFmu) -> bytes:
    state = instance.get_state()
    data = instance.serialize(state)
    instance.free_state(state)
    return data


def assert_refused_then_recovers(
    instance: RobustFmu, fmu_name: str, data: bytes, expected_message: str, good_state, good_outputs: list
) -> None:
    """Setting the state from ``data`` logs ``expected_message`` (a prefix), refuses every step until the
    good state is set, and the outputs stay finite; the good state then brings back ``good_outputs``."""
    names = output_names(instance)
    logged = len(instance.messages)
    state = instance.deserialize(data)
    assert instance.set_state(state) == FMI_OK  # pythonfmu 0.7: no error status for fmi2SetFMUstate
    instance.free_state(state)
    errors = instance.errors_since(logged)
    assert len(errors) == 1 and errors[0].startswith(expected_message), errors
    refused = instance.get(*names)
    for k in range(2):
        assert instance.step((100 + k) * STEP, **SCRIPTED_INPUTS[fmu_name](100 + k)) == FMI_DISCARD
    assert instance.errors_since(logged)[1:] == [f"cannot step: {errors[0]}"] * 2
    assert instance.get(*names) == refused  # the refused steps changed nothing
    assert all(math.isfinite(float(value)) for value in refused)
    assert instance.set_state(good_state) == FMI_OK
    assert instance.get(*names) == good_outputs


@pytest.mark.parametrize("receiver", list(MODELS))
def test_a_state_of_another_fmu_is_refused(robust_open, receiver):
    """The serialized state of each of the other two FMUs, set into this one (e.g. the mechanics' state
    into the controller): refused with a message naming both models, then the FMU's own state works."""
    instance = started(robust_open, receiver, "receiver")
    reference = run(instance, receiver, range(100))
    good = instance.get_state()
    continuation = run(instance, receiver, range(100, 200))
    assert instance.set_state(good) == FMI_OK
    for sender in MODELS:
        if sender == receiver:
            continue
        donor = started(robust_open, sender, f"{sender}-donor")
        run(donor, sender, range(50))
        expected = (
            f"refused an FMU state made by '{IDENTITIES[sender]}'; this FMU is '{IDENTITIES[receiver]}'"
        )
        assert_refused_then_recovers(
            instance, receiver, serialized_state(donor), expected, good, reference[-1]
        )
        assert run(instance, receiver, range(100, 200)) == continuation
        assert instance.set_state(good) == FMI_OK
    instance.free_state(good)


@pytest.mark.parametrize("fmu_name", list(MODELS))
def test_unreadable_and_malformed_states_are_refused(robust_open, fmu_name):
    """Bytes that are no state (garbage, truncated, not UTF-8, JSON of another shape) and states of the
    right model whose parts do not read back (missing, of the wrong type or size): each refused with a
    message, every step refused until a good state is set, then the model goes on bit for bit."""
    instance = started(robust_open, fmu_name, "receiver")
    good_outputs = run(instance, fmu_name, range(100))[-1]
    good = instance.get_state()
    data = instance.serialize(good)
    continuation = run(instance, fmu_name, range(100, 150))
    assert instance.set_state(good) == FMI_OK
    decoded = json.loads(data)
    model = IDENTITIES[fmu_name]
    not_a_state = "refused an FMU state made by "
    does_not_read = f"refused an FMU state of '{model}' that does not read back"
    first_array = next(iter(decoded["arrays"]))

    def variant(**changes) -> bytes:
        return json.dumps({**decoded, **changes}).encode()

    cases = [
        (b"garbage", not_a_state + "'unreadable bytes'"),
        (data[: len(data) // 2], not_a_state + "'unreadable bytes'"),
        (b"\xff\xfe" + data, not_a_state + "'unreadable bytes'"),
        (b"[1, 2, 3]", not_a_state + "None"),
        (json.dumps({**decoded, "format": "other/9"}).encode(), not_a_state),
        (variant(model=f"{MODELS[fmu_name]}/99"), not_a_state + f"'{MODELS[fmu_name]}/99'"),
        (json.dumps({k: v for k, v in decoded.items() if k != "arrays"}).encode(), does_not_read),
        (variant(variables=[1, 2]), does_not_read),
        (
            variant(arrays={first_array: {"ndarray": [1.0, 2.0], "dtype": "float64", "shape": [2]}}),
            does_not_read,
        ),
        (variant(failed=5), does_not_read),
    ]
    for payload, expected in cases:
        assert_refused_then_recovers(instance, fmu_name, payload, expected, good, good_outputs)
        assert run(instance, fmu_name, range(100, 150)) == continuation, payload[:40]
        assert instance.set_state(good) == FMI_OK
    instance.free_state(good)

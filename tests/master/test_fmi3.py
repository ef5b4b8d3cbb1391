"""FMI 3.0 FMUs in the master: beside FMI 2.0 ones in one system, swapped in, checkpointed, refused, failing.

The FMI 3.0 FMUs are built with pythonfmu3 from tests/master/fmus (fixture ``fmi3_fmus``): the oscillator's
plant and PD controller with the equations of examples/oscillator (their accuracy against the analytic
solution is checked in test_oscillator.py, whose tests run on both versions) and ProbeRelay3, a probe
with Float64, Int32 and Boolean inputs and outputs that fails on request. What the master does not host
is made by rewriting a built FMU's modelDescription.xml.
"""

from __future__ import annotations

import hashlib
import json
import math
import random
import re

import numpy as np
import pytest

from crane_build.examples import OSCILLATOR_CONNECTIONS
from master import simulate
from master.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from master.observer import wait_until_no_writer
from master.ssp_writer import connectors_of_fmu
from master.sweep import settable_variables

from .conftest import rewrite_model_description, with_type_definitions
from .test_checkpoints import kill_when_rows, run_master

# FMI 2.0 source -> FMI 3.0 relay -> FMI 2.0 sink, each of Real, Integer and Boolean, and a Real back
RELAY_CONNECTIONS = [
    ("source.signal", "relay.value"),
    ("source.count", "relay.number"),
    ("source.flag", "relay.switch"),
    ("relay.signal", "sink.value"),
    ("relay.count", "sink.number"),
    ("relay.flag", "sink.switch"),
    ("sink.last_value", "source.feedback"),
]


@pytest.fixture
def relay_system(probe_fmus, fmi3_fmus, write_system):
    """``relay_system(relay=None, feedback="sink.last_value", parameters=None)``: the FMI 2.0 probes around
    ProbeRelay3 (or the FMU ``relay``) with RELAY_CONNECTIONS, ``feedback`` feeding source.feedback."""

    def write(relay=None, feedback="sink.last_value", parameters=None):
        components = {
            "source": probe_fmus["source"],
            "relay": relay or fmi3_fmus["relay"],
            "sink": probe_fmus["sink"],
        }
        connections = [
            (feedback if end == "source.feedback" else start, end) for start, end in RELAY_CONNECTIONS
        ]
        return write_system(components, connections, parameters)

    return write


def digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# ------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("fmi3_components", [("plant",), ("controller",), ("plant", "controller")])
def test_mixed_versions_give_the_bits_of_the_fmi2_system(example_fmus, fmi3_fmus, coupling, fmi3_components):
    """The FMI 3.0 plant or controller (or both) in place of the FMI 2.0 one: the same equations in the same
    floating-point operations, exchanged as float64 both ways, so every recorded value is the same double."""
    reference = simulate(example_fmus["ssp"], stop_time=2.0, coupling=coupling, progress=False)
    swapped = {name: fmi3_fmus[name] for name in fmi3_components}
    mixed = simulate(example_fmus["ssp"], stop_time=2.0, coupling=coupling, fmu=swapped, progress=False)
    assert reference.status == mixed.status == "completed", mixed.error
    assert [c.label for c in mixed.columns] == [c.label for c in reference.columns]
    assert mixed.values.shape == (2001, 1 + len(reference.columns))
    np.testing.assert_array_equal(mixed.values, reference.values)  # bit for bit: tolerance 0


def test_an_fmi3_fmu_swapped_in_on_the_command_line(example_fmus, fmi3_fmus, run_cli, tmp_path):
    """``--fmu plant=OscillatorPlant3.fmu`` runs and writes the bytes of the FMI 2.0 run; an FMI 3.0 FMU
    without the replaced one's variables is refused naming the variable."""
    runs = {}
    for name, swap in (("fmi2", []), ("fmi3", ["--fmu", f"plant={fmi3_fmus['plant']}"])):
        runs[name] = run_cli(
            "simulate", example_fmus["ssp"], "--stop-time", "0.5", "--out", tmp_path / name, *swap
        )
        assert runs[name].returncode == EXIT_OK, runs[name].stderr
    assert digest(tmp_path / "fmi3" / "results.csv") == digest(tmp_path / "fmi2" / "results.csv")
    refused = run_cli(
        "simulate", example_fmus["ssp"], "--stop-time", "0.5", "--fmu", f"plant={fmi3_fmus['relay']}"
    )
    assert refused.returncode == EXIT_BAD_INPUT
    assert "ProbeRelay3.fmu" in refused.stderr and "plant.position" in refused.stderr
    assert "no such variable" in refused.stderr


def test_real_integer_and_boolean_values_cross_versions_exactly(relay_system):
    """FMI 2.0 int Booleans and Integers into FMI 3.0 bool and int32 inputs and back, and Reals, arrive
    unchanged. Gauss-Seidel in SSD order (source, relay, sink): each copies what the one before it computed
    in the same step."""
    result = simulate(relay_system(), stop_time=0.02, progress=False)
    assert result.status == "completed", result.error
    steps = np.arange(21)
    for source, copied in (("source", "relay"), ("relay", "sink")):
        np.testing.assert_array_equal(result.column(f"{copied}.last_number"), steps)
        np.testing.assert_array_equal(result.column(f"{source}.count"), steps)
        np.testing.assert_array_equal(result.column(f"{copied}.last_switch"), steps % 2)
        np.testing.assert_array_equal(
            result.column(f"{copied}.last_value"), result.column(f"{source}.signal")
        )
    # the relay's own Float64 output, sin(t_k + h) after the step from t_k = k h, as the FMU computes it
    signal = [0.0, *(math.sin(k * 1e-3 + 1e-3) for k in range(20))]
    np.testing.assert_array_equal(result.column("relay.signal"), signal)
    # the relay's Int64 output is of a type the master does not exchange: unconnected, it is not recorded
    assert "relay.wide" not in [c.label for c in result.columns]


def test_a_string_parameter_of_an_fmi3_fmu_is_set(relay_system):
    """fmi3SetString (with its number of values): the relay reports the length of its String label."""
    result = simulate(relay_system(), stop_time=0.002, parameters={"relay.label": "crane"}, progress=False)
    assert result.status == "completed", result.error
    np.testing.assert_array_equal(result.column("relay.label_length"), [0, 5, 5])


@pytest.mark.parametrize(
    ("mode", "expected"),
    [
        (1, ["fmi3DoStep returned fmi3Discard", "probe refuses the step at t = 0.25"]),
        (2, ["fmi3DoStep returned fmi3Fatal", "probe raised at t = 0.25"]),
        (3, ["with terminateSimulation = true", "probe ends the simulation at t = 0.25"]),
    ],
)
def test_fmi3_fmu_failing_or_ending_the_run_mid_way(relay_system, run_cli, tmp_path, mode, expected):
    """A refused step (do_step returns False: fmi3Discard), a Python exception (fmi3Fatal) and
    terminateSimulation = true end the run as failed at that step, with the FMU's log message quoted."""
    system = relay_system(parameters={"relay": {"fail_at_time": 0.25, "fail_mode": mode}})
    out = tmp_path / "out"
    process = run_cli("simulate", system, "--stop-time", "1", "--out", out)
    assert process.returncode == EXIT_FAILED, process.stderr
    assert "ProbeRelay3.fmu: relay: at t = 0.25 s" in process.stderr
    for text in expected:
        assert text in process.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["failed_at_time_s"] == pytest.approx(0.25)
    assert summary["error"]["component"] == "relay" and summary["steps"] == 250
    assert len((out / "results.csv").read_text().splitlines()) == 1 + 251  # header, t = 0 to 0.25 s


def test_fmi3_system_killed_and_resumed_from_a_checkpoint_is_bit_identical(fmi3_fmus, write_system, tmp_path):
    """fmi3GetFMUState and fmi3SerializeFMUState at each checkpoint, fmi3DeserializeFMUState and
    fmi3SetFMUState on resume: the resumed results.csv has the bytes of the uninterrupted run."""
    system = write_system(
        {"controller": fmi3_fmus["controller"], "plant": fmi3_fmus["plant"]},
        OSCILLATOR_CONNECTIONS,
        parameters={"controller": {"position_reference": 0.05}},
    )
    reference = tmp_path / "uninterrupted"
    assert run_master(system, "--stop-time", 3, "--out", reference).returncode == EXIT_OK
    out = tmp_path / "killed"
    kill_row = random.Random(3).randrange(600, 2400)
    arguments = [system, "--stop-time", 3, "--checkpoint-interval", 0.25, "--out", out, "--realtime"]
    kill_when_rows(arguments, out, kill_row)
    wait_until_no_writer(out / "results.csv")
    assert digest(out / "results.csv") != digest(reference / "results.csv")  # it did not finish
    resumed = run_master(system, "--resume", out)
    assert resumed.returncode == EXIT_OK, resumed.stderr
    assert "resumed at t = " in resumed.stderr
    assert digest(out / "results.csv") == digest(reference / "results.csv")


# ------------------------------------------------------------------------------------------------------------
# What the master does not host: refused before the run (exit 2), naming the FMU file, component and feature


def _add_clock(text: str) -> str:
    clock = (
        '<Clock name="tick" valueReference="99" causality="input" intervalVariability="constant"'
        ' intervalDecimal="0.001"/>'
    )
    return text.replace("<ModelVariables>", f"<ModelVariables>{clock}", 1)


def _as_array(text: str) -> str:
    return re.sub(
        r'<Float64 name="ratio"([^>]*) start="0"/>',
        r'<Float64 name="ratio"\1 start="0 0"><Dimension start="2"/></Float64>',
        text,
    )


def _only(interface: str):
    return lambda text: re.sub(
        r"<CoSimulation [^>]*/>", f'<{interface} modelIdentifier="ProbeRelay3"/>', text
    )


def _float32_ratio(text: str) -> str:
    return text.replace('<Float64 name="ratio"', '<Float32 name="ratio"', 1)


def _float32_parameter(text: str) -> str:
    return text.replace('<Float64 name="fail_at_time"', '<Float32 name="fail_at_time"', 1)


def _enumeration_parameter(text: str) -> str:
    """The Int32 parameter fail_mode declared an Enumeration of its own type (1 discard, 2 raise)."""
    text = with_type_definitions(
        text,
        '<EnumerationType name="FailMode"><Item name="discard" value="1"/>'
        '<Item name="raise" value="2"/></EnumerationType>',
    )
    return text.replace('<Int32 name="fail_mode"', '<Enumeration declaredType="FailMode" name="fail_mode"', 1)


@pytest.mark.parametrize(
    ("edit", "feedback", "options", "expected"),
    [
        (
            _add_clock,
            None,
            [],
            "relay.tick: Clock variables are not supported: a clocked FMU needs event mode",
        ),
        (_as_array, None, [], "relay.ratio: array variables (a Dimension element) are not supported"),
        (
            _only("ModelExchange"),
            None,
            [],
            "relay: the FMU does not support co-simulation (it offers Model Exchange",
        ),
        (
            _only("ScheduledExecution"),
            None,
            [],
            "relay: the FMU does not support co-simulation (it offers Scheduled Execution only)",
        ),
        (
            _float32_ratio,
            "relay.ratio",
            [],
            "relay.ratio: connection relay.ratio -> source.feedback: Float32 variables are not supported",
        ),
        (
            _float32_parameter,
            None,
            ["--set", "relay.fail_at_time=0.5"],
            "relay.fail_at_time: --set: Float32 variables are not supported",
        ),
        (
            _enumeration_parameter,
            None,
            ["--set", "relay.fail_mode=2"],
            "relay.fail_mode: --set: FMI 3.0 Enumeration variables are not supported",
        ),
    ],
    ids=[
        "clock",
        "dimension",
        "model-exchange-only",
        "scheduled-execution-only",
        "float32-connected",
        "float32-set",
        "enumeration-set",
    ],
)
def test_what_the_master_does_not_host_is_refused(
    relay_system, fmi3_fmus, run_cli, tmp_path, edit, feedback, options, expected
):
    edited = rewrite_model_description(fmi3_fmus["relay"], tmp_path / "edited" / "ProbeRelay3.fmu", edit)
    system = relay_system(edited, feedback or "sink.last_value")
    out = tmp_path / "out"
    process = run_cli("simulate", system, "--stop-time", "0.01", "--out", out, *options)
    assert process.returncode == EXIT_BAD_INPUT, process.stderr
    assert f"{system.parent / 'ProbeRelay3.fmu'}: {expected}" in process.stderr
    assert not (out / "results.csv").exists()  # refused before the run


def test_unconnected_variables_of_types_the_master_does_not_exchange_may_stay(
    relay_system, fmi3_fmus, tmp_path
):
    """A Float32 output (by rewriting) and an Int64 output nothing connects, sets or records: the run goes."""
    edited = rewrite_model_description(
        fmi3_fmus["relay"], tmp_path / "edited" / "ProbeRelay3.fmu", _float32_ratio
    )
    result = simulate(relay_system(edited), stop_time=0.01, progress=False)
    assert result.status == "completed", result.error
    labels = [c.label for c in result.columns]
    assert "relay.count" in labels and "relay.ratio" not in labels and "relay.wide" not in labels


def test_model_descriptions_of_fmi3_fmus_read_with_ssp_type_names(relay_system, fmi3_fmus):
    """The SSD connectors and the sweep's variable table call Float64 Real and Int32 Integer; connectors of
    types SSP has no name for (Int64) and the independent variable are left out."""
    connectors = {name: (kind, type_name) for name, kind, type_name in connectors_of_fmu(fmi3_fmus["relay"])}
    assert connectors["value"] == ("input", "Real") and connectors["number"] == ("input", "Integer")
    assert connectors["switch"] == ("input", "Boolean") and connectors["fail_mode"] == (
        "parameter",
        "Integer",
    )
    assert (
        connectors["signal"] == ("output", "Real") and "wide" not in connectors and "time" not in connectors
    )
    variables = settable_variables(relay_system())
    assert variables["relay"]["fail_at_time"].type_name == "Real"
    assert variables["relay"]["switch"].type_name == "Boolean"
    assert variables["relay"]["wide"].type_name == "Int64"

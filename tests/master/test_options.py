"""The run options: one record that the command line, simulate(), checkpoints and the sweeps share."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from master.cli import build_parser_and_handlers
from master.options import RunOptions, as_text


def parse_simulate(*arguments: str):
    parser, _ = build_parser_and_handlers(own_command_only=True)
    return parser.parse_args(["simulate", "system.ssp", *arguments])


EVERY_OPTION = RunOptions(
    start_time=0.5,
    stop_time=2.0,
    step_size=1e-4,
    coupling="jacobi",
    order=("plant", "controller"),
    fmu={"plant": "other.fmu"},
    dcp={"controller": "slave.xml"},
    dcp_route="master",
    parameters={"plant.mass": 1.5, "plant.on": True, "controller.mode": 2, "controller.name": "a,b"},
    record=("plant.position", "plant.velocity"),
    leave_out=("plant.velocity",),
    checkpoint_interval=0.1,
    output_interval=0.01,
    results_format="parquet",
    realtime=True,
    catch_up=True,
    dcp_max_late_steps=1000,
    plot=True,
    progress=False,
    echo_log=True,
)


def test_every_option_differs_from_its_default_in_the_example():
    defaults = RunOptions()
    for option in dataclasses.fields(RunOptions):
        assert getattr(EVERY_OPTION, option.name) != getattr(defaults, option.name), option.name


def test_the_command_line_of_options_reads_back_as_the_same_options():
    arguments = EVERY_OPTION.command_line()
    read = RunOptions.from_arguments(parse_simulate(*arguments))
    texts = {name: as_text(value) for name, value in EVERY_OPTION.parameters.items()}
    assert read == EVERY_OPTION.replace(parameters=texts)  # --set gives text, parsed by the variable's type


def test_options_not_given_are_the_defaults():
    assert RunOptions.given(parse_simulate()) == {}
    assert RunOptions.from_arguments(parse_simulate()) == RunOptions()
    assert RunOptions().command_line() == []
    given = RunOptions(step_size=1e-4, record=("a.b",))
    assert RunOptions.from_arguments(parse_simulate("--stop-time", "3"), given) == given.replace(
        stop_time=3.0
    )


def test_a_checkpoint_keeps_what_defines_the_results_and_gives_it_back(tmp_path):
    options = EVERY_OPTION.replace(fmu={"plant": tmp_path / "other.fmu"})
    saved = options.checkpointed(tmp_path / "system.ssp")
    assert list(saved) == [
        "system",
        "start_time_s",
        "stop_time_s",
        "step_size_s",
        "coupling",
        "order",
        "fmu",
        "dcp",
        "parameters",
        "record",
        "leave_out",
        "checkpoint_interval_s",
        "output_interval_s",
        "results_format",
    ]
    assert saved["order"] == ["plant", "controller"] and saved["fmu"] == {
        "plant": str(tmp_path / "other.fmu")
    }
    assert saved["parameters"] == {
        "plant.mass": "1.5",
        "plant.on": "true",
        "controller.mode": "2",
        "controller.name": "a,b",
    }
    assert saved["dcp"] == {"controller": str(Path("slave.xml").resolve())}
    assert "dcp" not in RunOptions().checkpointed("system.ssp")
    back = RunOptions.from_checkpoint(saved)
    assert back.checkpointed(tmp_path / "system.ssp") == saved
    assert (back.realtime, back.plot, back.progress) == (False, False, None)  # how a run is watched


def test_an_unknown_option_of_simulate_is_a_type_error():
    from master import simulate

    with pytest.raises(TypeError, match="stop_tme"):
        simulate("system.ssp", stop_tme=1.0)

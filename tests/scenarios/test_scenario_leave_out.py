"""The columns a scenario leaves out of results.csv: its file's ``leave_out``, and ``--leave-out`` added.

Every scenario but ``benchmark`` runs the thesis' controller, which has no flow gain estimate, and leaves out
the controller FMU's two estimate outputs; a name that matches no output, or one that would leave out what
the figures of merit read, is refused before the run, naming the scenario file and the name.
"""

from __future__ import annotations

import pytest

from crane_scenarios.metrics import REQUIRED
from crane_scenarios.runner import run_scenario
from crane_scenarios.scenario import SCENARIO_FOLDER, load_scenario, scenario_names
from fmus.controller.fmu_variables import OUTPUTS
from master.errors import MasterError
from master.system import labels_named

ESTIMATES = ["controller.estimated_flow_gain_raising", "controller.estimated_flow_gain_lowering"]
THESIS_CONTROLLER = (SCENARIO_FOLDER / "benchmark-thesis-controller.toml").read_text(encoding="utf-8")


def test_every_scenario_of_the_thesis_controller_leaves_out_the_two_estimates_and_no_other_output():
    outputs = [f"controller.{output.name}" for output in OUTPUTS]
    for name in scenario_names():
        scenario = load_scenario(name)
        left_out = [label for pattern in scenario.leave_out for label in labels_named(pattern, outputs)]
        assert left_out == ([] if name == "benchmark" else ESTIMATES), name


def _scenario_file(folder, leave_out: str) -> None:
    """``folder/trial.toml``: benchmark-thesis-controller with another ``leave_out`` line."""
    lines = [
        f"leave_out = {leave_out}" if line.startswith("leave_out =") else line
        for line in THESIS_CONTROLLER.splitlines()
    ]
    assert any(line.startswith("leave_out =") for line in lines)
    (folder / "trial.toml").write_text("\n".join(lines) + "\n", encoding="utf-8")


@pytest.mark.parametrize("leave_out", ['"controller.mode"', '["mode"]', "[3]"])
def test_a_leave_out_that_is_no_list_of_component_variable_names_is_refused_naming_the_file(
    tmp_path, leave_out
):
    _scenario_file(tmp_path, leave_out)
    with pytest.raises(MasterError, match=r'trial\.toml: leave_out = .*: expected a list of "component'):
        load_scenario("trial", tmp_path)


def test_a_name_of_the_file_that_matches_no_output_is_refused_naming_the_file_and_the_name(
    crane_system, tmp_path
):
    _scenario_file(tmp_path, '["controller.estimated_flow_gain_*", "controller.estimated_flow_gains"]')
    out = tmp_path / "out"
    with pytest.raises(MasterError) as raised:
        run_scenario("trial", system=crane_system, folder=tmp_path, out_dir=out, progress=False)
    assert str(raised.value) == (
        f"{tmp_path / 'trial.toml'}: leave_out controller.estimated_flow_gains: matches no output of the "
        "crane system"
    )
    assert not (out / "results.csv").exists()


def test_a_name_given_to_the_run_that_matches_no_output_is_refused_naming_it(crane_system, tmp_path):
    with pytest.raises(MasterError) as raised:
        run_scenario(
            "benchmark", system=crane_system, leave_out=("controller.estimated_flow_gains",), progress=False
        )
    assert str(raised.value).startswith(f"{crane_system}: --leave-out controller.estimated_flow_gains: ")


@pytest.mark.parametrize("pattern", ["mechanics.cylinder_*", "controller.mode", "*.*"])
def test_leaving_out_a_column_the_figures_of_merit_read_is_refused(crane_system, tmp_path, pattern):
    needed = ", ".join(labels_named(pattern, REQUIRED))
    assert needed
    _scenario_file(tmp_path, f'["{pattern}"]')
    with pytest.raises(MasterError) as raised:
        run_scenario("trial", system=crane_system, folder=tmp_path)
    refusal = f"leaves out {needed}, which the figures of merit read"
    assert str(raised.value) == f"{tmp_path / 'trial.toml'}: leave_out {pattern}: {refusal}"
    with pytest.raises(MasterError) as raised:
        run_scenario("benchmark", system=crane_system, leave_out=(pattern,))
    assert str(raised.value).endswith(f"benchmark.toml: --leave-out {pattern}: {refusal}")


def test_the_run_s_leave_out_adds_to_the_scenario_s(crane_system):
    every = run_scenario("benchmark", system=crane_system, stop_time=0.01, progress=False)[0]
    labels = [column.label for column in every.columns]
    assert set(ESTIMATES) <= set(labels)  # the robust controller's scenario records the estimates
    thesis = run_scenario(
        "benchmark-thesis-controller",
        system=crane_system,
        stop_time=0.01,
        leave_out=("controller.speed_from_open_loop",),
        progress=False,
    )[0]
    left_out = {*ESTIMATES, "controller.speed_from_open_loop"}
    assert [column.label for column in thesis.columns] == [label for label in labels if label not in left_out]

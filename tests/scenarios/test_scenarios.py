"""What the co-simulation must show: the thesis' tests, run as scenarios through the master (slow).

The thesis' numbers are in the comments; the measured ones are in docs/scenarios.md. Where our model does not
reproduce a thesis result, the test says so with ``xfail(strict=True)``: it fails the day the model starts to
reproduce it, so that the note can be removed.
"""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.slow

CONTROLLERS = ("p", "pi-pm40", "pi-no-overshoot", "p-lead")


@pytest.mark.parametrize(
    "name",
    [
        *(f"position-1000rpm-{c}" for c in CONTROLLERS),
        *(
            pytest.param(
                f"position-2800rpm-{c}",
                marks=pytest.mark.xfail(
                    strict=True,
                    reason="measured mean 1.05 mm: the PI tuned for 40 deg phase margin rings "
                    "after the downward move (the thesis too found it oscillating more, section 9.2.4)",
                ),
            )
            if c == "pi-pm40"
            else f"position-2800rpm-{c}"
            for c in CONTROLLERS
        ),
    ],
)
def test_every_position_controller_meets_the_hard_demands(scenario_run, name):
    """Chapter 3: mean position error below 1 mm, maximum below 10 mm."""
    _, metrics = scenario_run(name)
    assert metrics["mean_abs_position_error_mm"] < 1.0
    assert metrics["max_abs_position_error_mm"] < 10.0
    assert metrics["peak_motor_speed_rpm"] <= 3000.0 + 1e-6


def test_trajectories_reach_their_peak_motor_speeds(scenario_run):
    """Section 7.1: the 1000 rpm and 2800 rpm trajectories; the feedback adds to the feed-forward's speed."""
    assert 1000.0 < scenario_run("position-1000rpm-p")[1]["peak_motor_speed_rpm"] < 1300.0
    assert 2800.0 < scenario_run("position-2800rpm-p")[1]["peak_motor_speed_rpm"] <= 3000.0


def test_pressure_controller_removes_most_of_the_drop_at_reopening(scenario_run):
    """Chapter 9 test 2 against test 3: 17 bar drop without the pressure controller, about 0 with it."""
    without = scenario_run("pressure-control-off")[1]
    with_controller = scenario_run("hppf-on")[1]
    assert without["pressure_drop_bar"] > 10.0
    assert with_controller["pressure_drop_bar"] < 0.5 * without["pressure_drop_bar"]
    assert with_controller["position_drop_mm"] < 0.5 * without["position_drop_mm"]


def test_feedforwards_keep_the_position_drop_below_1_mm(scenario_run):
    """Section 11.4: FFF and PFF each bring the position drop at reopening below 1 mm (0.6 and 0.7 mm)."""
    for name in ("reopening-fff", "reopening-pff"):
        assert scenario_run(name)[1]["position_drop_mm"] < 1.0
    assert (
        scenario_run("reopening-fff")[1]["position_drop_mm"]
        < scenario_run("reopening-none")[1]["position_drop_mm"]
    )


@pytest.mark.xfail(
    strict=True,
    reason="measured 5.7 bar and 0.6 mm: with the gain-scheduled pressure controller "
    "the model's reopening drop is half the measured one (see docs/scenarios.md)",
)
def test_reopening_without_feedforward_drops_as_measured(scenario_run):
    """Section 11.4, with the 3/2-valve model: 11-14 bar and 2-2.5 mm measured."""
    metrics = scenario_run("reopening-none")[1]
    assert 11.0 <= metrics["pressure_drop_bar"] <= 14.0
    assert 2.0 <= metrics["position_drop_mm"] <= 2.5


def test_open_loop_validation_runs_at_plus_minus_50_rpm(scenario_run):
    """Chapter 5: +-50 rpm steps with the POCVs open; the motor follows within its limits."""
    result, metrics = scenario_run("open-loop-validation")
    assert 50.0 <= metrics["peak_motor_speed_rpm"] < 60.0  # the drive's second-order overshoot (zeta 0.5)
    pressure = result.column("hydraulics.pressure_A")
    assert 60e5 < pressure.min() and pressure.max() < 90e5  # notes: about 69-80 bar


def test_the_nominal_benchmark_completes_its_cycle_and_meets_the_hard_demands(scenario_run):
    """Chapters 3 and 9-11: hold, pressure build-up, reopening, move down and final rest, all demands met."""
    result, _ = scenario_run("benchmark")
    assert result.summary["cycle_completed"] is True, result.summary["missing_stages"]
    assert result.summary["demands_met"] is True, result.summary["failed_demands"]


def test_the_stage_report_of_a_leaky_pump_agrees_with_its_modes(run_cli_main, tmp_path):
    """At 3x pump leakage the controller may or may not get the POCVs open again (it depends on the
    controller's fallbacks); whichever it does, the summary's stages must say what the mode column shows, and
    --require-demands must exit accordingly."""
    import csv
    import json

    import numpy as np

    from master.cli import EXIT_DEMANDS_NOT_MET, EXIT_OK

    process = run_cli_main(
        "run",
        "benchmark",
        "--set",
        "hydraulics.pump_leakage_multiplier=3",
        "--require-demands",
        "--no-progress",
        "--out",
        str(tmp_path),
    )
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "completed", process.stderr
    with open(tmp_path / "results.csv", newline="") as stream:
        rows = list(csv.reader(stream))
    columns = dict(zip(rows[0], np.array(rows[1:], dtype=float).T, strict=True))
    mode, pocv_open = columns["controller.mode"][1:], columns["controller.pocv_open"][1:] > 0.5
    missing = summary["missing_stages"]
    assert summary["cycle_completed"] is (not missing)
    held = np.flatnonzero(mode == 2)
    assert ("hold" in missing) is (held.size == 0)
    reopened = held.size > 0 and bool(np.any(pocv_open[held[0] :] & np.isin(mode[held[0] :], (4, 5))))
    assert ("reopening" in missing) is (not reopened)
    if mode[-1] == 3:  # still building up pressure at the end: the boom never came down
        assert {"reopening", "move_down", "final_rest"} <= set(missing)
    failed = summary["cycle_completed"] is False or summary["demands_met"] is False
    assert process.returncode == (EXIT_DEMANDS_NOT_MET if failed else EXIT_OK), process.stderr
    assert ("WARNING" in process.stdout) is failed

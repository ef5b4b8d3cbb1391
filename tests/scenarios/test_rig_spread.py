"""The crane on the rig's real spread (slow): the benchmark's robust controller, not told the pump's leakage.

The rig's pump leaked 1.25x-6.35x the model's nominal leakage (thesis Table 5.1). With the benchmark's
controller (docs/controller.md, robust configuration: leakage estimate, HPPF on p_A - p_A,ref,
compressibility feed-forward) every run must complete the cycle (hold, pressure build-up, reopening, move
down, rest) without a fallback and meet the chapter 3 hard demands: mean |x - x_ref| below 1 mm, maximum
below 10 mm, position drop at the reopening below 1 mm. The thesis' own controller on the same runs is
`benchmark-thesis-controller`.
"""

from __future__ import annotations

import numpy as np
import pytest

from crane_scenarios.runner import run_scenario

pytestmark = [pytest.mark.slow, pytest.mark.duration(seconds=170)]

THESIS_SCENARIOS_WITH_A_HOLD = (
    "benchmark-thesis-controller",
    "hppf-on",
    "hppf-off",
    "reopening-none",
    "reopening-fff",
    "reopening-pff",
    "pressure-control-off",
    *(
        f"static-hold-{height}-{variant}"
        for height in ("low", "high")
        for variant in ("off", "pc", "pc-hppf")
    ),
    *(
        f"position-{speed}-{c}"
        for speed in ("1000rpm", "2800rpm")
        for c in ("p", "pi-pm40", "pi-no-overshoot", "p-lead")
    ),
)


@pytest.fixture(scope="module")
def leaky_run(crane_system):
    runs = {}

    def run(multiplier: float):
        if multiplier not in runs:
            result, metrics, _ = run_scenario(
                "benchmark",
                system=crane_system,
                parameters={"hydraulics.pump_leakage_multiplier": multiplier},
                progress=False,
            )
            assert result.status == "completed", result.error
            runs[multiplier] = (result, metrics)
        return runs[multiplier]

    return run


@pytest.mark.parametrize("multiplier", [1.0, 1.25, 1.6, 2.0, 3.0, 4.5, 6.35])
def test_the_benchmark_completes_its_cycle_and_meets_the_demands_on_a_leaky_pump(leaky_run, multiplier):
    result, metrics = leaky_run(multiplier)
    mode = result.column("controller.mode")
    changes = mode[np.flatnonzero(np.diff(mode)) + 1]
    # position -> holding -> pressure -> reopening -> position after hold, once each, and no safe mode
    assert list(changes) == [2, 3, 4, 5]
    assert result.column("controller.mode_change_reason")[-1] == 6  # the reopening ended on a recovered p_A
    assert result.column("controller.controller_warning")[-1] == 0  # no fallback acted
    assert metrics["mean_abs_position_error_mm"] < 1.0
    assert metrics["max_abs_position_error_mm"] < 10.0
    assert metrics["position_drop_mm"] < 1.0
    # the move down happened and the boom rests at -0.3 rad at the end, within 1 mm of its reference
    angle = result.column("mechanics.boom_angle")
    assert angle[-1] == pytest.approx(-0.3, abs=2e-3)
    assert (
        abs(
            result.column("mechanics.cylinder_position")[-1]
            - result.column("controller.cylinder_position_reference")[-1]
        )
        < 1e-3
    )


@pytest.mark.parametrize("multiplier", [3.0, 6.35])
def test_the_leakage_estimate_is_learnt_before_the_first_move(leaky_run, multiplier):
    """From 3 s to the first move at 4 s, m_hat is within 10 % of the pump's multiplier.

    10 %: the estimate and the position loop swing together while the boom settles onto its target at the
    start (the nominal VFF first lets it sink), and m_measured overshoots by up to 10 % meanwhile (measured:
    3.30 at 2.4 s on the 3x pump, docs/controller.md).
    """
    result, _ = leaky_run(multiplier)
    time = result.column("time")
    estimate = result.column("controller.estimated_leakage_multiplier")
    window = (time >= 3.0) & (time < 3.95)
    assert np.max(np.abs(estimate[window] / multiplier - 1.0)) < 0.1


@pytest.mark.parametrize("name", THESIS_SCENARIOS_WITH_A_HOLD)
def test_no_fallback_acts_in_the_thesis_scenarios(scenario_run, name):
    """At the model's nominal parameters the thesis scenarios never reach a hold-entry or pressure timeout
    (the time-based ones, Table 9.1, have none to reach: they show that the timeouts leave them alone)."""
    result, _ = scenario_run(name)
    assert 2 in result.column("controller.mode")  # the scenario holds: its timeouts had a chance to act
    reasons = set(result.column("controller.mode_change_reason").astype(int))
    assert result.column("controller.controller_warning")[-1] == 0
    assert not reasons & {20, 21}

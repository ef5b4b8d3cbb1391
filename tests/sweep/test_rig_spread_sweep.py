"""The rig-spread example sweep with real runs (slow): crane_scenarios/scenarios/sweeps/rig-spread.toml,
36 benchmark runs.

Pump leakage 1x-6.35x (thesis Table 5.1) x air in the oil 0.5-2 % x ballast 240-400 kg, the benchmark's robust
controller told none of them. Required of every run: the whole hold cycle (hold, pressure build-up,
reopening, move down, final rest) with no fallback, and the chapter 3 hard demands (measured at most: mean
0.55 mm, max 3.18 mm, drop at the reopening 0.81 mm, all at 6.35x leakage, 2 % air, 400 kg; docs/sweep.md).
"""

from __future__ import annotations

import pytest

from crane_scenarios.sweep import SWEEP_FOLDER, run_sweep_file

pytestmark = [pytest.mark.slow, pytest.mark.duration(seconds=300)]


def test_every_run_of_the_rig_spread_completes_its_cycle_without_a_fallback(
    crane_system, dask_scheduler, tmp_path
):
    sweep_file = SWEEP_FOLDER / "rig-spread.toml"
    report, sweep = run_sweep_file(
        sweep_file, tmp_path / "rig-spread", scheduler=dask_scheduler, system=crane_system, progress=False
    )
    assert report.total == len(sweep.runs) == 36
    for row in report.rows:
        values = {name: row[name] for name in sweep.names}
        assert row["status"] == "ok", (values, row["error"])
        assert row["cycle_completed"] is True, (values, row["missing_stages"])
        assert row["fallbacks"] == [], (values, row["fallbacks"])
        demands = {name: flag for name, flag in row.items() if name.startswith("demand_")}
        assert row["demands_met"] is True, (values, demands)
    assert (tmp_path / "rig-spread" / "sweep.png").stat().st_size > 0

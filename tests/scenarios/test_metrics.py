"""The figures of merit on signals whose answers are known, and the scenario files' checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crane_scenarios.metrics import crane_metrics, reopening_index
from crane_scenarios.scenario import load_scenario, scenario_names
from master.errors import MasterError

STEP = 1e-3


def synthetic_run() -> dict[str, np.ndarray]:
    """10 s: track a ramp (error 0.4 mm), hold with the POCVs closed from 3 to 5 s, reopen at t = 5 s with a
    2 mm sag and a 12 bar dip that recovers over 0.2 s, then a 10 Hz p_A oscillation of 5 e^(-t/0.5) bar
    (t from the reopening); the reference moves again at 9 s."""
    time = np.arange(0.0, 10.0 + STEP / 2, STEP)
    reference = np.where(time < 9.0, 0.2, 0.2 - 0.01 * (time - 9.0))
    position = reference - 0.4e-3
    mode = np.select([time < 3.0, time < 5.0, time < 6.0], [1, 2, 4], 5).astype(float)
    pocv = ((time < 3.0) | (time >= 5.0)).astype(float)
    after = np.clip(time - 5.0, 0.0, None)
    reopening = time >= 5.0
    position = np.where(reopening & (after < 0.2), reference - 2e-3 * np.sin(math.pi * after / 0.2), position)
    pressure = 70e5 - np.where(reopening & (after < 0.2), 12e5 * np.sin(math.pi * after / 0.2), 0.0)
    ringing = after >= 0.2  # the oscillation follows the dip
    pressure = pressure + np.where(
        ringing, 5e5 * np.exp(-after / 0.5) * np.sin(2 * math.pi * 10 * after), 0.0
    )
    speed = 100.0 * np.sin(2 * math.pi * time / 10.0)
    return {
        "time": time,
        "mechanics.cylinder_position": position,
        "controller.cylinder_position_reference": reference,
        "controller.mode": mode,
        "controller.pocv_open": pocv,
        "hydraulics.pressure_A": pressure,
        "hydraulics.motor_speed": speed,
        "hydraulics.motor_energy_delivered": np.linspace(0.0, 500.0, time.size),
        "hydraulics.motor_energy_recovered": np.linspace(0.0, 100.0, time.size),
    }


def test_metrics_of_a_known_run():
    run = synthetic_run()
    metrics = crane_metrics(run.__getitem__, STEP)
    tracking = np.isin(run["controller.mode"], (1, 5))
    tracking[0] = False
    expected_error = np.abs(
        run["mechanics.cylinder_position"] - run["controller.cylinder_position_reference"]
    )
    assert metrics["mean_abs_position_error_mm"] == pytest.approx(
        1e3 * expected_error[tracking].mean(), rel=1e-12
    )
    assert metrics["max_abs_position_error_mm"] == pytest.approx(0.4, rel=1e-9)  # the sag is in mode 4
    assert metrics["position_drop_mm"] == pytest.approx(2.0, abs=1e-6)
    assert metrics["pressure_drop_bar"] == pytest.approx(12.0, abs=1e-6)
    # |5 bar e^(-t/0.5) sin| last exceeds 1 bar near t = 0.5 ln 5 = 0.80 s (within half a period, 0.05 s)
    assert 0.70 < metrics["pressure_settling_s"] < 0.85
    assert metrics["peak_motor_speed_rpm"] == pytest.approx(100.0 * 60 / (2 * math.pi), rel=1e-6)
    assert metrics["energy_in_J"] == 500.0 and metrics["energy_recovered_J"] == 100.0


def test_no_reopening_gives_no_drop():
    run = synthetic_run()
    run["controller.pocv_open"] = np.ones_like(run["time"])
    metrics = crane_metrics(run.__getitem__, STEP)
    assert reopening_index(run["controller.pocv_open"]) is None
    assert metrics["position_drop_mm"] is None and metrics["pressure_settling_s"] is None


def test_every_scenario_file_loads():
    names = scenario_names()
    assert {"benchmark", "open-loop-validation", "hppf-on", "hppf-off", "pressure-control-off"} <= set(names)
    assert {
        f"position-{rpm}rpm-{c}"
        for rpm in (1000, 2800)
        for c in ("p", "pi-pm40", "pi-no-overshoot", "p-lead")
    } <= set(names)
    assert {"reopening-none", "reopening-fff", "reopening-pff"} <= set(names)
    for name in names:
        scenario = load_scenario(name)
        assert scenario.stop_time > 0 and scenario.description
        assert all("." in key for key in scenario.parameters)


def test_bad_scenario_files_are_named(tmp_path):
    with pytest.raises(MasterError, match="no scenario named 'nothing'; the scenarios are: benchmark"):
        load_scenario("nothing")
    (tmp_path / "broken.toml").write_text("description = 'x'\nstop_time = [\n")
    with pytest.raises(MasterError, match=r"broken\.toml: not valid TOML"):
        load_scenario("broken", tmp_path)
    (tmp_path / "typo.toml").write_text("description = 'x'\nstop_tme = 3.0\n")
    with pytest.raises(MasterError, match=r"typo\.toml: unknown keys stop_tme"):
        load_scenario("typo", tmp_path)
    (tmp_path / "loose.toml").write_text("description = 'x'\nstop_time = 1.0\n[parameters]\ntrajectory = 1\n")
    with pytest.raises(MasterError, match="parameter 'trajectory' = 1: expected"):
        load_scenario("loose", tmp_path)


def test_run_command_rejects_bad_input(run_cli_main):
    for arguments, expected in (
        (["run", "nothing"], "no scenario named 'nothing'; the scenarios are: benchmark"),
        (["run", "benchmark", "--step-size", "0"], "step size must be positive"),
        (["run", "benchmark", "--set", "controller.trajectory=fast"], "controller.trajectory: --set: 'fast'"),
    ):
        process = run_cli_main(*arguments)
        assert process.returncode == 2, process.stderr
        assert expected in process.stderr


def test_list_names_every_scenario(run_cli_main):
    process = run_cli_main("list")
    assert process.returncode == 0
    assert [line.split()[0] for line in process.stdout.splitlines()] == scenario_names()

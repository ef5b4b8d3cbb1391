"""The supervisor's compiled kernel on every scenario's settings and every variant, and its FMU state.

Every comparison is exact: the 22 commands of every sample as float64 bit patterns (so -0.0 against 0.0 or
two NaNs with different payloads would count as different), and the 35 state values at the end.

* In the closed loop: the supervisor drives the project's rig model (the hydraulics and mechanics packages,
  coupled every 1 ms as in test_closed_loop_rig.py, from rest at theta1 = -0.3 rad) with each scenario's
  controller settings (crane_scenarios.monolithic.crane_setup of the scenario's parameters) through the
  modes the scenario is for: the benchmark and the flow feed-forward reopening here, every scenario of
  crane_scenarios/scenarios/ in the slow suite, each with the state saved halfway and restored into a new
  supervisor.
* On replayed measurements: the benchmark's closed-loop measurements, perturbed where a path needs it (an
  angle that never settles on the target, a pump pressure that never matches, sensor faults), through
  every variant and option the settings offer that the scenarios leave out: a state saved at any sample and
  restored into a new supervisor continues bit for bit as the uninterrupted run (the state vector holds
  everything that changes), and the fallbacks and faults give their mode-change reasons.
* Several samples in one call report every mode change, with the commands of one sample at a time.
"""

from __future__ import annotations

import operator
from dataclasses import astuple, replace

import numpy as np
import pytest

from crane_scenarios.monolithic import crane_setup
from crane_scenarios.scenario import load_scenario, scenario_names
from fmus.controller.compiled_supervisor import COMMAND_FIELDS
from fmus.controller.mode_logic import Mode
from fmus.controller.supervisor import (
    ControllerError,
    ControllerSettings,
    Measurements,
    Supervisor,
)
from fmus.controller.variants import (
    DiscretisationVariant,
    PositionControllerVariant,
    PressureControllerVariant,
    ReopeningFeedforwardVariant,
    TrajectoryVariant,
)
from fmus.hydraulics import OUTPUT_NAMES, HydraulicsModel
from fmus.hydraulics.equilibrium import equilibrium_state
from fmus.mechanics import BoomMechanics, BoomParameters, static_cylinder_force
from fmus.mechanics.boom_dynamics import OUTPUT_NAMES as MECHANICS_OUTPUTS

pytestmark = pytest.mark.duration(seconds=30)  # a scheduling hint (tests/conftest.py)

T = 1e-3
HYDRAULICS = {name: index for index, name in enumerate(OUTPUT_NAMES)}
MECHANICS = {name: index for index, name in enumerate(MECHANICS_OUTPUTS)}


_commands_tuple = operator.attrgetter(*COMMAND_FIELDS)  # astuple's values, without its deep copy


def bits(rows) -> np.ndarray:
    """Float64 bit patterns of rows of commands (or of one state vector)."""
    return np.asarray(rows, dtype=np.float64).view(np.int64)


def assert_same_commands(expected_rows, actual_rows) -> None:
    expected, actual = bits(expected_rows), bits(actual_rows)
    assert expected.shape == actual.shape
    different = np.nonzero((expected != actual).any(axis=1))[0]
    assert different.size == 0, (
        f"{different.size} samples differ, the first at sample {different[0]}: "
        f"{np.asarray(expected_rows)[different[0]]} against {np.asarray(actual_rows)[different[0]]}"
    )


def closed_loop(settings: ControllerSettings, duration: float, active_holding: bool = True):
    """(command rows, measurements, supervisor): the supervisor on the rig for ``duration`` [s]."""
    boom = BoomParameters()
    mechanics = BoomMechanics(boom)
    mechanics.compile()
    mechanics.start(-0.3)
    position = mechanics.outputs()["cylinder_position"]
    start = equilibrium_state(
        HydraulicsModel().parameters, static_cylinder_force(-0.3, boom), position, 3e5, True
    )
    hydraulics = HydraulicsModel(initial=start)
    supervisor = Supervisor(settings)
    pressures = hydraulics.outputs.copy()
    rows, measured = [], []
    for _ in range(round(duration / T)):
        boom_outputs = mechanics.output_array()
        measurements = Measurements(
            float(boom_outputs[MECHANICS["boom_angle"]]),
            float(pressures[HYDRAULICS["pressure_A"]]),
            float(pressures[HYDRAULICS["pressure_B"]]),
            float(pressures[HYDRAULICS["pressure_pump_A"]]),
            float(pressures[HYDRAULICS["pressure_accumulator"]]),
            float(pressures[HYDRAULICS["motor_speed"]]),
            active_holding,
        )
        commands = supervisor.step(measurements)
        rows.append(_commands_tuple(commands))
        measured.append(measurements)
        pressures = hydraulics.step(
            T,
            commands.motor_speed_reference,
            commands.pocv_open,
            boom_outputs[MECHANICS["cylinder_position"]],
            boom_outputs[MECHANICS["cylinder_velocity"]],
        ).copy()
        mechanics.advance(pressures[HYDRAULICS["cylinder_force"]], T)
    return rows, measured, supervisor


def replay(settings: ControllerSettings, measurements, saved_at: int | None = None) -> list[tuple]:
    """The supervisor's command rows on ``measurements``; checked against a second supervisor that takes
    over the state saved after sample ``saved_at`` (halfway if None) and runs the rest."""
    saved_at = len(measurements) // 2 if saved_at is None else saved_at
    supervisor = Supervisor(settings)
    rows, saved = [], None
    for k, m in enumerate(measurements):
        if k == saved_at:
            saved = supervisor.state_vector()
        rows.append(_commands_tuple(supervisor.step(m)))
    restored = Supervisor(settings)
    restored.load_state_vector(saved)
    assert np.array_equal(bits(restored.memory()), bits(saved))
    rest = [_commands_tuple(restored.step(m)) for m in measurements[saved_at:]]
    assert_same_commands(rows[saved_at:], rest)
    assert np.array_equal(bits(restored.memory()), bits(supervisor.memory()))
    return rows


def check_scenario(name: str) -> set[int]:
    """Run the scenario's controller in the closed loop, replay its measurements from its state saved
    halfway; return the modes it went through."""
    scenario = load_scenario(name)
    setup = crane_setup(scenario.parameters)
    rows, measured, _ = closed_loop(setup.controller_settings, scenario.stop_time, setup.active_holding)
    assert_same_commands(rows, replay(setup.controller_settings, measured))
    assert np.isfinite(np.asarray(rows, dtype=np.float64)).all()
    return {int(row[4]) for row in rows}


@pytest.mark.parametrize(
    ("name", "modes"),
    [
        ("benchmark", {Mode.POSITION, Mode.HOLDING, Mode.PRESSURE, Mode.REOPENING, Mode.POSITION_AFTER_HOLD}),
        (
            "reopening-fff",
            {Mode.POSITION, Mode.HOLDING, Mode.PRESSURE, Mode.REOPENING, Mode.POSITION_AFTER_HOLD},
        ),
    ],
)
def test_closed_loop_scenarios(name, modes):
    assert check_scenario(name) == modes


@pytest.mark.slow
@pytest.mark.parametrize("name", scenario_names())
def test_closed_loop_every_scenario(name):
    assert check_scenario(name)


# ----------------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def benchmark_measurements() -> list[Measurements]:
    """The closed-loop measurements of the thesis' controller on the 2800 rpm benchmark (27 s)."""
    settings = ControllerSettings(
        trajectory=TrajectoryVariant.BENCHMARK_2800_RPM,
        reopening_feedforward=ReopeningFeedforwardVariant.PRESSURE,
    )
    return closed_loop(settings, 27.0)[1]


def perturbed(measurements, angle_offset=0.0, pump_pressure_factor=1.0, holds=(), faults=()):
    """The measurements with an angle offset and a scaled p_PA from sample 10000 on, AHI = 0 in the sample
    ranges ``holds``, and ``faults`` (sample, field index, value) written in."""
    rows = [list(m) for m in measurements]
    for k, row in enumerate(rows):
        if k >= 10000:
            row[0] += angle_offset
            row[3] *= pump_pressure_factor
        if any(start <= k < end for start, end in holds):
            row[6] = False
    for sample, index, value in faults:
        rows[sample][index] = value
    return [Measurements(*row) for row in rows]


VARIANTS = {
    **{
        f"position-{p.name}-{d.name}": {"position_controller": p, "discretisation": d}
        for p in PositionControllerVariant
        for d in DiscretisationVariant
    },
    **{
        f"pressure-{p.name}-reduced": {"pressure_controller": p, "pressure_gain_reduction": True}
        for p in PressureControllerVariant
    },
    "pressure-PI-exact": {
        "pressure_controller": PressureControllerVariant.GAIN_SCHEDULED_PI,
        "discretisation": DiscretisationVariant.EXACT,
    },
    "fff-delayed-opening-head-start": {
        "reopening_feedforward": ReopeningFeedforwardVariant.FLOW,
        "opening_delay": 0.05,
        "head_start_speed": 20.0,
    },
    "pff-linear": {
        "reopening_feedforward": ReopeningFeedforwardVariant.PRESSURE,
        "pressure_feedforward_square_root": False,
    },
    "passive-feedback-no-vff": {
        "passive_pressure_feedback": True,
        "velocity_feedforward": False,
        "pressure_feedback": False,
    },
    "no-leakage-compensation": {"leakage_compensation": False},
    "reference-pressure-feedback": {"reference_pressure_feedback": True},
    "compressibility-feedforward": {"compressibility_feedforward": True},
    "robust": {
        "reference_pressure_feedback": True,
        "compressibility_feedforward": True,
        "leakage_estimation": True,
        "reopening_feedforward": ReopeningFeedforwardVariant.FLOW,
    },
    "robust-flow-gain": {
        "reference_pressure_feedback": True,
        "compressibility_feedforward": True,
        "leakage_estimation": True,
        "flow_gain_estimation": True,
        "reopening_feedforward": ReopeningFeedforwardVariant.FLOW,
    },
    "flow-gain-speed-limit": {
        "flow_gain_estimation": True,
        "speed_limit": 150.0,
        "flow_gain_rate_limit": 0.1,
    },
    "time-based": {"time_based_switching": True, "t1": 14.0, "t2": 17.5, "t3": 19.0},
    "time-based-pff": {
        "time_based_switching": True,
        "reopening_feedforward": ReopeningFeedforwardVariant.PRESSURE,
    },
    "fixed-start": {"start_from_measured_angle": False, "start_angle": -0.25},
    "hold-angle-short-hold": {"hold_angle": 0.3, "static_hold_duration": 6.0},
    "open-loop": {"trajectory": TrajectoryVariant.OPEN_LOOP_STEPS, "open_loop_segment_duration": 3.0},
    "benchmark-1000rpm": {"trajectory": TrajectoryVariant.BENCHMARK_1000_RPM},
    "speed-limit": {"speed_limit": 50.0, "position_controller": PositionControllerVariant.PI_PHASE_MARGIN},
}


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_variants_on_replayed_measurements(name, benchmark_measurements):
    rows = replay(ControllerSettings(**VARIANTS[name]), benchmark_measurements)
    assert np.isfinite(np.asarray(rows, dtype=np.float64)).all()


@pytest.mark.parametrize(
    ("options", "perturbation", "reasons"),
    [
        # the angle never within 0.002 rad: the hold starts on the settled error after the timeout
        ({"hold_entry_timeout": 0.5}, {"angle_offset": 0.004}, {20}),
        # p_PA never within 2 bar of p_A: the POCVs reopen after the timeout
        ({"pressure_build_up_timeout": 0.2}, {"pump_pressure_factor": 0.8}, {21}),
        ({"leakage_estimation": True, "pressure_build_up_timeout": 0.2}, {"pump_pressure_factor": 0.8}, {21}),
        # the operator's AHI: a hold requested outside the trajectory's window, cancelled during the build-up
        ({"hold_request_from_trajectory": False}, {"holds": [(12000, 17000)]}, {1, 3}),
        ({"hold_request_from_trajectory": False}, {"holds": [(12000, 12500), (12600, 13000)]}, {1, 2, 5}),
        # sensor faults: SAFE from there on
        ({}, {"faults": [(15000, 2, float("nan"))]}, {12}),
        ({}, {"faults": [(5000, 0, 1.0)]}, {10}),
        ({"leakage_estimation": True}, {"faults": [(20000, 5, 1.0e4)]}, {15}),
        ({}, {"faults": [(0, 1, float("nan"))]}, {11}),
    ],
)
def test_fallbacks_and_faults(options, perturbation, reasons, benchmark_measurements):
    rows = replay(ControllerSettings(**options), perturbed(benchmark_measurements, **perturbation))
    assert reasons <= {int(row[5]) for row in rows}


@pytest.mark.parametrize("velocities", [False, True], ids=["angles", "angles-and-velocities"])
def test_user_trajectory(velocities, tmp_path, benchmark_measurements):
    times = np.linspace(0.0, 25.0, 26)
    angles = -0.2 + 0.15 * np.sin(times / 4.0)
    columns = [times, angles] + ([0.05 * np.cos(times / 4.0)] if velocities else [])
    path = tmp_path / "trajectory.csv"
    np.savetxt(path, np.column_stack(columns), delimiter=",", header="time, theta1", comments="")
    settings = ControllerSettings(trajectory=TrajectoryVariant.CSV_FILE, trajectory_file=str(path))
    plain = replay(settings, benchmark_measurements)
    with_pressure = replay(
        replace(settings, compressibility_feedforward=True, reference_pressure_feedback=True),
        benchmark_measurements,
    )
    assert np.array_equal(bits(plain)[:, 2], bits(with_pressure)[:, 2])  # the same reference angle
    assert any(row[16] != 0.0 for row in with_pressure)  # the compressibility feed-forward acts
    assert all(row[16] == 0.0 for row in plain)


# ----------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("saved_at", [1, 16000])
def test_saved_state_continues(saved_at, benchmark_measurements):
    """Saved after the first sample or in the reopening's flow feed-forward with the estimate learnt."""
    settings = ControllerSettings(
        leakage_estimation=True, reopening_feedforward=ReopeningFeedforwardVariant.FLOW
    )
    replay(settings, benchmark_measurements, saved_at)


def test_state_at_the_start_from_another_angle(benchmark_measurements):
    """A state saved after the first sample holds the measured start angle; a restore rebuilds it."""
    settings = ControllerSettings()
    moved = [m._replace(boom_angle=m.boom_angle + 0.02) for m in benchmark_measurements[:3000]]
    saver = Supervisor(settings)
    saver.step(moved[0])
    restored = Supervisor(settings)
    restored.load_state_vector(saver.state_vector())
    start_angle = restored.trajectory.start_angle
    assert start_angle == moved[0].boom_angle != Supervisor(settings).trajectory.start_angle
    assert_same_commands(
        [astuple(saver.step(m)) for m in moved[1:]], [astuple(restored.step(m)) for m in moved[1:]]
    )


def test_state_of_another_length_is_refused():
    supervisor = Supervisor()
    with pytest.raises(ControllerError, match="another version"):
        supervisor.load_state_vector(np.zeros(5))


def test_settings_are_refused_with_every_problem():
    settings = ControllerSettings(position_controller=9, speed_limit=-1.0)
    with pytest.raises(ControllerError, match=r"position_controller = 9 is not a known variant.*speed_limit"):
        Supervisor(settings)


def test_several_samples_in_one_call_report_each_mode_change(benchmark_measurements):
    """run() with the measurements held for 50 samples: every change in order, the commands as stepped."""
    settings = ControllerSettings()
    held = benchmark_measurements[::50]
    batched, stepped = Supervisor(settings), Supervisor(settings)
    previous, seen, reported = float(Mode.POSITION), [], 0
    for k, m in enumerate(held):
        batched.measurements[:] = m
        count = batched.run(50, previous)
        reported += count
        seen += [(k * 50 + int(row[0]), *(int(v) for v in row[1:])) for row in batched.changes[:count]]
        for sample in range(50):
            commands = stepped.step(m)
            if commands.mode != previous:
                assert seen and seen.pop(0) == (
                    k * 50 + sample,
                    int(previous),
                    commands.mode,
                    commands.mode_change_reason,
                )
                previous = float(commands.mode)
        assert np.array_equal(bits(batched.commands), bits(astuple(commands)))
    assert seen == []
    assert reported > 0  # the comparison above was not empty

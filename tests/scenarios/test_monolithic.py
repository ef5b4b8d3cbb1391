"""The co-simulation against the monolithic reference (crane_scenarios.monolithic), docs/validation.md.

The reference couples the same model modules in one ODE per 1 ms controller sample, integrated by scipy's
Radau at rtol 1e-8. The 1 ms Gauss-Seidel co-simulation of build/crane.ssp (built here from fmus/ by
build.py) must stay within 0.1 mm of cylinder position and 1 bar of p_A of it: on the whole of
`open-loop-validation` (40 s) and `position-1000rpm-p` (37 s), slow; and on the first 6 s of
`position-1000rpm-p` (rest, then the first move) and on the first 8 s of `benchmark` on a pump of volumetric
efficiency 0.9 with the flow gain estimate on, in the quick suite.

Also checked: the reference starts from the system file's own start values, the parameter mapping, the rest
state, the assembled Jacobian against central differences, and the reference's convergence (rtol 1e-8
against 1e-10).
"""

from __future__ import annotations

import numpy as np
import pytest

from crane_scenarios.monolithic import (
    ABSOLUTE_TOLERANCE,
    SYSTEM_START_VALUES,
    crane_setup,
    plant_jacobian,
    plant_rates,
    simulate_monolithic,
)
from crane_scenarios.scenario import load_scenario
from fmus.hydraulics.parameters import parameter_index
from fmus.mechanics import boom_dynamics
from master import simulate
from master.system_structure import load_system_structure

pytestmark = pytest.mark.duration(seconds=100)  # a scheduling hint (tests/conftest.py)

POSITION_TOLERANCE = 0.1e-3  # [m] docs/validation.md
PRESSURE_TOLERANCE = 1.0e5  # [Pa] docs/validation.md


def deviations(cosimulation, reference) -> tuple[float, float]:
    """Largest |x_cosim - x_ref| [m] and |p_A,cosim - p_A,ref| [Pa] at the co-simulation's times."""
    time = cosimulation.column("time")
    rows = np.rint(time / 1e-3).astype(int)
    assert np.allclose(reference.time[rows], time, rtol=0.0, atol=1e-12)
    position = np.abs(
        cosimulation.column("mechanics.cylinder_position")
        - reference.column("mechanics.cylinder_position")[rows]
    )
    pressure = np.abs(
        cosimulation.column("hydraulics.pressure_A") - reference.column("hydraulics.pressure_A")[rows]
    )
    return float(position.max()), float(pressure.max())


def mode_changes(time: np.ndarray, modes: np.ndarray) -> list[tuple[float, int]]:
    changed = np.nonzero(np.diff(modes))[0] + 1
    return [(round(float(time[k]), 6), int(modes[k])) for k in changed]


# --- start values and parameters ---------------------------------------------------------------------


def test_start_values_are_the_system_files(crane_system):
    structure = load_system_structure(crane_system)
    bindings = {
        f"{component.name}.{name}": value.value
        for component in structure.components
        for name, value in component.parameters.items()
    }
    assert set(bindings) == set(SYSTEM_START_VALUES)
    for label, value in SYSTEM_START_VALUES.items():
        if isinstance(value, float):
            assert bindings[label] == pytest.approx(value, rel=1e-12)
        else:
            assert bindings[label] == value


def test_parameters_map_onto_the_packages():
    setup = crane_setup(
        {
            "controller.trajectory": "3",  # text, as the master accepts it
            "controller.pressure_feedback": "false",
            "controller.pressure_feedback_gain": 1e-6,
            "controller.pressure_max": 2e7,
            "controller.active_holding": False,
            "hydraulics.hose_volume_A": "5e-4",
            "hydraulics.maximum_substep": 1.0e-3,  # the FMU's own default: what the reference assumes
            "mechanics.gravity": 9.7,
            "mechanics.pivot_to_rod_eye": 0.566,
            "mechanics.initial_boom_angle": -0.2,
        }
    )
    settings = setup.controller_settings
    assert settings.trajectory == 3 and settings.pressure_feedback is False
    assert settings.pressure_feedback_gain == 1e-6
    assert settings.pressure_range[1] == 2e7
    assert setup.active_holding is False
    assert setup.hydraulic_parameters[parameter_index("hose_volume_A")] == 5e-4
    assert setup.boom_parameters.gravity == 9.7
    assert setup.boom_parameters.geometry.pivot_to_rod_eye == 0.566
    assert setup.plant_state[7] == -0.2
    for bad, message in (
        ({"controller.no_such_setting": 1}, "controller.no_such_setting"),
        ({"hydraulics.pump_displacement": "much"}, "hydraulics.pump_displacement"),
        ({"controller.trajectory": 1.5}, "controller.trajectory"),
        ({"hydraulics.pump_displacement": 1.0}, "pump_displacement"),  # outside its range
        ({"hydraulics.motor_input_delay": 0.01}, "motor_input_delay"),
        ({"hydraulics.maximum_substep": 1e-4}, "maximum_substep = 0.0001: the hydraulics FMU's integrator"),
    ):
        with pytest.raises(ValueError, match=message):
            crane_setup(bad)


def test_the_start_is_at_rest():
    """The rest state of build/crane.ssp is an equilibrium of the ODE (the motor replaces the leakage)."""
    setup = crane_setup()
    constants = boom_dynamics.kernel_constants(setup.boom_parameters)
    rates = plant_rates(setup.plant_state, setup.motor_speed, 1.0, setup.hydraulic_parameters, constants)
    assert np.max(np.abs(rates[:6])) < 1e-3  # Pa/s (1e-8 bar/s)
    assert np.max(np.abs(rates[7:])) < 1e-12  # rad/s, rad/s^2
    assert setup.plant_state[0] * 0.0033 - setup.plant_state[1] * 0.0024 == pytest.approx(
        SYSTEM_START_VALUES["hydraulics.initial_cylinder_force"], rel=1e-12
    )


def test_the_jacobian_matches_central_differences():
    """At a state where every valve passes oil, the spool is half-way and the boom moves (no kinks)."""
    setup = crane_setup()
    parameters = setup.hydraulic_parameters
    constants = boom_dynamics.kernel_constants(setup.boom_parameters)
    state = setup.plant_state.copy()
    state[2] += 5e5  # p_PA above p_A
    state[3] -= 1e5  # p_PB below p_B
    state[5] -= 2e5  # pilot volume below p_A
    state[6] = 0.8  # spool
    state[8] += 2e-6  # spring deflected
    state[9], state[10] = 0.03, 2e-3  # boom moving, outside the friction band
    speed = 60.0
    analytic = plant_jacobian(state, speed, 1.0, parameters, constants)
    steps = np.array([1e-2] * 6 + [1e-6, 1e-7, 1e-10, 1e-7, 1e-6])
    numeric = np.zeros_like(analytic)
    for column, step in enumerate(steps):
        upper, lower = state.copy(), state.copy()
        upper[column] += step
        lower[column] -= step
        numeric[:, column] = (
            plant_rates(upper, speed, 1.0, parameters, constants)
            - plant_rates(lower, speed, 1.0, parameters, constants)
        ) / (2 * step)
    scale = np.max(np.abs(numeric), axis=1, keepdims=True)
    assert np.max(np.abs(analytic - numeric) / scale) < 1e-5


def test_the_reference_is_converged():
    """rtol 1e-8 (the reference) against 1e-10 with 100 times smaller atol, on open-loop motor speed steps
    of +-50 rpm every 0.25 s (each rings the hydro-mechanical resonance)."""
    parameters = {"controller.trajectory": 3, "controller.open_loop_segment_duration": 0.25}
    reference = simulate_monolithic(parameters, stop_time=1.0)
    tighter = simulate_monolithic(
        parameters,
        stop_time=1.0,
        relative_tolerance=1e-10,
        absolute_tolerance=ABSOLUTE_TOLERANCE / 100,
    )
    position = reference.column("mechanics.cylinder_position") - tighter.column("mechanics.cylinder_position")
    pressure = reference.column("hydraulics.pressure_A") - tighter.column("hydraulics.pressure_A")
    assert np.ptp(reference.column("hydraulics.pressure_A")) > 2e5  # the steps moved the pressure
    assert np.max(np.abs(position)) < 1e-9  # m: 1e-5 of the co-simulation tolerance
    assert np.max(np.abs(pressure)) < 1.0  # Pa: 1e-5 of the co-simulation tolerance


# --- the co-simulation against the reference -----------------------------------------------------------


def test_the_start_of_position_1000rpm_p(crane_system):
    """At rest to the last bit for 4 s (the controller commands the leakage speed), then the first move."""
    scenario = load_scenario("position-1000rpm-p")
    stop = 6.0
    reference = simulate_monolithic(scenario.parameters, stop_time=stop)
    cosimulation = simulate(crane_system, stop_time=stop, parameters=scenario.parameters, progress=False)
    assert cosimulation.status == "completed"
    position = reference.column("mechanics.cylinder_position")
    assert np.ptp(position[:3000]) == 0.0
    assert np.ptp(position) > 50e-3  # the boom moved
    position, pressure = deviations(cosimulation, reference)
    assert position < POSITION_TOLERANCE
    assert pressure < PRESSURE_TOLERANCE


CLOCK_POSITION_TOLERANCE = 0.15e-3
"""[m] how far the two cylinder position references may part where the trajectory rate follows the flow gain
estimate: the trajectory's clock integrates r, and r the estimate read from each run's own signals, which
differ by the coupling error (measured 0.107 mm on the move up at eta_p = 0.9)."""


def test_the_benchmarks_move_up_on_a_pump_delivering_less(crane_system):
    """The benchmark's first 8 s (rest, the move up at 2800 rpm) on a pump of volumetric efficiency 0.9, with
    the flow gain estimate and so the trajectory rate: the two references part by at most
    CLOCK_POSITION_TOLERANCE, the positions by at most that plus the nominal runs' tolerance (measured
    0.212 mm), the pressures within the nominal runs' tolerance, and the reference's g_raise has learnt the
    pump's 0.9 to 2 % (docs/controller.md: 2 % of a 10 % error in 0.4 s of the move)."""
    scenario = load_scenario("benchmark")
    parameters = {
        **scenario.parameters,
        "controller.flow_gain_estimation": True,
        "hydraulics.pump_volumetric_efficiency": 0.9,
    }
    stop = 8.0
    reference = simulate_monolithic(parameters, stop_time=stop)
    cosimulation = simulate(crane_system, stop_time=stop, parameters=parameters, progress=False)
    assert cosimulation.status == "completed"
    position, pressure = deviations(cosimulation, reference)
    rows = np.rint(cosimulation.column("time") / 1e-3).astype(int)
    label = "controller.cylinder_position_reference"
    references = np.abs(cosimulation.column(label) - reference.column(label)[rows])[1:]  # row 0: start values
    assert np.max(references) < CLOCK_POSITION_TOLERANCE
    assert position < POSITION_TOLERANCE + CLOCK_POSITION_TOLERANCE
    assert pressure < PRESSURE_TOLERANCE
    raising = reference.column("controller.estimated_flow_gain_raising")
    assert raising[0] == 1.0
    assert raising[-1] == pytest.approx(0.9, rel=0.02)
    assert np.all(reference.column("controller.estimated_flow_gain_lowering") == 1.0)  # never lowered


@pytest.mark.slow
@pytest.mark.parametrize("name", ["open-loop-validation", "position-1000rpm-p"])
def test_the_1ms_cosimulation_follows_the_monolithic_reference(crane_system, name):
    scenario = load_scenario(name)
    reference = simulate_monolithic(scenario.parameters, stop_time=scenario.stop_time)
    cosimulation = simulate(
        crane_system, stop_time=scenario.stop_time, parameters=scenario.parameters, progress=False
    )
    assert cosimulation.status == "completed"
    position, pressure = deviations(cosimulation, reference)
    assert position < POSITION_TOLERANCE
    assert pressure < PRESSURE_TOLERANCE
    # the controller passes through the same modes, switching within a sample of the reference (the master's
    # row k shows the commands computed at t_(k-1); row 0 the controller's start values)
    reference_changes = mode_changes(reference.time[1:], reference.column("controller.mode")[:-1])
    cosimulation_changes = mode_changes(
        cosimulation.column("time")[1:], cosimulation.column("controller.mode")[1:]
    )
    assert [mode for _, mode in reference_changes] == [mode for _, mode in cosimulation_changes]
    for (reference_time, _), (cosimulation_time, _) in zip(
        reference_changes, cosimulation_changes, strict=True
    ):
        assert abs(reference_time - cosimulation_time) <= 1.001e-3

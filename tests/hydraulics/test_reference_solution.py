"""The compiled SDIRK2 model against a tight scipy Radau solution of the same equations.

Both integrate the same circuit (fmus.hydraulics.circuit.state_derivative, the same motor motion
table and
the same energy powers) with the same inputs: a speed reference held over each 1 ms step, the POCV command,
and a prescribed piston motion x(t) = x_k + xdot_k (t - t_k). Radau restarts at every communication step
with rtol = 1e-10. The scenario has motor speed steps of +-50 rpm and +-2800 rpm and a POCV closing and
reopening.

Tolerances (docs/hydraulics.md, accuracy and tests): cylinder force within 0.5 % of its range over the run,
every pressure within 0.2 bar.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from fmus.hydraulics import OUTPUT_NAMES, HydraulicsModel, circuit, energy
from fmus.hydraulics.equilibrium import equilibrium_state
from fmus.hydraulics.motor import (
    MAXIMUM_SEGMENTS,
    SEGMENT_COLUMNS,
    motor_speed_at,
    motor_state_at,
    plan_motor_motion,
)
from fmus.hydraulics.parameters import parameter_array
from fmus.hydraulics.seal_friction import rod_force
from fmus.hydraulics.simulation import ENERGY_OFFSET, MOTOR_ACCELERATION, MOTOR_SPEED

STEP = 1.0e-3
RPM = 2.0 * math.pi / 60.0
LAG = 0.02  # [s] the prescribed piston speed follows the pump flow of the reference with this lag
PISTON_AREA = 0.0033
DISPLACEMENT = 1.6e-6
START_POSITION = 0.25
# (time [s], speed reference [rad/s] from then on); None keeps the rest speed
REFERENCE_STEPS = [
    (0.0, None),
    (0.05, 50 * RPM),
    (0.25, -50 * RPM),
    (0.45, 0.0),
    (0.9, 2800 * RPM),
    (1.05, -2800 * RPM),
    (1.2, 0.0),
]
POCV_CLOSED = (0.5, 0.8)
DURATION = 1.4


def scenario_inputs(rest_speed: float):
    """Per-step inputs (reference, POCV open, x_k, xdot_k) with a prescribed piston motion."""
    steps = round(DURATION / STEP)
    references = np.empty(steps)
    for k in range(steps):
        t = k * STEP
        value = rest_speed
        for start, reference in REFERENCE_STEPS:
            if t >= start - 1e-12:
                value = rest_speed if reference is None else reference
        references[k] = value
    # piston speed: the reference's pump flow through a first-order lag (exact for the piecewise reference)
    velocities = np.empty(steps)
    positions = np.empty(steps)
    lagged = 0.0  # lag state starts at rest (rest_speed only replaces leakage)
    position = START_POSITION
    decay = math.exp(-STEP / LAG)
    for k in range(steps):
        velocities[k] = DISPLACEMENT * lagged / PISTON_AREA
        positions[k] = position
        position += velocities[k] * STEP
        target = references[k] if abs(references[k]) > 2 * abs(rest_speed) else 0.0
        lagged = target + (lagged - target) * decay
    open_command = np.array([not (POCV_CLOSED[0] <= k * STEP < POCV_CLOSED[1]) for k in range(steps)])
    return references, open_command, positions, velocities


def run_model(initial, inputs):
    model = HydraulicsModel(initial=initial)
    references, open_command, positions, velocities = inputs
    outputs = np.empty((len(references), len(OUTPUT_NAMES)))
    for k in range(len(references)):
        outputs[k] = model.step(STEP, references[k], bool(open_command[k]), positions[k], velocities[k])
    return outputs


def run_radau(parameters, initial, inputs):
    references, open_command, positions, velocities = inputs
    size = circuit.STATE_COUNT
    y = np.concatenate([initial[:size], initial[ENERGY_OFFSET : ENERGY_OFFSET + energy.ENERGY_COUNT]])
    speed, acceleration = initial[MOTOR_SPEED], initial[MOTOR_ACCELERATION]
    segments = np.zeros((MAXIMUM_SEGMENTS, SEGMENT_COLUMNS))
    derivative = np.zeros(size)
    jacobian = np.zeros((size, size))
    capacitance = np.zeros(6)
    slope = np.zeros(6)
    atol = np.array([1e-3] * 6 + [1e-12] + [1e-9] * energy.ENERGY_COUNT)
    results = np.empty((len(references), 6 + energy.ENERGY_COUNT))
    for k in range(len(references)):
        start = k * STEP
        count = plan_motor_motion(
            speed,
            acceleration,
            start,
            start + STEP,
            np.array([start]),
            np.array([references[k]]),
            1,
            parameters,
            segments,
        )
        command = 1.0 if open_command[k] else 0.0
        position0, velocity = positions[k], velocities[k]

        def rhs(
            t,
            state,
            segments=segments,
            count=count,
            command=command,
            position0=position0,
            velocity=velocity,
            start=start,
        ):
            omega = motor_speed_at(segments, count, t, parameters)
            position = position0 + velocity * (t - start)
            circuit.state_derivative(
                state[:size],
                omega,
                position,
                velocity,
                command,
                parameters,
                derivative,
                jacobian,
                False,
                capacitance,
                slope,
            )
            shaft, power_A, power_B = energy.powers(state[:size], omega, parameters)
            return np.concatenate([derivative, [max(shaft, 0.0), max(-shaft, 0.0), power_A, power_B]])

        def jac(
            t,
            state,
            segments=segments,
            count=count,
            command=command,
            position0=position0,
            velocity=velocity,
            start=start,
        ):
            omega = motor_speed_at(segments, count, t, parameters)
            position = position0 + velocity * (t - start)
            circuit.state_derivative(
                state[:size],
                omega,
                position,
                velocity,
                command,
                parameters,
                derivative,
                jacobian,
                True,
                capacitance,
                slope,
            )
            full = np.zeros((len(state), len(state)))
            full[:size, :size] = jacobian
            return full

        solution = solve_ivp(rhs, (start, start + STEP), y, method="Radau", rtol=1e-10, atol=atol, jac=jac)
        assert solution.success, solution.message
        y = solution.y[:, -1]
        speed, acceleration = motor_state_at(segments, count, start + STEP, parameters)
        # the force on the rod: eq 4.28 less the seals' friction at the step's input velocity
        results[k, 0] = rod_force(velocity, y[circuit.PRESSURE_A], y[circuit.PRESSURE_B], parameters)
        results[k, 1:6] = y[:5]
        results[k, 6:] = y[size:]
    return results


def test_sdirk2_matches_radau_on_steps_and_pocv_switching():
    parameters = parameter_array()
    initial = equilibrium_state(parameters, 75.0e5 * 0.0033 - 3.0e5 * 0.0024, START_POSITION, 3.0e5)
    inputs = scenario_inputs(initial[MOTOR_SPEED])
    model = run_model(initial, inputs)
    reference = run_radau(parameters, initial, inputs)
    # the scenario exercises what it claims: large pressure swings, a POCV hold and both speed levels
    assert np.ptp(reference[:, 1]) > 30.0e5
    assert np.abs(model[:, OUTPUT_NAMES.index("motor_speed")]).max() > 2700 * RPM
    force_range = np.ptp(reference[:, 0])
    force_error = np.abs(model[:, 0] - reference[:, 0]).max()
    pressure_error = np.abs(model[:, 1:6] - reference[:, 1:6]).max(axis=0)
    print(f"force range {force_range:.1f} N, max error {force_error:.3f} N ({force_error / force_range:.2e})")
    print("pressure errors [bar]", pressure_error / 1e5)
    assert force_error <= 0.005 * force_range
    assert np.all(pressure_error <= 0.2e5)
    # energy integrals: same quadrature of the same powers, within 0.1 % of the largest
    first_energy = OUTPUT_NAMES.index("motor_energy_delivered")
    energies = model[:, first_energy : first_energy + energy.ENERGY_COUNT]
    energy_error = np.abs(energies - reference[:, 6:]).max(axis=0)
    print("energies [J]", reference[-1, 6:], "errors", energy_error)
    assert np.all(energy_error <= 1e-3 * np.abs(reference[:, 6:]).max())

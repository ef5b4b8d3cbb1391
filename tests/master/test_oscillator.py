"""The master on a two-FMU system with known solutions: a mass-spring-damper plant under sampled PD control.

The plant FMU integrates its step exactly for a force held over the step, and the controller holds its force
over the step, so the co-simulation is an exact sampled-data system whose recurrence is known for each
coupling; it is computed here independently, with scipy.signal.cont2discrete. The continuous closed loop
(scipy Radau) is the limit for small steps: the co-simulation must converge to it at first order.

System (examples/oscillator, parameters from the SSP's parameter binding):
    m x'' + c x' + k x = u,   u = kp (r - x) - kd x',   m = 1 kg, k = 100 N/m, c = 0.5 N s/m,
    kp = 50 N/m, kd = 5 N s/m, r = 0.05 m (bound in the SSD), x(0) = 0.1 m.

Each test runs twice: on the example's FMI 2.0 FMUs and on their FMI 3.0 editions (tests/master/fmus,
pythonfmu3) in a system of the same connections and binding.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import cont2discrete

from crane_build.examples import OSCILLATOR_CONNECTIONS
from master import simulate

MASS, STIFFNESS, DAMPING, X0 = 1.0, 100.0, 0.5, 0.1
GAIN_P, GAIN_D, REFERENCE = 50.0, 5.0, 0.05
STOP_TIME = 5.0


@pytest.fixture(params=["fmi2", "fmi3"])
def oscillator_system(request, example_fmus, fmi3_fmus, write_system) -> Path:
    """The oscillator system: the example's .ssp (FMI 2.0), or the same system of the FMI 3.0 FMUs."""
    if request.param == "fmi2":
        return example_fmus["ssp"]
    components = {"controller": fmi3_fmus["controller"], "plant": fmi3_fmus["plant"]}
    return write_system(
        components, OSCILLATOR_CONNECTIONS, parameters={"controller": {"position_reference": REFERENCE}}
    )


def sampled_recurrence(step_size: float, steps: int, policy: str) -> np.ndarray:
    """Positions x_k of the sampled-data loop. ``policy`` says which force acts during step k:
    ``current`` PD(s_k); ``previous`` PD(s_(k-1)) with 0 at k = 0 (Jacobi); ``current-after-first`` 0 at
    k = 0, then PD(s_k) (Gauss-Seidel with the plant first)."""
    a = np.array([[0.0, 1.0], [-STIFFNESS / MASS, -DAMPING / MASS]])
    b = np.array([[0.0], [1.0 / MASS]])
    phi, gamma, *_ = cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), step_size, method="zoh")
    gamma = gamma[:, 0]

    def pd(state: np.ndarray) -> float:
        return GAIN_P * (REFERENCE - state[0]) - GAIN_D * state[1]

    states = [np.array([X0, 0.0])]
    for k in range(steps):
        if policy == "current":
            force = pd(states[k])
        elif policy == "previous":
            force = 0.0 if k == 0 else pd(states[k - 1])
        else:
            force = 0.0 if k == 0 else pd(states[k])
        states.append(phi @ states[k] + gamma * force)
    return np.array(states)[:, 0]


def continuous_solution(times: np.ndarray) -> np.ndarray:
    """x(t) of the continuous closed loop, analytically: s(t) = s_ss + V exp(Lambda t) V^-1 (s0 - s_ss)."""
    closed_loop = np.array([[0.0, 1.0], [-(STIFFNESS + GAIN_P) / MASS, -(DAMPING + GAIN_D) / MASS]])
    eigenvalues, vectors = np.linalg.eig(closed_loop)
    steady = GAIN_P * REFERENCE / (STIFFNESS + GAIN_P)
    modal = np.linalg.solve(vectors, np.array([X0 - steady, 0.0]))
    return steady + np.real(np.exp(np.outer(times, eigenvalues)) @ (vectors[0] * modal))


def test_continuous_solution_agrees_with_radau():
    """The analytic reference itself, against scipy's Radau at tight tolerance."""

    def rhs(_t: float, s: np.ndarray) -> list[float]:
        force = GAIN_P * (REFERENCE - s[0]) - GAIN_D * s[1]
        return [s[1], (force - STIFFNESS * s[0] - DAMPING * s[1]) / MASS]

    times = np.linspace(0.0, 2.0, 21)
    radau = solve_ivp(rhs, (0.0, 2.0), [X0, 0.0], method="Radau", rtol=1e-11, atol=1e-13, t_eval=times)
    np.testing.assert_allclose(continuous_solution(times), radau.y[0], rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    ("coupling", "order", "policy"),
    [
        ("gauss-seidel", None, "current"),  # SSD order: controller, then plant
        ("gauss-seidel", ["plant", "controller"], "current-after-first"),
        ("jacobi", None, "previous"),
    ],
)
def test_cosimulation_is_the_exact_sampled_data_recurrence(oscillator_system, coupling, order, policy):
    result = simulate(oscillator_system, stop_time=STOP_TIME, coupling=coupling, order=order, progress=False)
    assert result.status == "completed"
    steps = round(STOP_TIME / 1e-3)
    assert result.summary["steps"] == steps
    expected = sampled_recurrence(1e-3, steps, policy)
    np.testing.assert_allclose(result.column("time"), np.arange(steps + 1) * 1e-3, rtol=0, atol=0)
    # Same arithmetic up to the rounding of two matrix exponentials: 1e-12 m on positions of 0.1 m.
    np.testing.assert_allclose(result.column("plant.position"), expected, rtol=0, atol=1e-12)


def test_parameter_binding_sets_the_steady_state(oscillator_system):
    """r = 0.05 m comes from the SSD binding; the static balance is k x = kp (r - x)."""
    result = simulate(oscillator_system, stop_time=20.0, progress=False)
    steady_state = GAIN_P * REFERENCE / (STIFFNESS + GAIN_P)
    assert result.column("plant.position")[-1] == pytest.approx(steady_state, abs=1e-6)


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_cosimulation_converges_to_the_continuous_loop_at_first_order(oscillator_system, coupling):
    errors = []
    for step_size in (2e-3, 1e-3, 5e-4):
        result = simulate(
            oscillator_system, stop_time=2.0, step_size=step_size, coupling=coupling, progress=False
        )
        times = result.column("time")
        errors.append(np.max(np.abs(result.column("plant.position") - continuous_solution(times))))
    # The sampled loop lags the continuous one by about h/2 (Gauss-Seidel) or 3h/2 (Jacobi): first order.
    # Measured at h = 1 ms: 0.22 mm (Gauss-Seidel) and 0.61 mm (Jacobi) on a 50 mm swing.
    assert errors[1] < (8e-4 if coupling == "jacobi" else 3e-4)
    for coarse, fine in itertools.pairwise(errors):
        assert 1.9 < coarse / fine < 2.1, errors

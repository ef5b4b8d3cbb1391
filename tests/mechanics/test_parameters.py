"""Appendix A/B constants and the linearisation constants of appendix G, against the model notes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from crane_mechanics import BoomParameters, static_cylinder_force, static_spring_angle
from crane_mechanics.boom_dynamics import kernel_constants, state_derivative
from crane_mechanics.inertia import gravity_vector, inertia_coefficients, inertia_matrix
from crane_mechanics.parameters import BeamDimensions

THESIS = BoomParameters()
PISTON_AREA = 0.0033  # A_p [m^2], appendix A
THETA10 = -0.3  # linearisation point [rad], section 6.4
THETA_DOT10 = 6.06e-3  # [rad/s], section 6.4


def relative(value: float, expected: float) -> float:
    return abs(value - expected) / abs(expected)


def test_masses_centre_of_mass_and_inertias() -> None:
    beam = BeamDimensions()
    for value, expected in zip(beam.masses(), (1.557, 75.65, 4.820, 320.0), strict=True):
        assert relative(value, expected) < 5e-4
    assert relative(beam.link1_center_of_mass(), 1.6576) < 1e-4
    assert relative(beam.link1_inertia_about_pivot(), 288.96) < 1e-4
    assert relative(beam.link2_inertia_about_pivot(), 3961.9) < 1e-4
    assert beam.spring_point_distance == pytest.approx(3.385, abs=1e-12)


def test_thesis_inertia_matrix_d0() -> None:
    d0 = inertia_matrix(0.0, inertia_coefficients(THESIS))
    # appendix A: 8526 / 4116 / 3968 (model notes: 8528.6 / 4116.4 / 3967.9), within 0.1 %
    assert relative(d0[0, 0], 8526.0) < 1e-3
    assert relative(d0[0, 1], 4116.0) < 1e-3
    assert d0[1, 0] == d0[0, 1]
    assert relative(d0[1, 1], 3968.0) < 1e-3
    inverse = np.linalg.inv(d0)
    # model notes: d_a, d_b = d_c, d_d = 2.3494e-4, -2.4370e-4, 5.048e-4 (appendix A's 5.048e-5 is a typo)
    assert relative(inverse[0, 0], 2.3494e-4) < 1e-3
    assert relative(inverse[0, 1], -2.4370e-4) < 1e-3
    assert relative(inverse[1, 1], 5.048e-4) < 1e-3


def test_physical_inertia_removes_the_double_count() -> None:
    thesis = inertia_matrix(0.0, inertia_coefficients(THESIS))
    physical_parameters = dataclasses.replace(THESIS, inertia_model="physical")
    physical = inertia_matrix(0.0, inertia_coefficients(physical_parameters))
    # d11 is the inertia about A of the boom turning rigidly (theta2_dot = 0). Eq 2.1: I_tot = 4251 kg m^2.
    # The thesis' matrix counts it twice (model notes item 13); the physical one once, 1.6 % above I_tot
    # because l_cm2 = 0.135 m puts the stack 0.0275 m further out than eq B.12 does.
    assert relative(thesis[0, 0], 2 * 4251.0) < 5e-3
    assert relative(physical[0, 0], 4251.0) < 2e-2
    assert np.all(np.linalg.eigvalsh(physical) > 0.0)


def test_gravity_linearisation_constants() -> None:
    c = kernel_constants(THESIS)
    step = 1e-7

    def phi(theta1: float, theta2: float) -> np.ndarray:
        return np.array(gravity_vector(theta1, theta2, c[9], c[10], c[11]))

    k_phi1 = (phi(THETA10 + step, 0.0)[0] - phi(THETA10 - step, 0.0)[0]) / (2 * step)
    k_phi2 = (phi(THETA10 + step, 0.0)[1] - phi(THETA10 - step, 0.0)[1]) / (2 * step)
    k_phi3 = (phi(THETA10, step)[1] - phi(THETA10, -step)[1]) / (2 * step)
    # model notes: K_phi1 = 3686.5, K_phi2 = 127.1, K_phi3 = 3.0e7 (with g = 9.81)
    assert relative(k_phi1, 3686.5) < 1e-3
    assert relative(k_phi2, 127.1) < 1e-3
    assert relative(k_phi3, 3.0e7) < 1e-3


def test_torque_linearisation_constants() -> None:
    geometry = THESIS.geometry
    pressure = 75.2e5  # p_A0 [Pa], p_B = 0

    def torque(theta1: float, p_a: float) -> float:
        return p_a * PISTON_AREA * float(geometry.position_per_angle(theta1))

    step = 1e-7
    k_tau1 = (torque(THETA10 + step, pressure) - torque(THETA10 - step, pressure)) / (2 * step)
    k_tau2 = torque(THETA10, 1.0)
    # model notes: K_tau1 = 7950 N m/rad, K_tau2 = 0.00168 N m/Pa (thesis 7988 and 0.0017)
    assert relative(k_tau1, 7950.0) < 1e-3
    assert relative(k_tau2, 0.00168) < 3e-3


def test_static_spring_deflection() -> None:
    theta20 = static_spring_angle(THETA10, THESIS)
    assert relative(theta20, -1.37e-5) < 5e-3  # model notes; thesis -1.34e-5
    c = kernel_constants(THESIS)
    assert abs(gravity_vector(THETA10, theta20, c[9], c[10], c[11])[1]) < 1e-9


def test_static_force_at_the_linearisation_point() -> None:
    # Rising slowly at theta_dot_10: p_A0 = 75.1 bar (model notes; thesis 75.2 bar), within 1 %
    moving = static_cylinder_force(THETA10, THESIS, THETA_DOT10)
    assert relative(moving / PISTON_AREA, 75.1e5) < 1e-2
    # At rest the friction band gives no torque: gravity alone, 70.8 bar
    holding = static_cylinder_force(THETA10, THESIS)
    assert relative(holding / PISTON_AREA, 70.82e5) < 1e-3


@pytest.mark.parametrize("model", ["thesis", "physical"])
def test_static_force_holds_the_boom_at_rest(model: str) -> None:
    parameters = dataclasses.replace(THESIS, inertia_model=model)
    c = kernel_constants(parameters)
    for theta1 in (-0.35, -0.3, 0.0, 0.3, 0.5):
        state = np.array([theta1, static_spring_angle(theta1, parameters), 0.0, 0.0])
        derivative = state_derivative(state, static_cylinder_force(theta1, parameters), c)
        assert np.max(np.abs(derivative)) < 1e-12


def test_thesis_defaults_are_valid_and_bad_values_are_named() -> None:
    assert THESIS.problems() == []
    bad = dataclasses.replace(THESIS, link1_mass=-1.0, spring_stiffness=0.0, inertia_model="rigid")
    problems = " | ".join(bad.problems())
    assert "link1_mass" in problems and "spring_stiffness" in problems and "inertia_model" in problems

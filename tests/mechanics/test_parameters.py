"""Appendix A/B constants and the linearisation constants of appendix G, against the model notes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fmus.mechanics import BoomParameters, static_cylinder_force, static_spring_angle
from fmus.mechanics.boom_dynamics import kernel_constants, state_derivative
from fmus.mechanics.inertia import gravity_vector, inertia_coefficients, inertia_matrix
from fmus.mechanics.parameters import BeamDimensions
from tests.mechanics.ballast import (
    L3,
    M3,
    STACK_BEYOND_SPRING_POINT,
    STACK_HEIGHT,
    STACK_RADIUS,
    expected_link2_center_of_mass,
    extra_holding_force,
)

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
    # Rising slowly at theta_dot_10: p_A0 = 75.1 bar (model notes; thesis 75.2 bar), within 1 %, with the
    # cylinder seals' 256.2 N there (100 N + 2 N/bar (75.1 + 3) bar, fmus/common/seal_friction.py) on top
    # of the force on the rod, which meets the pivot's share of eq 4.32
    moving = static_cylinder_force(THETA10, THESIS, THETA_DOT10) + 256.2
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


# ----------------------------------------------------------------------------------------------------------
# The ballast stack M4 (eq B.5) and the link-2 parameters it sets (eq B.3, B.8-B.12)
# ----------------------------------------------------------------------------------------------------------
def test_thesis_ballast_gives_exactly_the_default_link2_parameters() -> None:
    derived = BeamDimensions().link2_parameters()
    assert BeamDimensions().ballast_mass == 320.0
    for name, value in derived.items():
        assert value == getattr(THESIS, name), name  # bit for bit
    assert BoomParameters.with_ballast() == THESIS
    assert BoomParameters.with_ballast(320.0) == THESIS
    # the model notes' values: m2 = M3 + M4 = 324.82 kg, I2 about A = 3961.9 kg m^2 (eq B.12)
    assert derived["link2_mass"] == pytest.approx(324.82, abs=5e-3)
    assert relative(derived["link2_inertia"], 3961.9) < 1e-5
    assert relative(derived["link2_centroidal_inertia"], 3.772) < 1e-4
    # eq B.8-B.10 in their printed form reproduce the tabulated l_cm2 (the code's form is exact at 320 kg)
    assert relative(expected_link2_center_of_mass(320.0), 0.135) < 1e-12
    assert relative(BeamDimensions().stack_center_height(), STACK_HEIGHT) < 1e-12
    assert STACK_HEIGHT == pytest.approx(0.0829, abs=1e-4)  # eq B.9 prints 0.08 m


@pytest.mark.parametrize("ballast", [0.0, 240.0, 400.0, 2000.0])
def test_ballast_changes_link2_by_the_appendix_b_formulas(ballast: float) -> None:
    change = ballast - 320.0
    parameters = BoomParameters.with_ballast(ballast)
    # eq B.5: the mass changes by the stack's change exactly (to the rounding of the sum, 1e-12 kg)
    assert parameters.link2_mass - THESIS.link2_mass == pytest.approx(change, abs=1e-12)
    # eq B.12: the stack is a point mass at l_1 - l_2 - l_3/2 = 3.4925 m from A; about D at l_3/2
    assert parameters.link2_inertia - THESIS.link2_inertia == pytest.approx(
        change * STACK_RADIUS**2, rel=1e-12, abs=1e-9
    )
    assert parameters.link2_centroidal_inertia - THESIS.link2_centroidal_inertia == pytest.approx(
        change * (L3 / 2) ** 2, rel=1e-12, abs=1e-12
    )
    # eq B.8-B.10: l_cm2 from 0.1075 m (beam end alone) to 0.1356 m (2000 kg)
    assert relative(parameters.link2_center_of_mass, expected_link2_center_of_mass(ballast)) < 1e-12
    unchanged = set(BoomParameters.__dataclass_fields__) - set(BeamDimensions().link2_parameters())
    for name in unchanged:
        assert getattr(parameters, name) == getattr(THESIS, name), name
    assert parameters.problems() == []


def test_ballast_at_the_ends_of_its_range_gives_a_valid_model() -> None:
    assert BoomParameters.with_ballast(0.0).link2_center_of_mass == pytest.approx(L3 / 2, rel=1e-12)
    assert BoomParameters.with_ballast(0.0).link2_mass == pytest.approx(M3, rel=1e-12)
    for ballast in (0.0, 2000.0):
        for model in ("thesis", "physical"):
            parameters = BoomParameters.with_ballast(ballast, inertia_model=model)
            assert np.all(np.linalg.eigvalsh(inertia_matrix(0.0, inertia_coefficients(parameters))) > 0.0)


def test_ballast_and_explicit_link2_parameters_are_never_combined() -> None:
    # a value equal to its default counts as not set: the ballast sets link 2
    derived = BoomParameters.with_ballast(
        400.0, link2_mass=THESIS.link2_mass, link2_inertia=THESIS.link2_inertia
    )
    assert derived == BoomParameters.with_ballast(400.0)
    # with the thesis' ballast the link-2 parameters are free, each as given
    free = BoomParameters.with_ballast(320.0, link2_mass=350.0)
    assert free == dataclasses.replace(THESIS, link2_mass=350.0)
    # both set: refused, naming both
    for name in ("link2_mass", "link2_center_of_mass", "link2_inertia", "link2_centroidal_inertia"):
        with pytest.raises(
            ValueError, match=rf"ballast_mass = 400.0 kg cannot be combined with {name} = 1.5"
        ):
            BoomParameters.with_ballast(400.0, **{name: 1.5})
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=r"ballast_mass = .* kg is not allowed; the range is \[0, inf\)"):
            BoomParameters.with_ballast(bad)


@pytest.mark.parametrize("model", ["thesis", "physical"])
def test_extra_ballast_raises_the_holding_force_by_its_weight(model: str) -> None:
    """80 kg more at the stack's centre S: its gravity moment about A over the lever arm dx/dtheta1.

    S lies |DS| = |(l_3/2, y_s)| = 0.13575 m beyond D along the link (eq B.8-B.10, the model's collinear
    approximation). The model agrees within 1.2e-6 (M3's share in l_cm2 and the spring deflection theta2,
    which the estimate leaves out); the tolerance is 1e-5 relative.
    """
    lever = float(THESIS.geometry.position_per_angle(THETA10))
    assert STACK_BEYOND_SPRING_POINT == pytest.approx(0.13575, abs=1e-5)
    for ballast in (240.0, 400.0):
        expected = extra_holding_force(ballast - 320.0, THETA10, lever)
        before = static_cylinder_force(THETA10, dataclasses.replace(THESIS, inertia_model=model))
        after = static_cylinder_force(THETA10, BoomParameters.with_ballast(ballast, inertia_model=model))
        assert relative(after - before, expected) < 1e-5

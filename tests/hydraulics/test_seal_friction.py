"""The cylinder's seal friction (fmus/common/seal_friction.py, fmus/hydraulics/seal_friction.py) against the
law written out here, at the cranes' operating points; the force both hydraulics give the rod; the pivot's
share of eq 4.32 (docs/mechanics.md, "Friction").

Written-out values with the defaults F_s0 = 100 N, k_A = k_B = 2e-5 N/Pa, v_band = 2.5e-4 m/s:
the pump-controlled crane moving at p_A = 75.1 bar, p_B = 3 bar: 100 + 150.2 + 6 = 256.2 N; the valve crane
at p_A = 102 bar, p_B = 37 bar (its rod-side back pressure): 100 + 204 + 74 = 378 N. Exact to rounding
(rel 1e-12): every value is a few multiplications.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.common import seal_friction
from fmus.common.boom_geometry import BoomGeometry
from fmus.hydraulics import seal_friction as hydraulics_seal
from fmus.hydraulics.equilibrium import equilibrium_state
from fmus.hydraulics.parameters import PARAMETERS, parameter_array
from fmus.hydraulics.simulation import HydraulicsModel, ValveHydraulicsModel
from fmus.mechanics.friction import friction_torque
from fmus.mechanics.parameters import (
    IDENTIFIED_COULOMB_TORQUE_NEGATIVE,
    IDENTIFIED_COULOMB_TORQUE_POSITIVE,
    BoomParameters,
)

BAR = 1.0e5
SPECS = {spec.name: spec for spec in PARAMETERS}


def written_out(velocity: float, pressure_A: float, pressure_B: float) -> float:
    """F_s with the defaults, spelled out: sign(v) (100 N + 2 N/bar p_A + 2 N/bar p_B), linear in the band."""
    coulomb = 100.0 + 2.0 * max(pressure_A, 0.0) / BAR + 2.0 * max(pressure_B, 0.0) / BAR
    if abs(velocity) >= 2.5e-4:
        return math.copysign(coulomb, velocity)
    return coulomb * velocity / 2.5e-4


@pytest.mark.parametrize(
    "velocity, pressure_A, pressure_B, expected",
    [
        (0.05, 75.1 * BAR, 3 * BAR, 256.2),  # the pump crane lifting
        (-0.05, 75.1 * BAR, 3 * BAR, -256.2),  # ... lowering
        (0.05, 102 * BAR, 37 * BAR, 378.0),  # the valve crane lifting against its back pressure
        (-0.03, 70 * BAR, 37 * BAR, -314.0),  # ... lowering
        (1.25e-4, 75.1 * BAR, 3 * BAR, 128.1),  # half way into the band: half the Coulomb force
        (0.0, 75.1 * BAR, 3 * BAR, 0.0),  # at rest: no force (the band's line passes through zero)
        (0.1, -0.5 * BAR, 3 * BAR, 106.0),  # a pressure below the atmosphere presses nothing
    ],
)
def test_the_seal_force_is_the_written_out_law(velocity, pressure_A, pressure_B, expected):
    parameters = parameter_array()
    force = hydraulics_seal.seal_friction_force(velocity, pressure_A, pressure_B, parameters)
    assert force == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert force == pytest.approx(written_out(velocity, pressure_A, pressure_B), rel=1e-12, abs=1e-12)
    power = hydraulics_seal.seal_friction_power(velocity, pressure_A, pressure_B, parameters)
    assert power == pytest.approx(expected * velocity, rel=1e-12, abs=1e-15)
    assert power >= 0.0
    rod = hydraulics_seal.rod_force(velocity, pressure_A, pressure_B, parameters)
    assert rod == pytest.approx(pressure_A * 0.0033 - pressure_B * 0.0024 - expected, rel=1e-12)


def test_the_band_is_continuous_at_its_edges_and_the_coefficients_zero_remove_the_term():
    parameters = parameter_array()
    for edge in (2.5e-4, -2.5e-4):
        inside = hydraulics_seal.seal_friction_force(edge * (1 - 1e-12), 80 * BAR, 3 * BAR, parameters)
        outside = hydraulics_seal.seal_friction_force(edge * (1 + 1e-12), 80 * BAR, 3 * BAR, parameters)
        assert inside == pytest.approx(outside, rel=1e-9)
    off = parameter_array(
        {"seal_friction_preload": 0.0, "seal_friction_coefficient_A": 0.0, "seal_friction_coefficient_B": 0.0}
    )
    assert hydraulics_seal.seal_friction_force(0.05, 80 * BAR, 30 * BAR, off) == 0.0


@pytest.mark.parametrize("name", [name for name in SPECS if name.startswith("seal_friction_")])
def test_a_seal_parameter_outside_its_range_is_refused_by_name(name):
    with pytest.raises(ValueError, match=name):
        parameter_array({name: SPECS[name].maximum * 2.0 + 1.0})


@pytest.mark.parametrize("model_class", [HydraulicsModel, ValveHydraulicsModel])
def test_both_cranes_give_the_rod_the_cylinder_force_less_the_seals_at_their_own_pressures(model_class):
    """One 1 ms step at rest in equilibrium, then moving at 2 cm/s: the output force is p_A A_p - p_B A_r
    less the written-out seal force at the output pressures and the step's input velocity."""
    line_supply = model_class.line_supply
    parameters = parameter_array({"line_supply": line_supply})
    model = model_class(None, equilibrium_state(parameters, 23370.0, 0.25, 3.0e5, True))
    for velocity in (0.0, 0.02, -0.02, 1.0e-4):
        outputs = dict(zip(model.output_names, model.step(1.0e-3, 0.0, True, 0.25, velocity), strict=True))
        pressure_A, pressure_B = outputs["pressure_A"], outputs["pressure_B"]
        seal = written_out(velocity, pressure_A, pressure_B)
        assert outputs["seal_friction_force"] == pytest.approx(seal, rel=1e-12, abs=1e-12)
        assert outputs["cylinder_force"] == pytest.approx(
            pressure_A * 0.0033 - pressure_B * 0.0024 - seal, rel=1e-12
        )


def test_a_step_books_the_seals_power_as_seal_friction_energy():
    """Moving at 2 cm/s for 1 ms with the pressures nearly constant: the energy is h F_s v within 1e-3 (the
    pressures change by well under 0.1 % in a step), and it is never negative."""
    parameters = parameter_array()
    model = HydraulicsModel(None, equilibrium_state(parameters, 23370.0, 0.25, 3.0e5, True))
    before = model.output("seal_friction_energy")
    model.step(1.0e-3, 0.0, True, 0.25, 0.02)
    expected = 1.0e-3 * written_out(0.02, model.output("pressure_A"), model.output("pressure_B")) * 0.02
    assert model.output("seal_friction_energy") - before == pytest.approx(expected, rel=1e-3)
    lowering = model.output("seal_friction_energy")
    model.step(1.0e-3, 0.0, True, 0.25 + 2e-5, -0.02)
    assert model.output("seal_friction_energy") > lowering


def test_the_pivot_keeps_the_thesis_coulomb_torque_less_the_seals_part_at_the_identification_point():
    """At theta10 = -0.3 rad with p_A = 75.1 bar, p_B = 3 bar the pivot's friction plus the seals' force
    times the lever arm is eq 4.32 with the thesis' 650 / 700 N m and 2300 N m s/rad, beyond both bands."""
    boom = BoomParameters()
    lever_arm = float(BoomGeometry().position_per_angle(seal_friction.IDENTIFICATION_BOOM_ANGLE))
    assert lever_arm == pytest.approx(0.50984, abs=1e-5)
    share = 256.2 * lever_arm  # the written-out seal force at the identification pressures
    assert boom.coulomb_torque_negative == pytest.approx(
        IDENTIFIED_COULOMB_TORQUE_NEGATIVE - share, rel=1e-12
    )
    assert boom.coulomb_torque_positive == pytest.approx(
        IDENTIFIED_COULOMB_TORQUE_POSITIVE - share, rel=1e-12
    )
    parameters = parameter_array()
    pivot = (
        boom.coulomb_torque_negative,
        boom.coulomb_torque_positive,
        boom.viscous_coefficient_negative,
        boom.viscous_coefficient_positive,
        boom.friction_threshold_velocity,
    )
    thesis = (650.0, 700.0, 2300.0, 2300.0, 5e-4)
    for angular_velocity in (-0.05, -0.01, -1e-3, 1e-3, 0.01, 0.05):
        seal = hydraulics_seal.seal_friction_force(
            lever_arm * angular_velocity, 75.1 * BAR, 3 * BAR, parameters
        )
        total = friction_torque(angular_velocity, *pivot) + seal * lever_arm
        assert total == pytest.approx(friction_torque(angular_velocity, *thesis), rel=1e-12)
    assert np.all(np.array(pivot[:2]) > 0.0)


def _coupled_hold(
    seal: dict[str, float], kick: float, inertia_model: str = "thesis", steps: int = 2000
) -> dict[str, np.ndarray]:
    """The hold (POCVs closed, motor at rest) of the hydraulics and the mechanics coupled as the master does,
    explicitly at 1 ms: the mechanics step under the hydraulics' last force, the hydraulics under the
    mechanics' new position and velocity (so the seals see a velocity a step old). The boom starts at
    rest at theta1 = -0.3 rad but for an angular velocity ``kick`` [rad/s]. Rows: piston x [m], v [m/s],
    F_s [N]."""
    from fmus.crane_system import rest_holding_force
    from fmus.mechanics import BoomMechanics, BoomParameters

    force = rest_holding_force()
    boom = BoomMechanics(BoomParameters(inertia_model=inertia_model))
    boom.start(-0.3, kick)
    outputs = boom.outputs()
    hydraulics_parameters = parameter_array(seal)
    hydraulics = HydraulicsModel(
        seal,
        equilibrium_state(hydraulics_parameters, force, outputs["cylinder_position"], 3.0e5, False),
    )
    columns = {"position": [], "velocity": [], "seal": []}
    for _ in range(steps):
        boom.advance(force, 1.0e-3)
        outputs = boom.outputs()
        hydraulics.step(1.0e-3, 0.0, False, outputs["cylinder_position"], outputs["cylinder_velocity"])
        force = hydraulics.output("cylinder_force")
        columns["position"].append(outputs["cylinder_position"])
        columns["velocity"].append(outputs["cylinder_velocity"])
        columns["seal"].append(hydraulics.output("seal_friction_force"))
    return {name: np.array(values) for name, values in columns.items()}


SEALS_OFF = {
    "seal_friction_preload": 0.0,
    "seal_friction_coefficient_A": 0.0,
    "seal_friction_coefficient_B": 0.0,
}
STEEPEST_BAND = {  # the declared ranges' steepest band: F_C / v_band = 3.5e6 N s/m at the hold's pressures
    "seal_friction_preload": 500.0,
    "seal_friction_coefficient_A": 5.0e-5,
    "seal_friction_coefficient_B": 5.0e-5,
    "seal_friction_threshold_velocity": 2.5e-4,
}


@pytest.mark.parametrize(
    "seal, inertia_model",
    [({}, "thesis"), ({}, "physical"), (STEEPEST_BAND, "thesis"), (STEEPEST_BAND, "physical")],
    ids=["defaults", "defaults-physical", "steepest-band", "steepest-band-physical"],
)
def test_the_explicit_coupling_holds_the_boom_without_chatter_or_drift(seal, inertia_model):
    """2 s of the hold after a kick of 2e-4 rad/s (0.1 mm/s of piston, inside the band): the seals' force
    never changes its sign two steps in a row (no chatter), the motion dies out (below 1 um/s in the last
    0.5 s), and the piston ends within 0.1 um of where it ends without the seals (no drift of their own)."""
    held = _coupled_hold(seal, 2.0e-4, inertia_model)
    without = _coupled_hold(SEALS_OFF, 2.0e-4, inertia_model)
    signs = np.sign(held["seal"])
    flips = signs[1:] * signs[:-1] < 0.0
    assert not np.any(flips[1:] & flips[:-1])
    assert np.max(np.abs(held["velocity"][-500:])) < 1.0e-6
    assert abs(held["position"][-1] - without["position"][-1]) < 1.0e-7
    assert np.max(np.abs(held["seal"])) > 0.0  # the seals acted

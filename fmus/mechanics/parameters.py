"""The constants of the boom mechanics (thesis appendices A and B, with the model notes' corrections).

Two frozen dataclasses:

``BeamDimensions``
    The beam and ballast data of appendix B and the formulas that turn them into link masses, centres of
    mass and inertias (eq B.1-B.12). Its results are the defaults of ``BoomParameters``.
``BoomParameters``
    Everything the equations of motion use, in SI units, with the thesis' values as defaults.

The boom is split at the torsion spring in point D (appendix E): link 1 runs from the pivot A to D and holds
the beam masses M1 (behind A) and M2 (A to D); link 2 is the beam end M3 plus the ballast stack M4.

``BoomParameters.with_ballast`` builds the constants for another ballast stack: M4 sets link 2's mass, centre
of mass and inertias by the appendix B formulas (``BeamDimensions.link2_parameters``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..common import seal_friction
from ..common.boom_geometry import BoomGeometry

__all__ = [
    "IDENTIFIED_COULOMB_TORQUE_NEGATIVE",
    "IDENTIFIED_COULOMB_TORQUE_POSITIVE",
    "INERTIA_MODELS",
    "LINK2_FIELDS",
    "TABULATED_LINK2_CENTER_OF_MASS",
    "THESIS_BALLAST_MASS",
    "BeamDimensions",
    "BoomParameters",
]

INERTIA_MODELS = ("thesis", "physical")
THESIS_BALLAST_MASS = 320.0  # M_4 [kg] = 4 x 76 kg + 16 kg (eq B.5)
TABULATED_LINK2_CENTER_OF_MASS = 0.135  # l_cm2 [m] of appendix A (eq B.10) with M_4 = 320 kg; model notes 12
IDENTIFIED_COULOMB_TORQUE_NEGATIVE = 650.0  # tau_cou,N [N m] of eq 4.32 (appendix A): boom and cylinder
IDENTIFIED_COULOMB_TORQUE_POSITIVE = 700.0  # tau_cou,P [N m] of eq 4.32 (appendix A): boom and cylinder
# The seals' part of them (fmus/common/seal_friction.py): their Coulomb force at the identification pressures
# times the lever arm there; the pivot keeps the rest (docs/mechanics.md, "Friction").
_SEAL_COULOMB_TORQUE = seal_friction.identified_seal_torque(
    float(BoomGeometry().position_per_angle(seal_friction.IDENTIFICATION_BOOM_ANGLE))
)
# The BoomParameters fields that follow from the ballast stack (BeamDimensions.link2_parameters).
LINK2_FIELDS = ("link2_mass", "link2_center_of_mass", "link2_inertia", "link2_centroidal_inertia")


@dataclass(frozen=True)
class BeamDimensions:
    """Appendix A/B data of the hollow steel beam and the ballast stack [m, kg, kg/m^3].

    The beam is a rectangular tube (outer section_height x section_width, wall wall_thickness) with two pin
    holes of radius hole_radius through its walls (at A and at D). The model notes take hole_radius = 0.040 m,
    which reproduces the thesis' masses.
    """

    steel_density: float = 7850.0  # rho_steel
    beam_length: float = 3.680  # l_1
    rear_length: float = 0.080  # l_2, the part behind the pivot A
    ballast_seat_length: float = 0.215  # l_3, the part beyond the spring point D
    section_height: float = 0.100  # l_4
    section_width: float = 0.150  # l_5
    wall_thickness: float = 0.006  # l_6
    hole_radius: float = 0.040  # r
    ballast_mass: float = THESIS_BALLAST_MASS  # M_4 = 4 x 76 kg + 16 kg (eq B.5)

    @property
    def spring_point_distance(self) -> float:
        """|AD| = l_1 - l_2 - l_3 [m], pivot A to the spring point D (3.385)."""
        return self.beam_length - self.rear_length - self.ballast_seat_length

    def _tube_mass(self, length: float) -> float:
        outer = self.section_height * self.section_width
        wall = 2 * self.wall_thickness
        inner = (self.section_height - wall) * (self.section_width - wall)
        return self.steel_density * (outer - inner) * length

    def _hole_mass(self) -> float:
        return self.steel_density * np.pi * self.hole_radius**2 * self.wall_thickness

    def masses(self) -> tuple[float, float, float, float]:
        """(M1, M2, M3, M4) [kg] (eq B.1-B.3, B.5): 1.557, 75.65, 4.820, 320."""
        distance = self.spring_point_distance
        rear = self._tube_mass(self.rear_length) - self._hole_mass()  # eq B.1
        front = self._tube_mass(distance) - self._hole_mass()  # eq B.2
        end = self._tube_mass(self.beam_length - self.rear_length - distance)  # eq B.3
        return (rear, front, end, self.ballast_mass)

    def link1_center_of_mass(self) -> float:
        """l_cm1 [m], from A along the beam (eq B.6): 1.6576."""
        rear, front, _, _ = self.masses()
        return (rear * -self.rear_length / 2 + front * self.spring_point_distance / 2) / (rear + front)

    def link1_inertia_about_pivot(self) -> float:
        """I_1 [kg m^2] of link 1 about A, both parts as slender rods (eq B.11): 288.96."""
        rear, front, _, _ = self.masses()
        return self.rear_length**2 * rear / 3 + self.spring_point_distance**2 * front / 3

    def link2_inertia_about_pivot(self) -> float:
        """I_2 [kg m^2] of link 2 about A, the stack as a point mass (eq B.12): 3961.9."""
        _, front, end, stack = self.masses()
        span = self.beam_length - self.rear_length
        return (
            span**2 * (front + end) / 3
            - self.spring_point_distance**2 * front / 3
            + (span - self.ballast_seat_length / 2) ** 2 * stack
        )

    def link2_inertia_about_spring_point(self) -> float:
        """Eq B.12's construction taken about D instead of A [kg m^2]: l_3^2 M3 / 3 + (l_3/2)^2 M4 = 3.772.

        Used as the ballast link's own (centroidal) inertia in the ``physical`` inertia model: eq B.12
        treats the stack as a point mass, so the centroidal inertia it implies is about zero (even slightly
        negative, I_2 - m_2 (|AD| + l_cm2)^2 < 0); this value stands in for the stack's finite size and gives
        the torsion mode of about 2800 rad/s that the model notes (item 13) quote.
        """
        _, _, end, stack = self.masses()
        return self.ballast_seat_length**2 * end / 3 + (self.ballast_seat_length / 2) ** 2 * stack

    def stack_center_height(self) -> float:
        """y_s [m], the stack centre's height above the beam axis (l_cm,Ballast,Y + l_10/2 of eq B.9): 0.0829.

        Eq B.7 and B.9 print 0.08 m, but appendix A's stack data (A_1, A_2, l_8, l_10) give 0.156 m for eq B.7
        alone, so y_s is the height for which eq B.8-B.10 return the tabulated l_cm2 = 0.135 m with the
        thesis' stack: y_s = sqrt(l_cm2^2 - l_cm2x^2) (M3 + 320 kg) / 320 kg, l_cm2x = l_3 / 2 (eq B.8).
        """
        end = self.masses()[2]
        along = self.ballast_seat_length / 2
        lateral = math.sqrt(TABULATED_LINK2_CENTER_OF_MASS**2 - along**2)
        return lateral * (end + THESIS_BALLAST_MASS) / THESIS_BALLAST_MASS

    def link2_center_of_mass(self) -> float:
        """l_cm2 [m], from D along link 2 (eq B.8-B.10): 0.135 with M4 = 320 kg, l_3 / 2 = 0.1075 without.

        Eq B.8 puts both M3 and the stack's centre l_3 / 2 beyond D, so l_cm2x = l_3 / 2 for every M4; eq B.9
        gives l_cm2y = M4 y_s / (M3 + M4) (``stack_center_height``), and eq B.10 l_cm2 = |(l_cm2x, l_cm2y)|,
        which the model takes along the link (the thesis' approximation after eq B.10). Computed as
        sqrt(l^2 + (l^2 - l_cm2x^2) (k^2 - 1)) with l = 0.135 m and k = l_cm2y / l_cm2y(320 kg), the same
        number, so that the thesis' stack (k = 1) gives exactly the tabulated 0.135 m.
        """
        _, _, end, stack = self.masses()
        seat = self.beam_length - self.rear_length - self.spring_point_distance  # l_1 - l_2 - |AD| = l_3
        along = (end * seat / 2 + stack * (seat - self.ballast_seat_length / 2)) / (end + stack)  # eq B.8
        share = stack / (end + stack)  # eq B.9: l_cm2y = share * y_s
        scale = share / (THESIS_BALLAST_MASS / (end + THESIS_BALLAST_MASS))
        tabulated = TABULATED_LINK2_CENTER_OF_MASS
        return math.sqrt(tabulated**2 + (tabulated**2 - along**2) * (scale**2 - 1.0))  # eq B.10

    def link2_parameters(self) -> dict[str, float]:
        """The link-2 fields of ``BoomParameters`` (``LINK2_FIELDS``) for this beam and ballast stack.

        link2_mass = M3 + M4 [kg] (eq B.3, B.5), link2_center_of_mass = l_cm2 [m] (eq B.8-B.10),
        link2_inertia = I_2 about A [kg m^2] (eq B.12), link2_centroidal_inertia [kg m^2] (eq B.12's
        construction about D). With M4 = 320 kg they are exactly the ``BoomParameters`` defaults; each kg
        of ballast adds 1 kg, (l_1 - l_2 - l_3/2)^2 = 12.198 kg m^2 about A and (l_3/2)^2 = 0.01156 kg m^2
        about D.
        """
        _, _, end, stack = self.masses()
        return {
            "link2_mass": end + stack,
            "link2_center_of_mass": self.link2_center_of_mass(),
            "link2_inertia": self.link2_inertia_about_pivot(),
            "link2_centroidal_inertia": self.link2_inertia_about_spring_point(),
        }


_THESIS_BEAM = BeamDimensions()
_M1, _M2, _M3, _M4 = _THESIS_BEAM.masses()


@dataclass(frozen=True)
class BoomParameters:
    """All constants of the boom's equations of motion [SI units], thesis values as defaults.

    Attributes:
        geometry: the cylinder triangle (``BoomGeometry``).
        link1_mass: m_1 = M1 + M2 [kg] (77.21).
        link1_center_of_mass: l_cm1 [m], from A (1.6576, eq B.6).
        link1_inertia: I_1 [kg m^2] about A (288.96, eq B.11).
        spring_point_distance: |AD| [m] (3.385).
        link2_mass: m_2 = M3 + M4 [kg] (324.82).
        link2_center_of_mass: l_cm2 [m], from D along link 2 (0.135, eq B.10 and model notes item 12).
        link2_inertia: I_2 [kg m^2] about A (3961.9, eq B.12), used by the ``thesis`` inertia model.
        link2_centroidal_inertia: link 2's own inertia [kg m^2] for the ``physical`` model (3.772, see
            ``BeamDimensions.link2_inertia_about_spring_point``).
        inertia_model: ``"thesis"`` (eq E.14 as printed, default) or ``"physical"`` (centroidal inertias).
        spring_stiffness: k_s [N m/rad] (3e7; a torsional stiffness, model notes item 12).
        spring_damping: B_s [N m s/rad] (1e4, model notes item 14).
        gravity: g [m/s^2] (9.81; appendix A's 9.2 is a typo, model notes item 12).
        coulomb_torque_negative, coulomb_torque_positive: the pivot's Coulomb torques [N m]: eq 4.32's
            tau_cou,N and tau_cou,P (650, 700) less the cylinder seals' part at the identification point,
            130.6 N m (519.4, 569.4; fmus/common/seal_friction.py).
        viscous_coefficient_negative, viscous_coefficient_positive: B_omega,N and B_omega,P [N m s/rad]
            (2300 each; eq 4.32).
        friction_threshold_velocity: theta_dot_thres [rad/s] of the linear band (5e-4, model notes item 14).
        end_stop_stiffness: contact stiffness at x = 0 and x = L_c [N/m] (1e9; not in the thesis, item 17).
        end_stop_damping: contact damping [N s/m] (2e6; a coefficient of restitution of about 0.5).
        end_stop_transition: penetration delta_0 [m] over which the contact stiffens and its damping grows
            (1e-4; see ``end_stops``).
    """

    geometry: BoomGeometry = field(default_factory=BoomGeometry)
    link1_mass: float = _M1 + _M2
    link1_center_of_mass: float = _THESIS_BEAM.link1_center_of_mass()
    link1_inertia: float = _THESIS_BEAM.link1_inertia_about_pivot()
    spring_point_distance: float = _THESIS_BEAM.spring_point_distance
    link2_mass: float = _M3 + _M4
    link2_center_of_mass: float = TABULATED_LINK2_CENTER_OF_MASS
    link2_inertia: float = _THESIS_BEAM.link2_inertia_about_pivot()
    link2_centroidal_inertia: float = _THESIS_BEAM.link2_inertia_about_spring_point()
    inertia_model: str = "thesis"
    spring_stiffness: float = 3.0e7
    spring_damping: float = 1.0e4
    gravity: float = 9.81
    coulomb_torque_negative: float = IDENTIFIED_COULOMB_TORQUE_NEGATIVE - _SEAL_COULOMB_TORQUE
    coulomb_torque_positive: float = IDENTIFIED_COULOMB_TORQUE_POSITIVE - _SEAL_COULOMB_TORQUE
    viscous_coefficient_negative: float = 2300.0
    viscous_coefficient_positive: float = 2300.0
    friction_threshold_velocity: float = 5.0e-4
    end_stop_stiffness: float = 1.0e9
    end_stop_damping: float = 2.0e6
    end_stop_transition: float = 1.0e-4

    @classmethod
    def with_ballast(cls, ballast_mass: float = THESIS_BALLAST_MASS, **values: Any) -> BoomParameters:
        """The constants with a ballast stack of ``ballast_mass`` [kg] (M4, eq B.5), ``values`` for the rest.

        Link 2 is given either by the ballast or by the ``LINK2_FIELDS``, never by both. A value equal to its
        default counts as not given. A ballast other than 320 kg sets all four link-2 fields by the appendix B
        formulas (``BeamDimensions.link2_parameters``); giving one of them as well, with a value other than
        its default, raises ``ValueError`` naming both. With 320 kg the link-2 fields are as given (the
        formulas would reproduce their defaults exactly), so ``with_ballast()`` equals ``BoomParameters()``.
        A negative or non-finite ballast raises ``ValueError``.
        """
        if ballast_mass == THESIS_BALLAST_MASS:
            return cls(**values)
        if not (math.isfinite(ballast_mass) and ballast_mass >= 0.0):
            raise ValueError(f"ballast_mass = {ballast_mass!r} kg is not allowed; the range is [0, inf)")
        defaults = {item.name: item.default for item in fields(cls) if item.name in LINK2_FIELDS}
        given = [name for name in LINK2_FIELDS if name in values and values[name] != defaults[name]]
        if given:
            settings = ", ".join(f"{name} = {values[name]!r}" for name in given)
            raise ValueError(
                f"ballast_mass = {ballast_mass!r} kg cannot be combined with {settings}: ballast_mass sets "
                f"{', '.join(LINK2_FIELDS)}; set either ballast_mass or them, not both (its default "
                f"{THESIS_BALLAST_MASS!r} kg leaves them free)"
            )
        link2 = BeamDimensions(ballast_mass=float(ballast_mass)).link2_parameters()
        return cls(**{**values, **link2})

    def problems(self) -> list[str]:
        """Messages naming every non-physical constant and its allowed range (empty when all are valid)."""
        messages = list(self.geometry.problems())
        positive = (
            ("link1_mass", "kg"),
            ("link2_mass", "kg"),
            ("spring_point_distance", "m"),
            ("spring_stiffness", "N m/rad"),
            ("gravity", "m/s^2"),
            ("friction_threshold_velocity", "rad/s"),
            ("end_stop_stiffness", "N/m"),
            ("end_stop_transition", "m"),
        )
        non_negative = (
            ("link1_inertia", "kg m^2"),
            ("link2_inertia", "kg m^2"),
            ("link2_centroidal_inertia", "kg m^2"),
            ("link1_center_of_mass", "m"),
            ("link2_center_of_mass", "m"),
            ("spring_damping", "N m s/rad"),
            ("coulomb_torque_negative", "N m"),
            ("coulomb_torque_positive", "N m"),
            ("viscous_coefficient_negative", "N m s/rad"),
            ("viscous_coefficient_positive", "N m s/rad"),
            ("end_stop_damping", "N s/m"),
        )
        for name, unit in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                messages.append(f"{name} = {value!r} {unit} is not allowed; the range is (0, inf)")
        for name, unit in non_negative:
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                messages.append(f"{name} = {value!r} {unit} is not allowed; the range is [0, inf)")
        if self.inertia_model not in INERTIA_MODELS:
            messages.append(
                f"inertia_model = {self.inertia_model!r} is not allowed; choose one of {INERTIA_MODELS}"
            )
        return messages

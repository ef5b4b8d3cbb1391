"""The boom mechanics FMU: input cylinder_force, outputs the boom's motion (docs/mechanics.md).

Only declarations and calls into the ``crane_mechanics`` package live here.
"""

import math

import numpy as np

from crane_mechanics.boom_dynamics import OUTPUT_NAMES
from crane_mechanics.boom_geometry import BoomGeometry
from crane_mechanics.fmu_support import CraneFmu, ModelError
from crane_mechanics.model import BoomMechanics, IntegrationError
from crane_mechanics.parameters import BoomParameters

_THESIS = BoomParameters()
_GEOMETRY = BoomGeometry()
_LENGTH = (1e-6, 100.0)  # allowed range of the geometry lengths [m]

# (name, default, unit, description, minimum, maximum); the names are the BoomParameters fields.
_PHYSICS_PARAMETERS = [
    (
        "link1_mass",
        _THESIS.link1_mass,
        "kg",
        "m1 = M1 + M2, beam from the pivot A to the spring point D",
        1e-6,
        1e6,
    ),
    ("link1_center_of_mass", _THESIS.link1_center_of_mass, "m", "l_cm1, from A (eq B.6)", 0.0, 100.0),
    ("link1_inertia", _THESIS.link1_inertia, "kg.m2", "I1 of link 1 about A (eq B.11)", 0.0, 1e7),
    (
        "spring_point_distance",
        _THESIS.spring_point_distance,
        "m",
        "|AD|, A to the torsion spring D",
        *_LENGTH,
    ),
    ("link2_mass", _THESIS.link2_mass, "kg", "m2 = M3 + M4, beam end plus ballast stack", 1e-6, 1e6),
    ("link2_center_of_mass", _THESIS.link2_center_of_mass, "m", "l_cm2, from D (model notes 12)", 0.0, 100.0),
    (
        "link2_inertia",
        _THESIS.link2_inertia,
        "kg.m2",
        "I2 of link 2 about A (eq B.12), thesis model",
        0.0,
        1e7,
    ),
    (
        "link2_centroidal_inertia",
        _THESIS.link2_centroidal_inertia,
        "kg.m2",
        "link 2's own inertia, physical model",
        0.0,
        1e7,
    ),
    ("spring_stiffness", _THESIS.spring_stiffness, "N.m/rad", "k_s, torsion spring at D", 1e-6, 1e12),
    (
        "spring_damping",
        _THESIS.spring_damping,
        "N.m.s/rad",
        "B_s, torsion damping (model notes 14)",
        0.0,
        1e9,
    ),
    ("gravity", _THESIS.gravity, "m/s2", "g (model notes 12)", 1e-6, 100.0),
    ("coulomb_torque_negative", _THESIS.coulomb_torque_negative, "N.m", "tau_cou,N (eq 4.32)", 0.0, 1e6),
    ("coulomb_torque_positive", _THESIS.coulomb_torque_positive, "N.m", "tau_cou,P (eq 4.32)", 0.0, 1e6),
    (
        "viscous_coefficient_negative",
        _THESIS.viscous_coefficient_negative,
        "N.m.s/rad",
        "B_omega,N (eq 4.32)",
        0.0,
        1e8,
    ),
    (
        "viscous_coefficient_positive",
        _THESIS.viscous_coefficient_positive,
        "N.m.s/rad",
        "B_omega,P (eq 4.32)",
        0.0,
        1e8,
    ),
    (
        "friction_threshold_velocity",
        _THESIS.friction_threshold_velocity,
        "rad/s",
        "theta_dot_thres, half-width of the friction band (eq 4.32)",
        1e-9,
        1.0,
    ),
    (
        "end_stop_stiffness",
        _THESIS.end_stop_stiffness,
        "N/m",
        "contact stiffness at x = 0 and x = L_c",
        1.0,
        1e12,
    ),
    ("end_stop_damping", _THESIS.end_stop_damping, "N.s/m", "contact damping at the end stops", 0.0, 1e10),
    (
        "end_stop_transition",
        _THESIS.end_stop_transition,
        "m",
        "penetration over which the contact stiffens and its damping grows",
        1e-9,
        0.01,
    ),
]

_GEOMETRY_PARAMETERS = [
    ("pivot_to_base", _GEOMETRY.pivot_to_base, "|AB|, pivot A to cylinder base B"),
    ("pivot_to_base_x", _GEOMETRY.pivot_to_base_x, "|AB_x|, for alpha2 (eq 4.34)"),
    ("pivot_to_base_y", _GEOMETRY.pivot_to_base_y, "|AB_y|, for alpha2 (eq 4.34)"),
    ("pivot_to_rod_eye", _GEOMETRY.pivot_to_rod_eye, "|AC|, pivot A to rod eye C"),
    ("pivot_to_rod_eye_x", _GEOMETRY.pivot_to_rod_eye_x, "|AC_x|, for alpha1 (eq 4.34)"),
    ("pivot_to_rod_eye_y", _GEOMETRY.pivot_to_rod_eye_y, "|AC_y|, for alpha1 (eq 4.34)"),
    ("cylinder_min_length", _GEOMETRY.cylinder_min_length, "|BC_min|, cylinder fully retracted (eq 4.31)"),
    ("cylinder_stroke", _GEOMETRY.cylinder_stroke, "L_c, the stroke; end stops at x = 0 and x = L_c"),
]

_OUTPUTS = {
    "cylinder_position": ("m", "x, piston position, 0 fully retracted (eq 4.39)"),
    "cylinder_velocity": ("m/s", "dx/dt (eq 4.41)"),
    "boom_angle": ("rad", "theta1"),
    "boom_angular_velocity": ("rad/s", "dtheta1/dt"),
    "spring_angle": ("rad", "theta2, torsion spring deflection at D"),
    "spring_angular_velocity": ("rad/s", "dtheta2/dt"),
    "cylinder_lever_arm": ("m", "dx/dtheta1, the cylinder's lever arm about A (eq 4.41) [m/rad]"),
    "cylinder_torque": ("N.m", "cylinder_force * dx/dtheta1 (eq 4.29)"),
    "kinetic_energy": ("J", "boom kinetic energy (eq E.13)"),
    "potential_energy": ("J", "gravity and torsion spring (eq E.15) plus end-stop contact energy"),
    "end_stop_force": ("N", "end-stop contact force on the piston, + toward larger x"),
    "friction_torque": ("N.m", "pivot friction torque (eq 4.32), opposing the motion"),
}


class CraneMechanics(CraneFmu):
    """The 2-DOF boom of the crane test rig (thesis section 4.3): input cylinder_force, outputs its motion."""

    author = "crane-cosim"
    description = "2-DOF boom mechanics of the pump-controlled crane test rig (thesis section 4.3)"
    model_version = "1"
    can_handle_variable_step = True  # any step size: the integrator takes ceil(step / max_substep) sub-steps

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, default, description in _GEOMETRY_PARAMETERS:
            self.parameter(name, float(default), "m", description, *_LENGTH)
        for name, default, unit, description, minimum, maximum in _PHYSICS_PARAMETERS:
            self.parameter(name, float(default), unit, description, minimum, maximum)
        self.parameter("inertia_model", "thesis", description="'thesis' (eq E.14 as printed) or 'physical'")
        self.parameter("initial_boom_angle", -0.3, "rad", "theta1 at the start", -math.pi / 2, math.pi / 2)
        self.parameter("initial_boom_angular_velocity", 0.0, "rad/s", "dtheta1/dt at the start", -10.0, 10.0)
        self.parameter(
            "initial_spring_angle_offset",
            0.0,
            "rad",
            "theta2 at the start minus its static deflection at initial_boom_angle",
            -0.01,
            0.01,
        )
        self.parameter(
            "initial_spring_angular_velocity", 0.0, "rad/s", "dtheta2/dt at the start", -10.0, 10.0
        )
        self.parameter(
            "max_substep", 2.5e-4, "s", "largest integrator sub-step (implicit midpoint)", 1e-6, 0.01
        )
        self.input("cylinder_force", 0.0, "N", "cylinder force on the boom, + extends", -1e7, 1e7)
        for name, (unit, description) in _OUTPUTS.items():
            self.output(name, 0.0, unit, description)
        self._boom = None

    def _parameters(self) -> BoomParameters:
        geometry = BoomGeometry(**{name: getattr(self, name) for name, _, _ in _GEOMETRY_PARAMETERS})
        physics = {name: getattr(self, name) for name, *_ in _PHYSICS_PARAMETERS}
        return BoomParameters(geometry=geometry, inertia_model=str(self.inertia_model), **physics)

    def update_initial_outputs(self):
        # During initialisation the motion outputs follow from the initial angle alone (the hydraulics'
        # equilibrium start reads cylinder_position then); exit_initialization_mode computes them all.
        geometry = BoomGeometry(**{name: getattr(self, name) for name, _, _ in _GEOMETRY_PARAMETERS})
        self.boom_angle = float(self.initial_boom_angle)
        self.boom_angular_velocity = float(self.initial_boom_angular_velocity)
        self.cylinder_position = float(geometry.cylinder_position(self.boom_angle))
        self.cylinder_velocity = float(
            geometry.position_per_angle(self.boom_angle) * self.boom_angular_velocity
        )

    def initialize_model(self):
        try:
            boom = BoomMechanics(self._parameters(), self.max_substep)
        except ValueError as error:
            raise ModelError(str(error)) from None
        low, high = boom.parameters.geometry.boom_angle_range
        if not low <= self.initial_boom_angle <= high:
            raise ModelError(
                f"initial_boom_angle = {self.initial_boom_angle!r} rad is outside the stroke; "
                f"allowed range [{low!r}, {high!r}] rad"
            )
        boom.compile()
        boom.start(
            self.initial_boom_angle,
            self.initial_boom_angular_velocity,
            self.initial_spring_angle_offset,
            self.initial_spring_angular_velocity,
            self.cylinder_force,
        )
        self._boom = boom
        self._write_outputs()

    def advance(self, current_time, step_size):
        try:
            self._boom.advance(self.cylinder_force, step_size)
        except IntegrationError as error:
            raise ModelError(f"step at t = {current_time!r} s: {error}") from None
        self._set_outputs(self._boom.outputs_after_advance().tolist())

    def _write_outputs(self):
        self._set_outputs(self._boom.output_array().tolist())

    def _set_outputs(self, values):
        # The outputs are plain instance attributes (pythonfmu's getters read them by name); one dict update
        # costs a fifth of twelve setattr calls.
        vars(self).update(zip(OUTPUT_NAMES, values, strict=True))

    def state_arrays(self):
        if self._boom is None:
            return {}
        return {"boom_state": self._boom.state.copy(), "force": np.array([self._boom.force])}

    def load_state_arrays(self, arrays):
        if self._boom is not None and "boom_state" in arrays:
            self._boom.state[:] = arrays["boom_state"]
            self._boom.force = float(arrays["force"][0])

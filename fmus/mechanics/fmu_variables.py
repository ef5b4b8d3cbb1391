"""The mechanics FMUs' variable tables: parameters with units and ranges, the input and the outputs.

The 2-DOF boom FMU (``fmu.py``) declares :data:`VARIABLES` in this order (the order of the value references);
the rigid-boom FMU (``rigid_boom/fmu_variables.py``) builds its table from these rows, so that it declares the
same interface (docs/interfaces.md) and either can take the ``mechanics`` place of the crane system. Plain
Python, without FMI: the monolithic reference builds its boom with :func:`boom_parameters_of` too.
"""

import math
from collections.abc import Collection

from ..common.boom_geometry import BoomGeometry
from ..common.fmu_support import Input, Output, Parameter
from .parameters import THESIS_BALLAST_MASS, BoomParameters

THESIS = BoomParameters()
GEOMETRY = BoomGeometry()
LENGTH_RANGE = (1e-6, 100.0)  # allowed range of the geometry lengths [m]

# M4 [kg], the ballast stack (eq B.5): not a BoomParameters field; BoomParameters.with_ballast turns it into
# the link-2 parameters (eq B.8-B.12).
BALLAST_PARAMETER = Parameter(
    "ballast_mass",
    THESIS_BALLAST_MASS,
    "kg",
    "M4, the ballast stack (eq B.5); when not 320 it sets the link2_* parameters (eq B.3, B.8-B.12)",
    0.0,
    2000.0,
)

# The names are the BoomParameters fields.
PHYSICS_PARAMETERS = (
    Parameter(
        "link1_mass",
        float(THESIS.link1_mass),
        "kg",
        "m1 = M1 + M2, beam from the pivot A to the spring point D",
        1e-6,
        1e6,
    ),
    Parameter(
        "link1_center_of_mass", float(THESIS.link1_center_of_mass), "m", "l_cm1, from A (eq B.6)", 0.0, 100.0
    ),
    Parameter(
        "link1_inertia", float(THESIS.link1_inertia), "kg.m2", "I1 of link 1 about A (eq B.11)", 0.0, 1e7
    ),
    Parameter(
        "spring_point_distance",
        float(THESIS.spring_point_distance),
        "m",
        "|AD|, A to the torsion spring D",
        *LENGTH_RANGE,
    ),
    Parameter(
        "link2_mass", float(THESIS.link2_mass), "kg", "m2 = M3 + M4, beam end plus ballast stack", 1e-6, 1e6
    ),
    Parameter(
        "link2_center_of_mass",
        float(THESIS.link2_center_of_mass),
        "m",
        "l_cm2, from D (model notes 12)",
        0.0,
        100.0,
    ),
    Parameter(
        "link2_inertia",
        float(THESIS.link2_inertia),
        "kg.m2",
        "I2 of link 2 about A (eq B.12), thesis model",
        0.0,
        1e7,
    ),
    Parameter(
        "link2_centroidal_inertia",
        float(THESIS.link2_centroidal_inertia),
        "kg.m2",
        "link 2's own inertia, physical model",
        0.0,
        1e7,
    ),
    Parameter(
        "spring_stiffness", float(THESIS.spring_stiffness), "N.m/rad", "k_s, torsion spring at D", 1e-6, 1e12
    ),
    Parameter(
        "spring_damping",
        float(THESIS.spring_damping),
        "N.m.s/rad",
        "B_s, torsion damping (model notes 14)",
        0.0,
        1e9,
    ),
    Parameter("gravity", float(THESIS.gravity), "m/s2", "g (model notes 12)", 1e-6, 100.0),
    Parameter(
        "coulomb_torque_negative",
        float(THESIS.coulomb_torque_negative),
        "N.m",
        "tau_cou,N of the pivot: eq 4.32's less the cylinder seals' part (docs/mechanics.md)",
        0.0,
        1e6,
    ),
    Parameter(
        "coulomb_torque_positive",
        float(THESIS.coulomb_torque_positive),
        "N.m",
        "tau_cou,P of the pivot: eq 4.32's less the cylinder seals' part (docs/mechanics.md)",
        0.0,
        1e6,
    ),
    Parameter(
        "viscous_coefficient_negative",
        float(THESIS.viscous_coefficient_negative),
        "N.m.s/rad",
        "B_omega,N (eq 4.32)",
        0.0,
        1e8,
    ),
    Parameter(
        "viscous_coefficient_positive",
        float(THESIS.viscous_coefficient_positive),
        "N.m.s/rad",
        "B_omega,P (eq 4.32)",
        0.0,
        1e8,
    ),
    Parameter(
        "friction_threshold_velocity",
        float(THESIS.friction_threshold_velocity),
        "rad/s",
        "theta_dot_thres, half-width of the friction band (eq 4.32)",
        1e-9,
        1.0,
    ),
    Parameter(
        "end_stop_stiffness",
        float(THESIS.end_stop_stiffness),
        "N/m",
        "contact stiffness at x = 0 and x = L_c",
        1.0,
        1e12,
    ),
    Parameter(
        "end_stop_damping",
        float(THESIS.end_stop_damping),
        "N.s/m",
        "contact damping at the end stops",
        0.0,
        1e10,
    ),
    Parameter(
        "end_stop_transition",
        float(THESIS.end_stop_transition),
        "m",
        "penetration over which the contact stiffens and its damping grows",
        1e-9,
        0.01,
    ),
)

GEOMETRY_PARAMETERS = (
    Parameter(
        "pivot_to_base", float(GEOMETRY.pivot_to_base), "m", "|AB|, pivot A to cylinder base B", *LENGTH_RANGE
    ),
    Parameter(
        "pivot_to_base_x", float(GEOMETRY.pivot_to_base_x), "m", "|AB_x|, for alpha2 (eq 4.34)", *LENGTH_RANGE
    ),
    Parameter(
        "pivot_to_base_y", float(GEOMETRY.pivot_to_base_y), "m", "|AB_y|, for alpha2 (eq 4.34)", *LENGTH_RANGE
    ),
    Parameter(
        "pivot_to_rod_eye", float(GEOMETRY.pivot_to_rod_eye), "m", "|AC|, pivot A to rod eye C", *LENGTH_RANGE
    ),
    Parameter(
        "pivot_to_rod_eye_x",
        float(GEOMETRY.pivot_to_rod_eye_x),
        "m",
        "|AC_x|, for alpha1 (eq 4.34)",
        *LENGTH_RANGE,
    ),
    Parameter(
        "pivot_to_rod_eye_y",
        float(GEOMETRY.pivot_to_rod_eye_y),
        "m",
        "|AC_y|, for alpha1 (eq 4.34)",
        *LENGTH_RANGE,
    ),
    Parameter(
        "cylinder_min_length",
        float(GEOMETRY.cylinder_min_length),
        "m",
        "|BC_min|, cylinder fully retracted (eq 4.31)",
        *LENGTH_RANGE,
    ),
    Parameter(
        "cylinder_stroke",
        float(GEOMETRY.cylinder_stroke),
        "m",
        "L_c, the stroke; end stops at x = 0 and x = L_c",
        *LENGTH_RANGE,
    ),
)

OUTPUTS = (
    Output("cylinder_position", 0.0, "m", "x, piston position, 0 fully retracted (eq 4.39)"),
    Output("cylinder_velocity", 0.0, "m/s", "dx/dt (eq 4.41)"),
    Output("boom_angle", 0.0, "rad", "theta1"),
    Output("boom_angular_velocity", 0.0, "rad/s", "dtheta1/dt"),
    Output("spring_angle", 0.0, "rad", "theta2, torsion spring deflection at D"),
    Output("spring_angular_velocity", 0.0, "rad/s", "dtheta2/dt"),
    Output("cylinder_lever_arm", 0.0, "m", "dx/dtheta1, the cylinder's lever arm about A (eq 4.41) [m/rad]"),
    Output("cylinder_torque", 0.0, "N.m", "cylinder_force * dx/dtheta1 (eq 4.29)"),
    Output("kinetic_energy", 0.0, "J", "boom kinetic energy (eq E.13)"),
    Output("potential_energy", 0.0, "J", "gravity and torsion spring (eq E.15) plus end-stop contact energy"),
    Output("end_stop_force", 0.0, "N", "end-stop contact force on the piston, + toward larger x"),
    Output("friction_torque", 0.0, "N.m", "pivot friction torque (eq 4.32), opposing the motion"),
)
"""The motion's outputs, shared with the rigid boom (boom_dynamics.OUTPUT_NAMES)."""

ENERGY_OUTPUTS = (
    Output(
        "cylinder_mechanical_energy",
        0.0,
        "J",
        "integral of cylinder_force x dx/dt, input force: the mechanics' side of the power bond",
    ),
    Output("friction_energy", 0.0, "J", "integral of the pivot friction power tau_fric omega1 (eq 4.32)"),
    Output(
        "damping_energy", 0.0, "J", "integral of the torsion damping B_s omega2^2 and the end-stop losses"
    ),
)
"""The 2-DOF boom's energy integrals since the start (boom_dynamics.ENERGY_NAMES)."""

INERTIA_MODEL_PARAMETER = Parameter(
    "inertia_model", "thesis", description="'thesis' (eq E.14 as printed) or 'physical'"
)
INITIAL_BOOM_PARAMETERS = (
    Parameter("initial_boom_angle", -0.3, "rad", "theta1 at the start", -math.pi / 2, math.pi / 2),
    Parameter("initial_boom_angular_velocity", 0.0, "rad/s", "dtheta1/dt at the start", -10.0, 10.0),
)
"""The boom's start, shared by both mechanics FMUs (theta1 = -0.3 rad: where every thesis test starts)."""
INITIAL_SPRING_PARAMETERS = (
    Parameter(
        "initial_spring_angle_offset",
        0.0,
        "rad",
        "theta2 at the start minus its static deflection at initial_boom_angle",
        -0.01,
        0.01,
    ),
    Parameter("initial_spring_angular_velocity", 0.0, "rad/s", "dtheta2/dt at the start", -10.0, 10.0),
)
"""The torsion spring's start (the 2-DOF boom only)."""
MAX_SUBSTEP_PARAMETER = Parameter(
    "max_substep", 2.5e-4, "s", "largest integrator sub-step (implicit midpoint)", 1e-6, 0.01
)
INPUTS = (Input("cylinder_force", 0.0, "N", "cylinder force on the boom, + extends", -1e7, 1e7),)

VARIABLES = (
    *GEOMETRY_PARAMETERS,
    *PHYSICS_PARAMETERS,
    BALLAST_PARAMETER,
    INERTIA_MODEL_PARAMETER,
    *INITIAL_BOOM_PARAMETERS,
    *INITIAL_SPRING_PARAMETERS,
    MAX_SUBSTEP_PARAMETER,
    *INPUTS,
    *OUTPUTS,
    *ENERGY_OUTPUTS,
)
"""Every variable of the 2-DOF boom FMU, in declaration order."""


def geometry_of(values: object) -> BoomGeometry:
    """The cylinder triangle from an object holding the GEOMETRY_PARAMETERS as attributes (an FMU)."""
    return BoomGeometry(**{p.name: getattr(values, p.name) for p in GEOMETRY_PARAMETERS})


def boom_parameters_of(values: object, excluded: Collection[str] = ()) -> BoomParameters:
    """The constants from an object holding the parameters of this module as attributes (an FMU).

    It holds the GEOMETRY_PARAMETERS, the PHYSICS_PARAMETERS except ``excluded`` (those keep their
    defaults), ``inertia_model`` and ``ballast_mass`` [kg]; the ballast and the link-2 parameters combine by
    ``BoomParameters.with_ballast`` (``ValueError`` if both are set, naming them).
    """
    physics = {p.name: getattr(values, p.name) for p in PHYSICS_PARAMETERS if p.name not in excluded}
    return BoomParameters.with_ballast(
        float(values.ballast_mass),
        geometry=geometry_of(values),
        inertia_model=str(values.inertia_model),
        **physics,
    )


def initial_motion_outputs(
    geometry: BoomGeometry, boom_angle: float, boom_angular_velocity: float
) -> dict[str, float]:
    """The motion outputs that follow from the initial angle [rad] and rate [rad/s] alone, for a host that
    reads them during initialisation (the hydraulics' equilibrium start reads cylinder_position then)."""
    return {
        "boom_angle": float(boom_angle),
        "boom_angular_velocity": float(boom_angular_velocity),
        "cylinder_position": float(geometry.cylinder_position(boom_angle)),
        "cylinder_velocity": float(geometry.position_per_angle(boom_angle) * boom_angular_velocity),
    }


def initial_angle_problem(geometry: BoomGeometry, boom_angle: float) -> str | None:
    """A message if the initial boom angle [rad] puts the piston outside its stroke, else None."""
    low, high = geometry.boom_angle_range
    if low <= boom_angle <= high:
        return None
    outside = f"initial_boom_angle = {boom_angle!r} rad is outside the stroke"
    return f"{outside}; allowed range [{low!r}, {high!r}] rad"

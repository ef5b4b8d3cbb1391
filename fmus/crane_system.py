"""The crane system, written once: its components, the interface contract, its start point and start values.

Every other place that needs these facts imports them from here: the build (``crane_build/crane_system.py``
writes them into ``build/crane.ssp`` and ``build/crane-fmi3.ssp``), the scenarios and the monolithic
reference (``crane_scenarios``), the tests, and the tables of docs/interfaces.md (a test checks that they
list exactly :data:`CRANE_COMPONENTS`, :data:`CRANE_INTERFACE` and :data:`CRANE_CONNECTIONS`).

Plain data and plain Python: importing this module imports no FMI library and no model; only
:func:`crane_start_values` imports the mechanics package (for the static balance) and the hydraulics'
variable table. The FMUs themselves do not
import it: each is a component that declares its own variables (``fmus/<name>/fmu_variables.py``), so
that another FMU with the same interface drops in; ``tests/test_crane_system.py`` checks that their
declarations agree with the contract and the start point here.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Component:
    """A component of the crane system: its name in the system, its FMU's model name and its role."""

    name: str
    model: str  # the FMU's modelName, and ``build/fmus/<model>.fmu``
    role: str


@dataclass(frozen=True)
class ContractVariable:
    """A variable that crosses an FMU boundary: its name, causality, FMI 2.0 type, SI unit and meaning."""

    name: str
    causality: str  # "input" or "output"
    type: str  # "Real", "Integer" or "Boolean" (FMI 3.0: Float64, Int32, Boolean)
    unit: str  # "" for a Boolean or Integer
    meaning: str


COMPONENTS = (
    Component(
        "controller",
        "CraneController",
        "trajectories, position and pressure controllers, feed-forwards, mode switching; sampled at 1 ms",
    ),
    Component(
        "hydraulics", "CraneHydraulics", "servo motor and drive, pump, valves, accumulator, cylinder chambers"
    ),
    Component(
        "mechanics", "CraneMechanics", "the 2-DOF boom with its torsion spring, friction and end stops"
    ),
)
"""The components in the master's default Gauss-Seidel order (docs/interfaces.md explains it)."""

CRANE_COMPONENTS = {component.name: component.model for component in COMPONENTS}
"""Component name -> FMU model name, in the system's order."""

_V = ContractVariable
CRANE_INTERFACE: dict[str, tuple[ContractVariable, ...]] = {
    "hydraulics": (
        _V(
            "motor_speed_reference",
            "input",
            "Real",
            "rad/s",
            "speed command to the servo drive (limit 3000 rpm = 314.16 rad/s)",
        ),
        _V(
            "pocv_open",
            "input",
            "Boolean",
            "",
            "true: the pilot-operated check valves are piloted open; false: they hold the load",
        ),
        _V("cylinder_position", "input", "Real", "m", "piston position x, 0 (retracted) to 0.5 m"),
        _V("cylinder_velocity", "input", "Real", "m/s", "piston velocity dx/dt, positive extending"),
        _V(
            "cylinder_force",
            "output",
            "Real",
            "N",
            "force on the rod: the oil's p_A A_p - p_B A_r less the seals' friction, positive extending",
        ),
        _V("pressure_A", "output", "Real", "Pa", "piston-side chamber pressure (gauge)"),
        _V("pressure_B", "output", "Real", "Pa", "rod-side chamber pressure (gauge)"),
        _V("pressure_pump_A", "output", "Real", "Pa", "pump line A, between pump and POCV (gauge)"),
        _V("pressure_pump_B", "output", "Real", "Pa", "pump line B, between pump and POCV (gauge)"),
        _V(
            "pressure_accumulator",
            "output",
            "Real",
            "Pa",
            "accumulator (low-pressure reservoir) pressure (gauge)",
        ),
        _V("motor_speed", "output", "Real", "rad/s", "actual motor and pump shaft speed"),
    ),
    "mechanics": (
        _V("cylinder_force", "input", "Real", "N", "force on the piston, positive extending"),
        _V("cylinder_position", "output", "Real", "m", "piston position x"),
        _V("cylinder_velocity", "output", "Real", "m/s", "piston velocity"),
        _V("boom_angle", "output", "Real", "rad", "theta1, the boom angle measured by the rig's encoder"),
        _V("boom_angular_velocity", "output", "Real", "rad/s", "dtheta1/dt"),
        _V("spring_angle", "output", "Real", "rad", "theta2, the deflection of the torsion spring"),
        _V("spring_angular_velocity", "output", "Real", "rad/s", "dtheta2/dt"),
    ),
    "controller": (
        _V("boom_angle", "input", "Real", "rad", "measured theta1"),
        _V("pressure_A", "input", "Real", "Pa", "measured piston-side pressure"),
        _V("pressure_B", "input", "Real", "Pa", "measured rod-side pressure"),
        _V("pressure_pump_A", "input", "Real", "Pa", "measured pump line A pressure"),
        _V("pressure_accumulator", "input", "Real", "Pa", "measured accumulator pressure"),
        _V("motor_speed", "input", "Real", "rad/s", "measured motor speed"),
        _V(
            "active_holding",
            "input",
            "Boolean",
            "",
            "the operator's active-holding request (the thesis' AHI)",
        ),
        _V("motor_speed_reference", "output", "Real", "rad/s", "speed command to the drive"),
        _V("pocv_open", "output", "Boolean", "", "command to pilot the POCVs open"),
        _V("boom_angle_reference", "output", "Real", "rad", "theta1 reference of the trajectory"),
        _V(
            "cylinder_position_reference",
            "output",
            "Real",
            "m",
            "the cylinder position that corresponds to the theta1 reference",
        ),
        _V("mode", "output", "Integer", "", "which controller is active (values on the controller's page)"),
    ),
}
"""The interface contract (docs/interfaces.md): every variable that crosses an FMU boundary, per component, in
the order of the docs' tables. A vendor FMU that declares these drops in for ours."""
del _V

CRANE_CONNECTIONS: tuple[tuple[str, str], ...] = (
    ("controller.motor_speed_reference", "hydraulics.motor_speed_reference"),
    ("controller.pocv_open", "hydraulics.pocv_open"),
    ("mechanics.cylinder_position", "hydraulics.cylinder_position"),
    ("mechanics.cylinder_velocity", "hydraulics.cylinder_velocity"),
    ("hydraulics.cylinder_force", "mechanics.cylinder_force"),
    ("mechanics.boom_angle", "controller.boom_angle"),
    ("hydraulics.pressure_A", "controller.pressure_A"),
    ("hydraulics.pressure_B", "controller.pressure_B"),
    ("hydraulics.pressure_pump_A", "controller.pressure_pump_A"),
    ("hydraulics.pressure_accumulator", "controller.pressure_accumulator"),
    ("hydraulics.motor_speed", "controller.motor_speed"),
)
"""Every connection of the crane system, output -> input ("component.variable")."""

UNCONNECTED_INPUTS = ("controller.active_holding",)
"""Contract inputs nothing in the system feeds: the operator's active-holding request, bound in the SSD."""

START_BOOM_ANGLE = -0.3
"""[rad] theta10, where every thesis test starts (the linearisation point, section 6.4)."""


def rest_holding_force(boom_angle: float = START_BOOM_ANGLE, ballast_mass: float | None = None) -> float:
    """[N] The rest-state holding force: the cylinder force that holds the boom at rest at ``boom_angle``.

    The mechanics' static balance (eq 4.37-4.38 at rest, friction free) of the thesis' boom, or of one with
    ``ballast_mass`` [kg] (M4, eq B.5; ``BoomParameters.with_ballast``): 23 370 N, 70.8 bar on the piston, at
    -0.3 rad with the thesis' 320 kg. ``ValueError`` from the mechanics for an angle or ballast they refuse.
    """
    from fmus.mechanics import BoomParameters, static_cylinder_force

    if ballast_mass is None:
        return static_cylinder_force(boom_angle, BoomParameters())
    return static_cylinder_force(boom_angle, BoomParameters.with_ballast(float(ballast_mass)))


def crane_start_values(boom_angle: float = START_BOOM_ANGLE) -> dict[str, dict[str, float | int | bool]]:
    """Parameter values, by component, that start the crane at rest in equilibrium at ``boom_angle`` [rad].

    The hydraulics start at rest (``initialization_mode`` 1, ``InitializationMode.EQUILIBRIUM``) with the
    cylinder force that holds the boom there (:func:`rest_holding_force`), the mechanics at rest with the
    spring at its static deflection, and the operator's active-holding request, an input nothing in the
    system feeds, on. ``build/crane.ssp`` binds them, so that the system file itself starts in equilibrium in
    any master.
    """
    from fmus.hydraulics.fmu_variables import InitializationMode

    return {
        "hydraulics": {
            "initialization_mode": int(InitializationMode.EQUILIBRIUM),
            "initial_cylinder_force": rest_holding_force(boom_angle),
        },
        "mechanics": {"initial_boom_angle": boom_angle},
        "controller": {"active_holding": True},
    }


def system_start_values(boom_angle: float = START_BOOM_ANGLE) -> dict[str, float | int | bool]:
    """:func:`crane_start_values` as ``"component.variable" -> value``, as the master's ``parameters=``."""
    return {
        f"{component}.{name}": value
        for component, values in crane_start_values(boom_angle).items()
        for name, value in values.items()
    }

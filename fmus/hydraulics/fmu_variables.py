"""The hydraulics FMU's variable table and what its parameters mean for the model's start.

Plain Python, without FMI: the FMU class (``fmu.py``) declares :data:`VARIABLES` in this order (the order of
the value references) and builds its start state with :func:`initial_state_of`; the monolithic reference
(crane_scenarios/monolithic.py) calls the same function with the same parameter values, so that both start
from the same state. The model's own parameters are the table ``parameters.PARAMETERS``.
"""

from collections.abc import Iterable, Mapping
from enum import IntEnum

import numpy as np

from ..common.fmu_support import Input, Output, Parameter
from .equilibrium import equilibrium_state
from .parameters import PARAMETERS, ParameterSpec
from .simulation import POSITION_MARGIN, SHARED_OUTPUT_NAMES, VELOCITY_LIMIT, InitialState


class InitializationMode(IntEnum):
    """``initialization_mode``: how the hydraulics start."""

    GIVEN = 0  # the initial_* parameters as given
    EQUILIBRIUM = 1  # at rest in equilibrium with initial_cylinder_force at the start position


NOMINAL_HOLDING_FORCE = 75.1e5 * 0.0033 - 3.0e5 * 0.0024
"""[N] p_A A_p - p_B A_r (eq 4.28) of the model notes' static balance at theta10 = -0.3 rad (p_A = 75.1 bar,
p_B = 3 bar): the default ``initial_cylinder_force``. The crane system binds the mechanics' own static balance
instead (``fmus.crane_system.rest_holding_force``, 23 370 N)."""

_DEFAULTS = {spec.name: spec.default for spec in PARAMETERS}
_SPEED_LIMIT = _DEFAULTS["motor_speed_limit"]
_STROKE = _DEFAULTS["cylinder_stroke"]
_INITIAL = InitialState()
_PRESSURE_RANGE = (-1.0e5, 1.0e8)


def declared_parameters(specs: Iterable[ParameterSpec]) -> tuple[Parameter, ...]:
    """The FMU parameters of rows of a parameter table, each described with its source."""
    return tuple(
        Parameter(
            spec.name,
            float(spec.default),
            spec.unit,
            f"{spec.description} ({spec.source})",
            spec.minimum,
            spec.maximum,
        )
        for spec in specs
    )


MODEL_PARAMETERS = declared_parameters(PARAMETERS)
"""The model's parameters (parameters.PARAMETERS), each described with its source."""

START_PARAMETERS = (
    Parameter(
        "initialization_mode",
        int(InitializationMode.EQUILIBRIUM),
        "",
        "0: initial_* parameters as given; 1: at rest in "
        "equilibrium with initial_cylinder_force at the start position",
        0,
        len(InitializationMode) - 1,
    ),
    Parameter(
        "initial_cylinder_force",
        NOMINAL_HOLDING_FORCE,
        "N",
        "static cylinder force of the rest state (mode 1)",
        -1.0e6,
        1.0e6,
    ),
    Parameter(
        "initial_pressure_A",
        _INITIAL.pressure_A,
        "Pa",
        "p_A at the start (initialization_mode 0)",
        *_PRESSURE_RANGE,
    ),
    Parameter("initial_pressure_B", _INITIAL.pressure_B, "Pa", "p_B at the start (mode 0)", *_PRESSURE_RANGE),
    Parameter(
        "initial_pressure_pump_A",
        _INITIAL.pressure_pump_A,
        "Pa",
        "p_PA at the start (mode 0)",
        *_PRESSURE_RANGE,
    ),
    Parameter(
        "initial_pressure_pump_B",
        _INITIAL.pressure_pump_B,
        "Pa",
        "p_PB at the start (mode 0)",
        *_PRESSURE_RANGE,
    ),
    Parameter(
        "initial_pressure_accumulator",
        _INITIAL.pressure_accumulator,
        "Pa",
        "p_acc at the start, both modes: it sets the accumulator's oil fill",
        *_PRESSURE_RANGE,
    ),
    Parameter(
        "initial_pressure_pilot",
        _INITIAL.pressure_pilot,
        "Pa",
        "p_3/2 at the start (mode 0)",
        *_PRESSURE_RANGE,
    ),
    Parameter("initial_spool_position", 1.0, "1", "x_v at the start (mode 0)", 0.0, 1.0),
    Parameter(
        "initial_motor_speed", 0.0, "rad/s", "omega at the start (mode 0)", -_SPEED_LIMIT, _SPEED_LIMIT
    ),
)
"""The parameters that set the start state (:func:`initial_state_of`)."""

INPUTS = (
    Input(
        "motor_speed_reference",
        0.0,
        "rad/s",
        "omega_ref, speed reference of the drive",
        -_SPEED_LIMIT,
        _SPEED_LIMIT,
    ),
    Input("pocv_open", True, "", "true: the 3/2 valve pilots the POCVs open"),
    Input(
        "cylinder_position",
        0.25,
        "m",
        "piston position x, 0 fully retracted",
        -POSITION_MARGIN,
        _STROKE + POSITION_MARGIN,
    ),
    Input("cylinder_velocity", 0.0, "m/s", "piston velocity dx/dt", -VELOCITY_LIMIT, VELOCITY_LIMIT),
)

OUTPUTS = (
    Output(
        "cylinder_force",
        0.0,
        "N",
        "force on the rod: p_A A_p - p_B A_r (eq 4.28) less seal_friction_force, at the input velocity",
    ),
    Output("pressure_A", 0.0, "Pa", "piston-side chamber pressure, gauge"),
    Output("pressure_B", 0.0, "Pa", "rod-side chamber pressure, gauge"),
    Output("pressure_pump_A", 0.0, "Pa", "pump line A pressure p_PA, gauge"),
    Output("pressure_pump_B", 0.0, "Pa", "pump line B pressure p_PB, gauge"),
    Output("pressure_accumulator", 0.0, "Pa", "accumulator pressure, gauge"),
    Output("motor_speed", 0.0, "rad/s", "omega_act, motor and pump speed (eq 4.3)"),
    Output("motor_shaft_power", 0.0, "W", "K_V (p_PA - p_PB) omega; > 0: the motor drives the pump"),
    Output("hydraulic_power_A", 0.0, "W", "p_A times the oil flow into chamber A"),
    Output("hydraulic_power_B", 0.0, "W", "p_B times the oil flow into chamber B"),
    Output("motor_energy_delivered", 0.0, "J", "integral of the positive shaft power"),
    Output("motor_energy_recovered", 0.0, "J", "integral of the negative shaft power, counted positive"),
    Output("hydraulic_energy_A", 0.0, "J", "integral of hydraulic_power_A"),
    Output("hydraulic_energy_B", 0.0, "J", "integral of hydraulic_power_B"),
    Output("pressure_pilot", 0.0, "Pa", "pilot volume pressure p_3/2 behind the 3/2 valve, gauge"),
    Output("spool_position", 0.0, "1", "3/2 valve spool position x_v (1: POCVs piloted open)"),
    Output("motor_acceleration", 0.0, "rad/s2", "d omega / dt"),
    Output(
        "seal_friction_force",
        0.0,
        "N",
        "F_s: the cylinder seals' friction, with the sign of the input velocity (common/seal_friction.py)",
    ),
    # the energy audit (energy_audit.py): integrals from the start, and the stored energy now
    Output("electrical_energy_input", 0.0, "J", "drawn by the drive from its supply (P_dc > 0)"),
    Output("electrical_energy_recovered", 0.0, "J", "braking energy the drive feeds back to its supply"),
    Output("brake_resistor_energy", 0.0, "J", "braking energy burnt in the drive's brake resistor"),
    Output("motor_loss_energy", 0.0, "J", "copper, iron and friction losses of the servo motor"),
    Output("converter_loss_energy", 0.0, "J", "losses of the frequency converter"),
    Output("pump_friction_energy", 0.0, "J", "hydro-mechanical losses of the pump, T_loss omega"),
    Output(
        "pump_leakage_energy",
        0.0,
        "J",
        "volumetric losses of the pump: internal and external leakage flow x pressure difference",
    ),
    Output("pocv_throttling_energy", 0.0, "J", "flow x pressure drop in the POCVs no. 10"),
    Output("check_valve_throttling_energy", 0.0, "J", "flow x pressure drop in the check valves no. 5"),
    Output("relief_valve_throttling_energy", 0.0, "J", "flow x pressure drop in the relief valves no. 12"),
    Output(
        "orifice_throttling_energy", 0.0, "J", "flow x pressure drop in the orifice (POCV 4, filter, cooler)"
    ),
    Output("directional_valve_throttling_energy", 0.0, "J", "flow x pressure drop in the 3/2 valve no. 11"),
    Output(
        "cylinder_hydraulic_energy",
        0.0,
        "J",
        "integral of cylinder_force xdot, input velocity: the hydraulics' side of the power bond",
    ),
    Output(
        "swept_compression_energy",
        0.0,
        "J",
        "integral of (e(p_A) A_p - e(p_B) A_r) dx: compression energy of the oil the piston sweeps (eq 4.23)",
    ),
    Output("seal_friction_energy", 0.0, "J", "integral of seal_friction_force xdot (>= 0), the seals' loss"),
    Output(
        "converter_no_load_energy",
        0.0,
        "J",
        "the converter's no-load loss P_0 integrated while the drive is enabled",
    ),
    Output(
        "pump_pressure_friction_energy",
        0.0,
        "J",
        "the pump's pressure-dependent friction, C_f K_V |p_PA - p_PB| |omega| integrated",
    ),
    Output(
        "rotor_kinetic_energy",
        0.0,
        "J",
        "the drive rotor's kinetic energy: J_rotor alpha omega integrated (J_rotor omega^2 / 2 to the "
        "quadrature's accuracy)",
    ),
    Output("oil_compression_energy", 0.0, "J", "compression energy stored in the chambers, lines and pilot"),
    Output("accumulator_energy", 0.0, "J", "energy stored in the accumulator (gas and oil)"),
)
"""The outputs both cranes have (simulation.SHARED_OUTPUT_NAMES)."""
assert tuple(output.name for output in OUTPUTS) == SHARED_OUTPUT_NAMES  # the model fills them in this order

VARIABLES = (
    *MODEL_PARAMETERS,
    *START_PARAMETERS,
    *INPUTS,
    *OUTPUTS,
)
"""Every variable of the hydraulics FMU, in declaration order."""


def initial_state_of(
    values: Mapping[str, float | int], parameters: np.ndarray, cylinder_position: float, pocv_open: bool
) -> np.ndarray:
    """The model state at the start (simulation.STATE_SIZE values) for the FMU's initialisation parameters.

    ``values``: the START_PARAMETERS by name; ``parameters``: the parameter array
    (parameters.parameter_array); the cylinder position x [m] and the POCV command at the start.
    InitializationMode.EQUILIBRIUM: at rest in equilibrium with ``initial_cylinder_force`` [N] at x (the
    accumulator at ``initial_pressure_accumulator``); GIVEN: the ``initial_*`` values as given.
    """
    if values["initialization_mode"] == InitializationMode.EQUILIBRIUM:
        return equilibrium_state(
            parameters,
            values["initial_cylinder_force"],
            cylinder_position,
            values["initial_pressure_accumulator"],
            pocv_open,
        )
    return InitialState(
        values["initial_pressure_A"],
        values["initial_pressure_B"],
        values["initial_pressure_pump_A"],
        values["initial_pressure_pump_B"],
        values["initial_pressure_accumulator"],
        values["initial_pressure_pilot"],
        values["initial_spool_position"],
        values["initial_motor_speed"],
        cylinder_position=cylinder_position,
    ).as_array()

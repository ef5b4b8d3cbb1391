"""The valve-controlled hydraulics FMU's variable table: the pump-controlled FMU's, with the valve's.

The same inputs, start parameters and outputs as CraneHydraulics (fmus/hydraulics/fmu_variables.py),
so that the crane's system file, controller and scenarios run it unchanged; the valve's parameters
(parameters.VALVE_CONTROL_PARAMETERS) and four outputs follow. Where a pump-side variable means something
else here, its description says what.
"""

from dataclasses import replace

from ..common.fmu_support import Output
from ..hydraulics.fmu_variables import (
    INPUTS,
    MODEL_PARAMETERS,
    OUTPUTS,
    START_PARAMETERS,
    declared_parameters,
)
from ..hydraulics.parameters import PARAMETERS, VALVE_CONTROL_PARAMETERS
from ..hydraulics.simulation import VALVE_OUTPUT_NAMES

_MEANING_HERE = {
    "motor_natural_frequency": "omega_n of the flow demand's response to the speed reference (the valve "
    "assumed as fast as the rig's servo drive)",
    "motor_damping_ratio": "zeta of the flow demand's response to the speed reference",
    "motor_speed_limit": "largest flow demand, as a speed of the rig's pump (3000 rpm)",
    "motor_acceleration_limit": "largest rate of the flow demand, as a pump acceleration",
    "pump_displacement": "K_V: the flow demand per rad/s of the speed reference (the rig's pump)",
    "pump_volumetric_efficiency": "eta_p: factor on the flow demand K_V omega",
    "pump_internal_leakage_coefficient": "K_L,int of the supply pump: its leakage loss only",
    "pump_external_leakage_coefficient": "K_L,ext of the supply pump: its leakage loss only",
    "pump_leakage_multiplier": "factor on the supply pump's leakage coefficients",
    "pump_viscous_friction_coefficient": "B_p: the supply pump's loss torque per speed",
    "pump_coulomb_friction_torque": "T_c,p: the supply pump's speed-independent loss torque",
    "motor_copper_loss_coefficient": "k_cu of the supply pump's motor",
    "motor_iron_loss_coefficient": "k_fe of the supply pump's motor",
    "motor_friction_torque": "T_fr of the supply pump's motor",
    "converter_efficiency": "eta_c of the supply pump's converter",
    "converter_no_load_power": "P_0 of the supply pump's converter, drawn throughout (the drive is always "
    "on)",
    "pump_pressure_friction_coefficient": "C_f of the supply pump: loss torque C_f K_V |p_S - p_T| at its "
    "full displacement K_V, whatever the swash plate's angle",
    "drive_rotor_inertia": "J_rotor of the supply pump's drive (at the constant omega_S it needs no J_rotor "
    "alpha)",
    "drive_regeneration_share": "share of the supply drive's braking power fed back (it never brakes)",
    "pump_line_volume_A": "V_PA: the line between the proportional valve and POCV A",
    "pump_line_volume_B": "V_PB: the line between the proportional valve and POCV B",
}
_OUTPUT_MEANING_HERE = {
    "pressure_pump_A": "line A pressure p_PA between the valve and POCV A, gauge",
    "pressure_pump_B": "line B pressure p_PB between the valve and POCV B, gauge",
    "motor_speed": "the flow demand as a speed of the rig's pump, Q_d / (K_V eta_p)",
    "motor_shaft_power": "shaft power of the supply pump without its friction: (Q_S + Q_L) (p_S - p_T)",
    "motor_energy_delivered": "integral of motor_shaft_power",
    "motor_energy_recovered": "0: the valve-controlled crane recovers nothing",
    "motor_acceleration": "rate of the flow demand, as a pump acceleration",
    "electrical_energy_input": "drawn by the supply pump's drive",
    "motor_loss_energy": "losses of the supply pump's motor",
    "converter_loss_energy": "losses of the supply pump's converter",
    "pump_friction_energy": "hydro-mechanical losses of the supply pump",
    "pump_leakage_energy": "volumetric losses of the supply pump: its leakage at p_S",
    "converter_no_load_energy": "the no-load loss P_0 of the supply pump's converter, integrated",
    "pump_pressure_friction_energy": "the supply pump's pressure-dependent friction, C_f K_V |p_S - p_T| "
    "omega_S integrated",
    "rotor_kinetic_energy": "J_rotor alpha omega_S integrated: 0, the supply pump turns at constant speed",
}


def _with_meaning(variable, meanings, sources=None):
    """The variable with its meaning here, and its source where it has one."""
    meaning = meanings.get(variable.name)
    if meaning is None:
        return variable
    source = (sources or {}).get(variable.name)
    return replace(variable, description=meaning if source is None else f"{meaning} ({source})")


_SOURCES = {spec.name: spec.source for spec in PARAMETERS}
MODEL_PARAMETERS_HERE = tuple(
    _with_meaning(variable, _MEANING_HERE, _SOURCES) for variable in MODEL_PARAMETERS
)
VALVE_PARAMETERS = declared_parameters(
    spec
    for spec in VALVE_CONTROL_PARAMETERS
    if spec.name != "line_supply"  # the model class sets it
)
"""The valve's own parameters (parameters.VALVE_CONTROL_PARAMETERS)."""

VALVE_OUTPUTS = (
    Output(
        "proportional_valve_opening",
        0.0,
        "1",
        "spool opening u, -1 to 1 (> 0: P to line A and line B to tank)",
    ),
    Output("supply_flow", 0.0, "m3/s", "Q_S: flow the supply delivers through the P port"),
    Output(
        "proportional_valve_throttling_energy",
        0.0,
        "J",
        "flow x pressure drop in the proportional valve's metering edges",
    ),
    Output(
        "pressure_supply",
        0.0,
        "Pa",
        "p_S: the supply pump's outlet pressure over the coming step, gauge (supply_pressure at constant "
        "pressure; with load sensing the load pressure plus the margin as its compensator has reached it)",
    ),
)
OUTPUTS_HERE = (*(_with_meaning(output, _OUTPUT_MEANING_HERE) for output in OUTPUTS), *VALVE_OUTPUTS)
assert tuple(output.name for output in OUTPUTS_HERE) == VALVE_OUTPUT_NAMES  # the model fills them in order

VARIABLES = (*MODEL_PARAMETERS_HERE, *VALVE_PARAMETERS, *START_PARAMETERS, *INPUTS, *OUTPUTS_HERE)
"""Every variable of the valve-controlled hydraulics FMU, in declaration order."""
MODEL_PARAMETER_NAMES = tuple(variable.name for variable in (*MODEL_PARAMETERS, *VALVE_PARAMETERS))
"""The parameters the model is built from (the rest set its start state)."""

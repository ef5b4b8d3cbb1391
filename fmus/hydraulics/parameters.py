"""Parameters of the motor-hydraulics model: one table with value, unit, allowed range and source.

Every parameter is declared once in :data:`PARAMETERS`. The compiled kernels receive the values as one
float64 array; the module constants below (``PISTON_AREA`` and so on) are the positions in that array, so a
kernel reads ``parameters[PISTON_AREA]``. :func:`parameter_array` builds the array from defaults and
overrides, and checks every value against its range.

Sources: thesis appendix A and section numbers; "notes N" is item N of the project's model notes (the
thesis' typos and gaps and the values chosen for them). SI units throughout; pressures are gauge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..common import oil_properties, seal_friction

__all__ = [
    "PARAMETERS",
    "VALVE_CONTROL_PARAMETERS",
    "ParameterSpec",
    "default_parameters",
    "parameter_array",
    "parameter_index",
]


@dataclass(frozen=True)
class ParameterSpec:
    """One model parameter: name, default value, unit, allowed range [minimum, maximum] and origin."""

    name: str
    default: float
    unit: str
    minimum: float
    maximum: float
    description: str
    source: str


_RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
_LITRE_PER_MINUTE = 1.0e-3 / 60.0  # m^3/s per l/min
_BAR = 1.0e5  # Pa per bar

PARAMETERS: tuple[ParameterSpec, ...] = (
    # --- motor and drive (thesis section 4.1) ---
    ParameterSpec(
        "motor_natural_frequency",
        754.0,
        "rad/s",
        10.0,
        1.0e4,
        "omega_n,m: eigenfrequency of the second-order speed response",
        "eq 4.4",
    ),
    ParameterSpec(
        "motor_damping_ratio",
        0.5,
        "1",
        0.05,
        0.95,
        "zeta_m: damping ratio of the speed response (underdamped)",
        "eq 4.4",
    ),
    ParameterSpec(
        "motor_speed_limit",
        3000.0 * _RPM,
        "rad/s",
        1.0,
        1000.0,
        "largest motor speed magnitude (3000 rpm)",
        "notes 4",
    ),
    ParameterSpec(
        "motor_acceleration_limit",
        9948.0,
        "rad/s2",
        1.0,
        1.0e6,
        "largest motor acceleration magnitude (the thesis' 'Saturation = 9948')",
        "eq 4.4, notes 4",
    ),
    ParameterSpec(
        "motor_input_delay",
        0.0,
        "s",
        0.0,
        0.5,
        "pure delay of the speed reference (thesis chapter 13, future work)",
        "chapter 13",
    ),
    # --- pump (section 4.2.1) ---
    ParameterSpec(
        "pump_displacement",
        1.6e-6,
        "m3/rad",
        1.0e-8,
        1.0e-4,
        "K_V: displacement per radian (V_g / 2 pi, slightly reduced, eq 4.6)",
        "appendix A",
    ),
    ParameterSpec(
        "pump_volumetric_efficiency",
        1.0,
        "1",
        0.5,
        1.0,
        "eta_p: volumetric efficiency, K_V eta_p omega delivered while pumping (K_V already includes it)",
        "notes 3",
    ),
    ParameterSpec(
        "pump_internal_leakage_coefficient",
        2.03e-13,
        "m3/(s.Pa)",
        0.0,
        1.0e-10,
        "K_L,int: laminar leakage PA -> PB inside the pump",
        "appendix A, notes 1-2",
    ),
    ParameterSpec(
        "pump_external_leakage_coefficient",
        3.96e-14,
        "m3/(s.Pa)",
        0.0,
        1.0e-10,
        "K_L,ext: laminar leakage from each port to the case (drains to the accumulator)",
        "appendix A, notes 1-2",
    ),
    ParameterSpec(
        "pump_leakage_multiplier",
        1.0,
        "1",
        0.0,
        10.0,
        "factor on both leakage coefficients (measured 1.25x-6.35x, Table 5.1)",
        "Table 5.1",
    ),
    # --- losses of the pump and the drive: no effect on the motion, only on the energy audit ---
    ParameterSpec(
        "pump_viscous_friction_coefficient",
        1.0e-3,
        "N.m.s/rad",
        0.0,
        1.0,
        "B_p: hydro-mechanical loss torque per speed (0.31 N m at 3000 rpm)",
        "assumed, see docs",
    ),
    ParameterSpec(
        "pump_coulomb_friction_torque",
        0.5,
        "N.m",
        0.0,
        100.0,
        "T_c,p: speed-independent hydro-mechanical loss torque (with B_p 95 % at 100 bar, 3000 rpm)",
        "assumed, see docs",
    ),
    ParameterSpec(
        "pump_pressure_friction_coefficient",
        0.02,
        "1",
        0.0,
        0.2,
        "C_f: loss torque per ideal torque K_V |dp| (sliding pairs pressed by the pressure)",
        "assumed, see docs: the Coulomb term C_f V dp of Wilson's and McCandlish-Dorey's pump loss models",
    ),
    ParameterSpec(
        "motor_copper_loss_coefficient",
        1.0,
        "W/(N.m)2",
        0.0,
        100.0,
        "k_cu: winding losses per squared shaft torque, 3 R_ph / k_t^2",
        "assumed, see docs",
    ),
    ParameterSpec(
        "motor_iron_loss_coefficient",
        3.0e-4,
        "W.s2/rad2",
        0.0,
        1.0,
        "k_fe: iron (eddy-current) losses per squared speed (30 W at 3000 rpm)",
        "assumed, see docs",
    ),
    ParameterSpec(
        "motor_friction_torque",
        0.05,
        "N.m",
        0.0,
        10.0,
        "T_fr: bearing and seal friction of the motor",
        "assumed, see docs",
    ),
    ParameterSpec(
        "converter_efficiency",
        0.97,
        "1",
        0.5,
        1.0,
        "eta_c: of the frequency converter, both power directions",
        "assumed, see docs",
    ),
    ParameterSpec(
        "converter_no_load_power",
        30.0,
        "W",
        0.0,
        1000.0,
        "P_0: the converter's no-load loss (control electronics, fan, DC link), drawn while it is enabled",
        "assumed, see docs: 0.3 % of a 10 kW converter",
    ),
    ParameterSpec(
        "drive_regeneration_share",
        1.0,
        "1",
        0.0,
        1.0,
        "share of the braking power fed back (1: regenerative drive, 0: all in the brake resistor)",
        "assumed, see docs",
    ),
    ParameterSpec(
        "drive_rotor_inertia",
        3.0e-3,
        "kg.m2",
        0.0,
        0.1,
        "J_rotor: the motor's rotor with the pump's rotating group; the drive delivers J_rotor alpha besides",
        "assumed, see docs: a 70 mm-frame servo motor of 20-30 N m as the rig's MSK071E (thesis 2.1)",
    ),
    # --- cylinder (section 4.2.4, appendix A) ---
    ParameterSpec("piston_area", 0.0033, "m2", 1.0e-5, 1.0, "A_p: piston-side area", "appendix A"),
    ParameterSpec("rod_side_area", 0.0024, "m2", 1.0e-5, 1.0, "A_r: rod-side (annulus) area", "appendix A"),
    ParameterSpec("cylinder_stroke", 0.5, "m", 0.01, 5.0, "L_c: stroke length", "appendix A"),
    ParameterSpec(
        "dead_volume_A", 3.31e-5, "m3", 1.0e-7, 1.0, "V_01: A-chamber volume at x = 0", "appendix A"
    ),
    ParameterSpec(
        "dead_volume_B", 3.31e-5, "m3", 1.0e-7, 1.0, "V_02: B-chamber volume at x = L_c", "appendix A"
    ),
    ParameterSpec(
        "hose_volume_A",
        8.2e-4,
        "m3",
        0.0,
        1.0,
        "hose volume between POCV and cylinder, A side (calibrated: 12 rad/s resonance)",
        "notes 11",
    ),
    ParameterSpec(
        "hose_volume_B",
        0.0,
        "m3",
        0.0,
        1.0,
        "hose volume between POCV and cylinder, B side",
        "not in the thesis",
    ),
    # --- the cylinder's seal friction (fmus/common/seal_friction.py), taken from the force on the rod ---
    ParameterSpec(
        "seal_friction_preload",
        seal_friction.PRELOAD_FORCE,
        "N",
        0.0,
        500.0,
        "F_s0: the seals' Coulomb friction at zero pressure (their squeeze)",
        "assumed, see docs/hydraulics.md",
    ),
    ParameterSpec(
        "seal_friction_coefficient_A",
        seal_friction.PRESSURE_COEFFICIENT_A,
        "N/Pa",
        0.0,
        5.0e-5,
        "k_A: the seals' Coulomb friction per pascal in chamber A (2 N/bar)",
        "assumed, see docs/hydraulics.md",
    ),
    ParameterSpec(
        "seal_friction_coefficient_B",
        seal_friction.PRESSURE_COEFFICIENT_B,
        "N/Pa",
        0.0,
        5.0e-5,
        "k_B: the seals' Coulomb friction per pascal in chamber B (2 N/bar)",
        "assumed, see docs/hydraulics.md",
    ),
    ParameterSpec(
        "seal_friction_threshold_velocity",
        seal_friction.THRESHOLD_VELOCITY,
        "m/s",
        2.5e-4,
        1.0e-2,
        "v_band: half width of the friction's linear band around v = 0 (eq 4.32's band at the piston; no "
        "narrower, the explicit coupling's limit at 1 ms)",
        "assumed, see docs/hydraulics.md",
    ),
    # --- pump lines (figure 4.3) ---
    ParameterSpec(
        "pump_line_volume_A",
        5.57e-4,
        "m3",
        1.0e-7,
        1.0,
        "V_PA: pump-side line volume, A side, including the 3/2-valve pilot volume",
        "notes 10",
    ),
    ParameterSpec(
        "pump_line_volume_B", 5.57e-4, "m3", 1.0e-7, 1.0, "V_PB: pump-side line volume, B side", "notes 10"
    ),
    ParameterSpec(
        "pilot_volume",
        1.14e-4,
        "m3",
        1.0e-7,
        1.0,
        "V_3/2: pilot line volume behind the 3/2 valve, taken out of V_PA (calibrated)",
        "appendix I, notes 15",
    ),
    # --- oil (eq 4.26) ---
    ParameterSpec(
        "oil_bulk_modulus",
        oil_properties.PURE_OIL_BULK_MODULUS,
        "Pa",
        1.0e7,
        1.0e10,
        "beta_oil: bulk modulus of air-free oil",
        "appendix A",
    ),
    ParameterSpec(
        "air_volume_fraction",
        oil_properties.AIR_VOLUME_FRACTION,
        "1",
        0.0,
        0.2,
        "epsilon_air: volume fraction of entrained air",
        "appendix A",
    ),
    ParameterSpec(
        "air_adiabatic_constant",
        oil_properties.AIR_ADIABATIC_CONSTANT,
        "1",
        1.0,
        2.0,
        "c_ad: adiabatic constant of the entrained air",
        "appendix A",
    ),
    ParameterSpec(
        "bulk_modulus_cap",
        oil_properties.BULK_MODULUS_CAP,
        "Pa",
        1.0e7,
        1.0e10,
        "upper limit of beta_eff (10000 bar)",
        "section 4.2.4, notes 9",
    ),
    # --- check valves no. 5 (eq 4.7-4.9), accumulator -> PA and accumulator -> PB ---
    ParameterSpec(
        "check_valve_flow_coefficient",
        51.0 * _LITRE_PER_MINUTE / math.sqrt(1.0 * _BAR),
        "m3/(s.Pa^0.5)",
        1.0e-9,
        1.0e-3,
        "Q_cv,n / sqrt(dp_cv,n): 51 l/min at 1 bar",
        "eq 4.7, notes 5",
    ),
    ParameterSpec("check_valve_cracking_pressure", 0.1 * _BAR, "Pa", 0.0, 1.0e6, "p_cv,cp", "section 4.2.2"),
    ParameterSpec(
        "check_valve_full_opening_pressure", 0.4 * _BAR, "Pa", 1.0, 2.0e6, "p_cv,cpe", "section 4.2.2"
    ),
    # --- pilot-operated check valves no. 10 (appendix D, eq D.1-D.3) ---
    ParameterSpec(
        "pocv_flow_coefficient",
        120.0 * _LITRE_PER_MINUTE / math.sqrt(5.0 * _BAR),
        "m3/(s.Pa^0.5)",
        1.0e-9,
        1.0e-3,
        "fully open: about 120 l/min at 5 bar",
        "notes 6",
    ),
    ParameterSpec(
        "pocv_cracking_pressure",
        2.0 * _BAR,
        "Pa",
        0.0,
        2.0e6,
        "opening starts at this Delta p_ABCD (assumed; the data sheet is missing)",
        "notes 6",
    ),
    ParameterSpec(
        "pocv_full_opening_pressure",
        4.0 * _BAR,
        "Pa",
        1.0,
        4.0e6,
        "fully open at this Delta p_ABCD (assumed)",
        "notes 6",
    ),
    ParameterSpec(
        "pocv_pilot_area_ratio",
        4.0,
        "1",
        0.5,
        20.0,
        "R_cv: pilot piston to poppet area ratio",
        "eq D.3, notes 6",
    ),
    # --- orifice: POCV no. 4 + filter + cooler (appendix D) between PB and the accumulator ---
    ParameterSpec(
        "orifice_laminar_resistance",
        1.0e8,
        "Pa.s/m3",
        1.0e5,
        1.0e12,
        "laminar part (filter, cooler)",
        "notes 7",
    ),
    ParameterSpec(
        "orifice_flow_coefficient",
        1.0e-3 / math.sqrt(7.0 * _BAR),
        "m3/(s.Pa^0.5)",
        1.0e-9,
        1.0e-3,
        "turbulent part: 60 l/min at 7 bar (a size-1 check cartridge; assumed)",
        "notes 7",
    ),
    # --- 3/2 directional valve no. 11 (appendix I) ---
    ParameterSpec(
        "directional_valve_flow_coefficient",
        5.0e-7,
        "m3/(s.Pa^0.5)",
        1.0e-10,
        1.0e-3,
        "K_3/2: about 20 l/min at 4 bar",
        "eq I.1, notes 15",
    ),
    ParameterSpec(
        "directional_valve_time_constant",
        0.025,
        "s",
        1.0e-4,
        1.0,
        "first-order spool lag",
        "appendix I, notes 15",
    ),
    ParameterSpec(
        "directional_valve_overlap",
        0.5,
        "1",
        0.0,
        0.9,
        "spool overlap: a port opens only for x_v beyond it (0: the thesis' x_v, 1 - x_v)",
        "assumed, see docs",
    ),
    # --- pressure relief valves no. 12, PA -> accumulator and PB -> accumulator ---
    ParameterSpec(
        "relief_valve_cracking_pressure",
        200.0 * _BAR,
        "Pa",
        1.0e6,
        1.0e8,
        "cracking pressure difference to the accumulator",
        "Table 2.1, notes 17",
    ),
    ParameterSpec(
        "relief_valve_regulation_range",
        10.0 * _BAR,
        "Pa",
        1.0e4,
        1.0e7,
        "pressure rise above cracking to full opening (assumed)",
        "notes 17",
    ),
    ParameterSpec(
        "relief_valve_flow_coefficient",
        60.0 * _LITRE_PER_MINUTE / math.sqrt(210.0 * _BAR),
        "m3/(s.Pa^0.5)",
        1.0e-10,
        1.0e-3,
        "fully open: 60 l/min at 210 bar (assumed)",
        "notes 17",
    ),
    # --- every sqrt orifice in series with a laminar resistance (hoses) ---
    ParameterSpec(
        "valve_laminar_resistance",
        2.0e7,
        "Pa.s/m3",
        1.0e5,
        1.0e11,
        "laminar resistance in series with each sqrt orifice (0.1 bar at 30 l/min)",
        "model notes, 'what the numbers look like'",
    ),
    # --- accumulator no. 6 (eq 4.10-4.22) ---
    ParameterSpec(
        "accumulator_volume", 0.0092, "m3", 1.0e-5, 1.0, "V_acc: gas volume at precharge", "appendix A"
    ),
    ParameterSpec(
        "accumulator_dead_volume", 5.0e-5, "m3", 1.0e-7, 1.0, "V_0,acc: oil volume at full gas", "appendix A"
    ),
    ParameterSpec(
        "accumulator_precharge_pressure",
        0.051 * _BAR,
        "Pa",
        -0.9 * _BAR,
        1.0e7,
        "p_0 (gauge; the table's 0.051e5 Pa read as gauge)",
        "appendix A, notes 8",
    ),
    ParameterSpec("gas_adiabatic_exponent", 1.4, "1", 1.0, 2.0, "gamma of nitrogen", "appendix A"),
    # --- limits and numerics ---
    ParameterSpec(
        "cavitation_pressure",
        -1.0 * _BAR,
        "Pa",
        -1.0e5,
        0.0,
        "pressures are floored here (gauge; 0.013 bar absolute)",
        "assumed, see docs",
    ),
    ParameterSpec(
        "maximum_substep",
        1.0e-3,
        "s",
        1.0e-6,
        1.0e-2,
        "nominal SDIRK2 sub-step inside a communication step (1 per 1 ms; split where the error needs)",
        "model notes",
    ),
)

PUMP_CONTROLLED = 0.0
"""``line_supply``: the pump drives the lines (the rig, thesis figure 4.3)."""
VALVE_CONTROLLED = 1.0
"""``line_supply``: a proportional directional valve from a constant-pressure supply drives the lines
(proportional_valve.py)."""
CONSTANT_PRESSURE_SUPPLY = 0.0
"""``supply_mode``: the valve's supply pump holds p_S = ``supply_pressure`` (proportional_valve.py)."""
LOAD_SENSING_SUPPLY = 1.0
"""``supply_mode``: the valve's supply pump holds the load pressure plus a margin, at most ``supply_pressure``
(load_sensing.py)."""

_MAXIMUM_DEMAND_FLOW = 1.6e-6 * 3000.0 * _RPM  # [m^3/s] K_V omega_max: 30 l/min
_RATED_EDGE_PRESSURE_DROP = 35.0 * _BAR  # [Pa] a proportional valve's rated drop per metering edge

VALVE_CONTROL_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec(
        "line_supply",
        PUMP_CONTROLLED,
        "1",
        PUMP_CONTROLLED,
        VALVE_CONTROLLED,
        "0: the pump drives the lines (the rig); 1: a proportional valve from a constant-pressure supply",
        "set by the model class, not by a user",
    ),
    ParameterSpec(
        "supply_pressure",
        140.0 * _BAR,
        "Pa",
        10.0 * _BAR,
        350.0 * _BAR,
        "p_S: pressure the pressure-compensated supply pump holds (highest p_A: 103 bar in the benchmark); "
        "with load sensing its pressure cut-off, the highest p_S the compensator allows",
        "assumed, see docs/valve-control.md",
    ),
    ParameterSpec(
        "proportional_valve_flow_coefficient",
        _MAXIMUM_DEMAND_FLOW / math.sqrt(_RATED_EDGE_PRESSURE_DROP),
        "m3/(s.Pa0.5)",
        1.0e-9,
        1.0e-5,
        "K_v,A: edges P-A and A-T fully open, Q = K_v,A sqrt(dp) (30 l/min at 35 bar a edge)",
        "assumed, see docs/valve-control.md",
    ),
    ParameterSpec(
        "proportional_valve_area_ratio",
        0.0024 / 0.0033,
        "1",
        0.1,
        2.0,
        "K_v,B / K_v,A: edges P-B and B-T, matched to the cylinder's A_r / A_p",
        "assumed, see docs/valve-control.md",
    ),
    ParameterSpec(
        "supply_pump_speed",
        3000.0 * _RPM,
        "rad/s",
        1.0,
        1000.0,
        "omega_S: constant speed of the supply pump (the rig's pump at 3000 rpm delivers every demand)",
        "assumed, see docs/valve-control.md",
    ),
    ParameterSpec(
        "supply_mode",
        CONSTANT_PRESSURE_SUPPLY,
        "1",
        CONSTANT_PRESSURE_SUPPLY,
        LOAD_SENSING_SUPPLY,
        "0: the supply holds supply_pressure; 1: load sensing, the load pressure plus the margin",
        "the crane to compare, see docs/valve-control.md",
    ),
    ParameterSpec(
        "load_sensing_margin",
        20.0 * _BAR,
        "Pa",
        5.0 * _BAR,
        50.0 * _BAR,
        "dp_LS: how far the load-sensing supply holds p_S above the load pressure, and above the tank at "
        "rest (its standby)",
        "assumed within 13.8-34.5 bar, the load-sense adjuster's range of Oilgear's XD5 pump (service "
        "manual 910003, 2021); 17 bar in Goodheart-Willcox, Hydraulic Systems for Mobile Equipment, ch. 18",
    ),
    ParameterSpec(
        "load_sensing_time_constant",
        0.05,
        "s",
        0.005,
        1.0,
        "tau_LS: first-order lag of p_S behind its set point (compensator spool and swash-plate servo)",
        "assumed: tens of ms, a small axial piston pump's stroking time; slower than the speed drive",
    ),
)
"""The parameters of the valve-controlled crane (fmus/valve_hydraulics): the parameter array holds
them after :data:`PARAMETERS`, so that both cranes share the kernels; the pump-controlled FMU does not
declare them."""

_ALL_PARAMETERS = PARAMETERS + VALVE_CONTROL_PARAMETERS
_INDEX = {spec.name: position for position, spec in enumerate(_ALL_PARAMETERS)}


def parameter_index(name: str) -> int:
    """Position of the parameter ``name`` in the parameter array."""
    return _INDEX[name]


# Positions in the parameter array, as compile-time constants for the kernels.
MOTOR_NATURAL_FREQUENCY = _INDEX["motor_natural_frequency"]
MOTOR_DAMPING_RATIO = _INDEX["motor_damping_ratio"]
MOTOR_SPEED_LIMIT = _INDEX["motor_speed_limit"]
MOTOR_ACCELERATION_LIMIT = _INDEX["motor_acceleration_limit"]
MOTOR_INPUT_DELAY = _INDEX["motor_input_delay"]
PUMP_DISPLACEMENT = _INDEX["pump_displacement"]
PUMP_VOLUMETRIC_EFFICIENCY = _INDEX["pump_volumetric_efficiency"]
PUMP_INTERNAL_LEAKAGE = _INDEX["pump_internal_leakage_coefficient"]
PUMP_EXTERNAL_LEAKAGE = _INDEX["pump_external_leakage_coefficient"]
PUMP_LEAKAGE_MULTIPLIER = _INDEX["pump_leakage_multiplier"]
PUMP_VISCOUS_FRICTION = _INDEX["pump_viscous_friction_coefficient"]
PUMP_COULOMB_FRICTION = _INDEX["pump_coulomb_friction_torque"]
MOTOR_COPPER_LOSS = _INDEX["motor_copper_loss_coefficient"]
MOTOR_IRON_LOSS = _INDEX["motor_iron_loss_coefficient"]
MOTOR_FRICTION_TORQUE = _INDEX["motor_friction_torque"]
CONVERTER_EFFICIENCY = _INDEX["converter_efficiency"]
DRIVE_REGENERATION_SHARE = _INDEX["drive_regeneration_share"]
CONVERTER_NO_LOAD_POWER = _INDEX["converter_no_load_power"]
DRIVE_ROTOR_INERTIA = _INDEX["drive_rotor_inertia"]
PUMP_PRESSURE_FRICTION = _INDEX["pump_pressure_friction_coefficient"]
PISTON_AREA = _INDEX["piston_area"]
ROD_SIDE_AREA = _INDEX["rod_side_area"]
CYLINDER_STROKE = _INDEX["cylinder_stroke"]
DEAD_VOLUME_A = _INDEX["dead_volume_A"]
DEAD_VOLUME_B = _INDEX["dead_volume_B"]
HOSE_VOLUME_A = _INDEX["hose_volume_A"]
HOSE_VOLUME_B = _INDEX["hose_volume_B"]
SEAL_FRICTION_PRELOAD = _INDEX["seal_friction_preload"]
SEAL_FRICTION_COEFFICIENT_A = _INDEX["seal_friction_coefficient_A"]
SEAL_FRICTION_COEFFICIENT_B = _INDEX["seal_friction_coefficient_B"]
SEAL_FRICTION_THRESHOLD_VELOCITY = _INDEX["seal_friction_threshold_velocity"]
PUMP_LINE_VOLUME_A = _INDEX["pump_line_volume_A"]
PUMP_LINE_VOLUME_B = _INDEX["pump_line_volume_B"]
PILOT_VOLUME = _INDEX["pilot_volume"]
OIL_BULK_MODULUS = _INDEX["oil_bulk_modulus"]
AIR_VOLUME_FRACTION = _INDEX["air_volume_fraction"]
AIR_ADIABATIC_CONSTANT = _INDEX["air_adiabatic_constant"]
BULK_MODULUS_CAP = _INDEX["bulk_modulus_cap"]
CHECK_VALVE_FLOW_COEFFICIENT = _INDEX["check_valve_flow_coefficient"]
CHECK_VALVE_CRACKING_PRESSURE = _INDEX["check_valve_cracking_pressure"]
CHECK_VALVE_FULL_OPENING_PRESSURE = _INDEX["check_valve_full_opening_pressure"]
POCV_FLOW_COEFFICIENT = _INDEX["pocv_flow_coefficient"]
POCV_CRACKING_PRESSURE = _INDEX["pocv_cracking_pressure"]
POCV_FULL_OPENING_PRESSURE = _INDEX["pocv_full_opening_pressure"]
POCV_PILOT_AREA_RATIO = _INDEX["pocv_pilot_area_ratio"]
ORIFICE_LAMINAR_RESISTANCE = _INDEX["orifice_laminar_resistance"]
ORIFICE_FLOW_COEFFICIENT = _INDEX["orifice_flow_coefficient"]
DIRECTIONAL_VALVE_FLOW_COEFFICIENT = _INDEX["directional_valve_flow_coefficient"]
DIRECTIONAL_VALVE_TIME_CONSTANT = _INDEX["directional_valve_time_constant"]
DIRECTIONAL_VALVE_OVERLAP = _INDEX["directional_valve_overlap"]
RELIEF_VALVE_CRACKING_PRESSURE = _INDEX["relief_valve_cracking_pressure"]
RELIEF_VALVE_REGULATION_RANGE = _INDEX["relief_valve_regulation_range"]
RELIEF_VALVE_FLOW_COEFFICIENT = _INDEX["relief_valve_flow_coefficient"]
VALVE_LAMINAR_RESISTANCE = _INDEX["valve_laminar_resistance"]
ACCUMULATOR_VOLUME = _INDEX["accumulator_volume"]
ACCUMULATOR_DEAD_VOLUME = _INDEX["accumulator_dead_volume"]
ACCUMULATOR_PRECHARGE_PRESSURE = _INDEX["accumulator_precharge_pressure"]
GAS_ADIABATIC_EXPONENT = _INDEX["gas_adiabatic_exponent"]
CAVITATION_PRESSURE = _INDEX["cavitation_pressure"]
MAXIMUM_SUBSTEP = _INDEX["maximum_substep"]
LINE_SUPPLY = _INDEX["line_supply"]
SUPPLY_PRESSURE = _INDEX["supply_pressure"]
PROPORTIONAL_VALVE_FLOW_COEFFICIENT = _INDEX["proportional_valve_flow_coefficient"]
PROPORTIONAL_VALVE_AREA_RATIO = _INDEX["proportional_valve_area_ratio"]
SUPPLY_PUMP_SPEED = _INDEX["supply_pump_speed"]
SUPPLY_MODE = _INDEX["supply_mode"]
LOAD_SENSING_MARGIN = _INDEX["load_sensing_margin"]
LOAD_SENSING_TIME_CONSTANT = _INDEX["load_sensing_time_constant"]


def default_parameters() -> dict[str, float]:
    """The default value of every entry of the parameter array, by name (every table)."""
    return {spec.name: spec.default for spec in _ALL_PARAMETERS}


def parameter_array(overrides: dict[str, float] | None = None) -> np.ndarray:
    """The parameter array for the kernels: defaults, replaced by ``overrides``, each checked.

    Raises ValueError naming the parameter and its allowed range for an unknown name, a value that is not a
    finite number, a value outside its range, or an inconsistent combination.
    """
    values = default_parameters()
    for name, value in (overrides or {}).items():
        if name not in values:
            raise ValueError(f"unknown hydraulics parameter {name!r}")
        values[name] = float(value)
    for spec in _ALL_PARAMETERS:
        value = values[spec.name]
        if not math.isfinite(value) or not spec.minimum <= value <= spec.maximum:
            raise ValueError(
                f"{spec.name} = {value!r} is outside its allowed range [{spec.minimum!r}, {spec.maximum!r}] "
                f"{spec.unit}"
            )
    _check_combinations(values)
    if values["line_supply"] not in (PUMP_CONTROLLED, VALVE_CONTROLLED):
        raise ValueError(f"line_supply = {values['line_supply']!r} must be 0 (pump) or 1 (valve)")
    if values["supply_mode"] not in (CONSTANT_PRESSURE_SUPPLY, LOAD_SENSING_SUPPLY):
        raise ValueError(
            f"supply_mode = {values['supply_mode']!r} must be 0 (constant pressure) or 1 (load sensing)"
        )
    return np.array([values[spec.name] for spec in _ALL_PARAMETERS], dtype=np.float64)


def _check_combinations(values: dict[str, float]) -> None:
    if values["rod_side_area"] >= values["piston_area"]:
        raise ValueError(
            f"rod_side_area = {values['rod_side_area']!r} m2 must be smaller than "
            f"piston_area = {values['piston_area']!r} m2"
        )
    if values["pilot_volume"] >= values["pump_line_volume_A"]:
        raise ValueError(
            f"pilot_volume = {values['pilot_volume']!r} m3 must be smaller than pump_line_volume_A = "
            f"{values['pump_line_volume_A']!r} m3 (it is taken out of V_PA, appendix I)"
        )
    for valve in ("check_valve", "pocv"):
        cracking = values[f"{valve}_cracking_pressure"]
        full = values[f"{valve}_full_opening_pressure"]
        if full <= cracking:
            raise ValueError(
                f"{valve}_full_opening_pressure = {full!r} Pa must exceed {valve}_cracking_pressure = "
                f"{cracking!r} Pa"
            )

"""The controller FMU's variable table and how its parameters make the controller's settings.

Plain Python, without FMI: the FMU class (``fmu.py``) declares :data:`VARIABLES` in this order (the order of
the value references) and builds its ControllerSettings with :func:`controller_settings_of`; the monolithic
reference (crane_scenarios/monolithic.py) calls the same function with the same parameter values. The Integer
parameters are the variants of ``variants.py``.
"""

from __future__ import annotations

from ..common.fmu_support import Input, Output, Parameter
from .mode_logic import Mode
from .reference_pressure import RigidBoomModel
from .rig_constants import BOOM_ANGLE_MAX, BOOM_ANGLE_MIN, DISPLACEMENT_PER_RADIAN, MOTOR_SPEED_LIMIT
from .supervisor import ControllerSettings
from .trajectories import LOW_ANGLE
from .variants import (
    DiscretisationVariant,
    PositionControllerVariant,
    PressureControllerVariant,
    ReopeningFeedforwardVariant,
    TrajectoryVariant,
)

_DEFAULTS = ControllerSettings()

VARIANT_PARAMETERS = (
    Parameter(
        "position_controller",
        int(_DEFAULTS.position_controller),
        "",
        "0 P 1758, 1 PI 2737/1930, 2 PI 1758/18, "
        "3 P-lead 177.8 (100s+1)/(10s+1), 4 P 133.1 without HPPF (thesis 7.3, 7.5)",
        0,
        len(PositionControllerVariant) - 1,
    ),
    Parameter(
        "discretisation",
        int(_DEFAULTS.discretisation),
        "",
        "0 Tustin, 1 exact (zero-order hold)",
        0,
        len(DiscretisationVariant) - 1,
    ),
    Parameter(
        "pressure_controller",
        int(_DEFAULTS.pressure_controller),
        "",
        "static-hold pressure controller: 0 none, "
        "1 conservative P, 2 conservative PI, 3 gain-scheduled P, 4 gain-scheduled PI (thesis ch. 8)",
        0,
        len(PressureControllerVariant) - 1,
    ),
    Parameter(
        "trajectory",
        int(_DEFAULTS.trajectory),
        "",
        "0 benchmark 1000 rpm, 1 benchmark 2800 rpm, 2 CSV file, "
        "3 open-loop +-50 rpm steps (thesis 7.1, ch. 5)",
        0,
        len(TrajectoryVariant) - 1,
    ),
    Parameter(
        "reopening_feedforward",
        int(_DEFAULTS.reopening_feedforward),
        "",
        "at the POCV reopening: 0 none, 1 flow feed-forward eq 11.1, 2 pressure feed-forward eq 11.2",
        0,
        len(ReopeningFeedforwardVariant) - 1,
    ),
)
"""The variants (Integer, variants.py): an unknown number is refused at the end of initialisation."""

SWITCH_PARAMETERS = (
    Parameter(
        "pressure_feedback", _DEFAULTS.pressure_feedback, "", "high-pass filtered pressure feedback (eq 7.6)"
    ),
    Parameter("velocity_feedforward", _DEFAULTS.velocity_feedforward, "", "velocity feed-forward (eq 7.2)"),
    Parameter(
        "leakage_compensation", _DEFAULTS.leakage_compensation, "", "leakage terms of the VFF (eq 7.2)"
    ),
    Parameter(
        "pressure_gain_reduction", _DEFAULTS.pressure_gain_reduction, "", "30 % lower pressure gains (10.1.3)"
    ),
    Parameter(
        "start_from_measured_angle",
        _DEFAULTS.start_from_measured_angle,
        "",
        "the benchmark starts at the boom angle measured in the first sample",
    ),
    Parameter(
        "time_based_switching",
        _DEFAULTS.time_based_switching,
        "",
        "Table 9.1 (t1, t2, t3) instead of Table 9.2",
    ),
    Parameter(
        "hold_request_from_trajectory",
        _DEFAULTS.hold_request_from_trajectory,
        "",
        "request passive holding (AHI = 0) inside the benchmark's static-hold window",
    ),
    Parameter(
        "pressure_feedforward_square_root",
        _DEFAULTS.pressure_feedforward_square_root,
        "",
        "PFF as printed in eq 11.2 (K sqrt|dp|); false: linear K dp of the appendix J design",
    ),
    Parameter(
        "trajectory_file",
        _DEFAULTS.trajectory_file,
        "",
        "user trajectory CSV: time [s], theta1 [rad][, theta1_dot]",
    ),
    Parameter(
        "passive_pressure_feedback",
        _DEFAULTS.passive_pressure_feedback,
        "",
        "passive pressure feedback -K_PF p_A/K_V, K_PF = 2.733e-11 m3/(s.Pa) (appendix H)",
    ),
    Parameter(
        "reference_pressure_feedback",
        _DEFAULTS.reference_pressure_feedback,
        "",
        "option beyond the thesis: HPPF on p_A - p_A,ref of a rigid-boom model along the reference",
    ),
    Parameter(
        "compressibility_feedforward",
        _DEFAULTS.compressibility_feedforward,
        "",
        "option beyond the thesis: feed-forward (V_A + V_PA)/beta dp_A,ref/dt / K_V",
    ),
    Parameter(
        "leakage_estimation",
        _DEFAULTS.leakage_estimation,
        "",
        "option beyond the thesis: learn the pump leakage multiplier at rest, for the VFF leakage term, "
        "the pressure build-up and the reopening",
    ),
    Parameter(
        "flow_gain_estimation",
        _DEFAULTS.flow_gain_estimation,
        "",
        "option beyond the thesis: learn the pump's flow gain in each direction while the boom moves, "
        "for the VFF, the compressibility and the flow feed-forward",
    ),
)
"""The switches (Boolean) and the user trajectory file (String)."""

REAL_PARAMETERS = (
    Parameter(
        "leakage_estimate_time_constant",
        _DEFAULTS.leakage_estimate_time_constant,
        "s",
        "first-order time constant of the leakage estimate",
        0.01,
        100.0,
    ),
    Parameter(
        "flow_gain_time_constant",
        _DEFAULTS.flow_gain_time_constant,
        "s",
        "first-order time constant of the flow gain estimate's adaptation",
        0.01,
        100.0,
    ),
    Parameter(
        "flow_gain_rate_limit",
        _DEFAULTS.flow_gain_rate_limit,
        "1/s",
        "largest rate of change of the flow gain estimate (relative gain per second)",
        1e-3,
        100.0,
    ),
    Parameter(
        "flow_gain_min",
        _DEFAULTS.flow_gain_min,
        "1",
        "lowest flow gain estimate, relative to the model's K_V eta_p",
        0.1,
        1.0,
    ),
    Parameter(
        "flow_gain_max",
        _DEFAULTS.flow_gain_max,
        "1",
        "highest flow gain estimate, relative to the model's K_V eta_p",
        1.0,
        10.0,
    ),
    Parameter(
        "trajectory_rate_headroom",
        _DEFAULTS.trajectory_rate_headroom,
        "rad/s",
        "with the flow gain estimate: the trajectory's clock slows so that its planned peak motor speed at "
        "the estimated flow gain stays this far below speed_limit",
        0.0,
        100.0,
    ),
    Parameter(
        "trajectory_rate_change_limit",
        _DEFAULTS.trajectory_rate_change_limit,
        "1/s",
        "largest rate of change of the trajectory's clock rate",
        1e-3,
        100.0,
    ),
    Parameter(
        "hold_entry_timeout",
        _DEFAULTS.hold_entry_timeout,
        "s",
        "hold requested this long off target: the POCVs close once the boom rests, or after twice this "
        "with the reference at rest (mode reason 20)",
        0.01,
        1e4,
    ),
    Parameter(
        "pressure_build_up_timeout",
        _DEFAULTS.pressure_build_up_timeout,
        "s",
        "pressure build-up this long without matching: the POCVs reopen anyway (mode reason 21)",
        0.01,
        1e4,
    ),
    Parameter(
        "pressure_feedback_gain", _DEFAULTS.pressure_feedback_gain, "rad/(s.Pa)", "K_HPPF (eq 7.6)", 0.0, 1e-4
    ),
    Parameter(
        "pressure_feedback_corner",
        _DEFAULTS.pressure_feedback_corner,
        "rad/s",
        "omega_f (eq 7.6)",
        0.1,
        100.0,
    ),
    Parameter(
        "start_angle",
        _DEFAULTS.start_angle,
        "rad",
        "benchmark start angle if not measured",
        BOOM_ANGLE_MIN,
        BOOM_ANGLE_MAX,
    ),
    Parameter(
        "static_hold_duration",
        _DEFAULTS.static_hold_duration,
        "s",
        "benchmark static hold at the top",
        4.0,
        1e4,
    ),
    Parameter(
        "hold_angle",
        _DEFAULTS.hold_angle,
        "rad",
        "theta1 of the benchmark's static hold (0.4: the top; section 10.1 holds low and high)",
        BOOM_ANGLE_MIN,
        BOOM_ANGLE_MAX,
    ),
    Parameter("t1", _DEFAULTS.t1, "s", "Table 9.1: end of interval T1 (POCVs close)", 0.0, 1e6),
    Parameter("t2", _DEFAULTS.t2, "s", "Table 9.1: end of interval T2 (pressure control starts)", 0.0, 1e6),
    Parameter("t3", _DEFAULTS.t3, "s", "Table 9.1: end of interval T3 (POCVs reopen)", 0.0, 1e6),
    Parameter(
        "flow_feedforward_scale",
        _DEFAULTS.flow_feedforward_scale,
        "",
        "scale factor of the FFF (11.3.2)",
        0.0,
        1.0,
    ),
    Parameter(
        "pilot_valve_flow_gain",
        _DEFAULTS.pilot_valve_flow_gain,
        "m3/(s.Pa0.5)",
        "K_3/2 (eq 11.1, I.1)",
        0.0,
        1e-5,
    ),
    Parameter("pilot_volume", _DEFAULTS.pilot_volume, "m3", "V_3/2 (eq I.2)", 1e-6, 1e-2),
    Parameter(
        "pilot_spool_time_constant",
        _DEFAULTS.pilot_spool_time_constant,
        "s",
        "3/2 valve spool lag",
        1e-4,
        1.0,
    ),
    Parameter(
        "pressure_feedforward_gain",
        _DEFAULTS.pressure_feedforward_gain,
        "",
        "K_p,PFF (eq 11.2, J.4)",
        0.0,
        1e-3,
    ),
    Parameter("opening_delay", _DEFAULTS.opening_delay, "s", "delayed POCV opening (ch. 13)", 0.0, 1.0),
    Parameter(
        "head_start_speed",
        _DEFAULTS.head_start_speed,
        "rad/s",
        "motor speed before the POCVs open (ch. 13)",
        -MOTOR_SPEED_LIMIT,
        MOTOR_SPEED_LIMIT,
    ),
    Parameter(
        "reopening_min_duration",
        _DEFAULTS.reopening_min_duration,
        "s",
        "shortest interval 4 after opening",
        0.0,
        10.0,
    ),
    Parameter(
        "reopening_max_duration",
        _DEFAULTS.reopening_max_duration,
        "s",
        "longest interval 4 after opening",
        0.0,
        10.0,
    ),
    Parameter(
        "speed_limit",
        _DEFAULTS.speed_limit,
        "rad/s",
        "limit of motor_speed_reference (3000 rpm)",
        1.0,
        MOTOR_SPEED_LIMIT,
    ),
    Parameter(
        "open_loop_step_speed",
        _DEFAULTS.open_loop_step_speed,
        "rad/s",
        "chapter 5 step (50 rpm)",
        0.0,
        MOTOR_SPEED_LIMIT,
    ),
    Parameter(
        "open_loop_segment_duration",
        _DEFAULTS.open_loop_segment_duration,
        "s",
        "length of each step",
        0.01,
        1e4,
    ),
    Parameter(
        "boom_angle_min",
        _DEFAULTS.boom_angle_range[0],
        "rad",
        "physical range of boom_angle (else SAFE)",
        -3.2,
        3.2,
    ),
    Parameter(
        "boom_angle_max",
        _DEFAULTS.boom_angle_range[1],
        "rad",
        "physical range of boom_angle (else SAFE)",
        -3.2,
        3.2,
    ),
    Parameter(
        "pressure_min",
        _DEFAULTS.pressure_range[0],
        "Pa",
        "physical range of every pressure (else SAFE)",
        -1.1e5,
        1e9,
    ),
    Parameter(
        "pressure_max",
        _DEFAULTS.pressure_range[1],
        "Pa",
        "physical range of every pressure (else SAFE)",
        -1.1e5,
        1e9,
    ),
    Parameter(
        "a_side_dead_volume",
        _DEFAULTS.rigid_boom.a_side_dead_volume,
        "m3",
        "A-side volume at x = 0 for the compressibility feed-forward (model notes item 11)",
        0.0,
        1e-2,
    ),
    Parameter(
        "assumed_air_volume_fraction",
        _DEFAULTS.rigid_boom.air_volume_fraction,
        "1",
        "air content the controller's oil model assumes: compressibility and flow feed-forwards, flow gain"
        " estimate (eq 4.26)",
        0.0,
        0.2,
    ),
    Parameter(
        "motor_speed_max",
        _DEFAULTS.motor_speed_range[1],
        "rad/s",
        "physical |motor_speed| (else SAFE)",
        1.0,
        1e4,
    ),
)
"""The Real parameters: the settings' numbers, the physical ranges and the feed-forward's oil model."""

INPUTS = (
    Input("boom_angle", LOW_ANGLE, "rad", "theta1, boom angle"),
    Input("pressure_A", 75.2e5, "Pa", "cylinder chamber A pressure (gauge)"),
    Input("pressure_B", 3e5, "Pa", "cylinder chamber B pressure (gauge)"),
    Input("pressure_pump_A", 75.2e5, "Pa", "pump-side A line pressure p_PA (gauge)"),
    Input("pressure_accumulator", 3e5, "Pa", "accumulator pressure (gauge)"),
    Input("motor_speed", 0.0, "rad/s", "measured motor speed"),
    Input("active_holding", True, "", "the thesis' AHI: false requests passive holding (Table 9.2)"),
)
"""The measurements and the operator's request. NaN or infinity is refused by the base class; a finite value
out of its physical range switches to SAFE mode (so no declared minimum or maximum here)."""

OUTPUT_FIELDS = {
    "motor_speed_reference": "motor_speed_reference",
    "pocv_open": "pocv_open",
    "boom_angle_reference": "boom_angle_reference",
    "cylinder_position_reference": "cylinder_position_reference",
    "mode": "mode",
    "mode_change_reason": "mode_change_reason",
    "pressure_reference": "pressure_reference",
    "closing_pressure": "closing_pressure",
    "speed_from_position_controller": "position_feedback",
    "speed_from_velocity_feedforward": "velocity_feedforward",
    "speed_from_pressure_feedback": "pressure_feedback",
    "speed_from_pressure_controller": "pressure_control",
    "speed_from_flow_feedforward": "flow_feedforward",
    "speed_from_pressure_feedforward": "pressure_feedforward",
    "speed_from_head_start": "head_start",
    "speed_from_open_loop": "open_loop",
    "speed_from_compressibility_feedforward": "compressibility_feedforward",
    "speed_from_leakage_feedforward": "leakage_feedforward",
    "estimated_leakage_multiplier": "estimated_leakage_multiplier",
    "controller_warning": "controller_warning",
    "estimated_flow_gain_raising": "estimated_flow_gain_raising",
    "estimated_flow_gain_lowering": "estimated_flow_gain_lowering",
}
"""Output name -> the supervisor.Commands field it shows."""

OUTPUTS = (
    Output("motor_speed_reference", 0.0, "rad/s", "motor speed reference, limited to +-3000 rpm"),
    Output("pocv_open", True, "", "true: pilot-operated check valves open"),
    Output("boom_angle_reference", LOW_ANGLE, "rad", "theta1 reference"),
    Output("cylinder_position_reference", 0.0, "m", "piston position reference x(theta1_ref) (eq 4.39)"),
    Output(
        "mode",
        int(Mode.POSITION),
        "",
        "0 open loop, 1 position, 2 holding, 3 pressure, 4 reopening, 5 position after hold, 9 safe",
    ),
    Output(
        "mode_change_reason",
        0,
        "",
        "0 start, 1 hold on target, 2/3 move requested (pressure low/matched), "
        "4 pressure matched, 5 hold again, 6 reopening done, 7-9 t1-t3, 10+i sensor i out of range, "
        "timeouts: 20 hold entry, 21 pressure build-up, 22 reopening",
    ),
    Output("pressure_reference", 0.0, "Pa", "reference of the pressure controller or of FFF/PFF"),
    Output("closing_pressure", 0.0, "Pa", "p_A,con stored when the POCVs closed"),
    Output("speed_from_position_controller", 0.0, "rad/s", "position controller contribution"),
    Output("speed_from_velocity_feedforward", 0.0, "rad/s", "VFF contribution (eq 7.2)"),
    Output(
        "speed_from_pressure_feedback", 0.0, "rad/s", "HPPF contribution -p_D (eq 7.6), plus appendix H's"
    ),
    Output("speed_from_pressure_controller", 0.0, "rad/s", "pressure controller contribution (ch. 8)"),
    Output("speed_from_flow_feedforward", 0.0, "rad/s", "FFF contribution (eq 11.1)"),
    Output("speed_from_pressure_feedforward", 0.0, "rad/s", "PFF contribution (eq 11.2)"),
    Output("speed_from_head_start", 0.0, "rad/s", "motor head start before the POCVs open (ch. 13)"),
    Output("speed_from_open_loop", 0.0, "rad/s", "chapter 5 open-loop steps"),
    Output("speed_from_compressibility_feedforward", 0.0, "rad/s", "compressibility feed-forward (option)"),
    Output(
        "speed_from_leakage_feedforward",
        0.0,
        "rad/s",
        "estimated leakage speed in the pressure build-up and the reopening (option)",
    ),
    Output(
        "estimated_leakage_multiplier",
        1.0,
        "1",
        "m_hat, the pump leakage relative to the nominal model (1 unless leakage_estimation)",
    ),
    Output(
        "controller_warning",
        0,
        "",
        "fallbacks that acted since the start, summed bits: 1 hold on a settled error after the timeout, "
        "2 pressure build-up timed out (reopened anyway)",
    ),
    Output(
        "estimated_flow_gain_raising",
        1.0,
        "1",
        f"g_raise, the pump's flow gain K_V eta_p as learnt, relative to the identified "
        f"{DISPLACEMENT_PER_RADIAN:g} m3/rad, for windows delivering into chamber A "
        "(1 unless flow_gain_estimation)",
    ),
    Output(
        "estimated_flow_gain_lowering",
        1.0,
        "1",
        f"g_lower, the pump's flow gain K_V eta_p as learnt, relative to the identified "
        f"{DISPLACEMENT_PER_RADIAN:g} m3/rad, for windows taking from chamber A "
        "(1 unless flow_gain_estimation)",
    ),
)
assert {output.name for output in OUTPUTS} == set(OUTPUT_FIELDS)  # the FMU writes every output each step

VARIABLES = (*VARIANT_PARAMETERS, *SWITCH_PARAMETERS, *REAL_PARAMETERS, *INPUTS, *OUTPUTS)
"""Every variable of the controller FMU, in declaration order."""

# The parameters that are parts of a ControllerSettings field rather than a field of their own.
RANGE_PARAMETERS = (
    "boom_angle_min",
    "boom_angle_max",
    "pressure_min",
    "pressure_max",
    "motor_speed_max",
    "a_side_dead_volume",
    "assumed_air_volume_fraction",
)


def controller_settings_of(values: object) -> ControllerSettings:
    """The settings from an object holding the controller FMU's parameters as attributes (an FMU).

    A parameter named as a ControllerSettings field sets that field; the RANGE_PARAMETERS set the physical
    ranges (``boom_angle_range``, ``pressure_range``, ``motor_speed_range`` = +-``motor_speed_max``) and the
    compressibility feed-forward's rigid-boom model (``rigid_boom``).
    """
    names = [name for name in ControllerSettings.__dataclass_fields__ if hasattr(values, name)]
    settings = {name: getattr(values, name) for name in names}
    settings["boom_angle_range"] = (values.boom_angle_min, values.boom_angle_max)
    settings["pressure_range"] = (values.pressure_min, values.pressure_max)
    settings["motor_speed_range"] = (-values.motor_speed_max, values.motor_speed_max)
    settings["rigid_boom"] = RigidBoomModel(
        a_side_dead_volume=values.a_side_dead_volume, air_volume_fraction=values.assumed_air_volume_fraction
    )
    return ControllerSettings(**settings)

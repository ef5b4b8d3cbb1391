"""The valve-controlled crane's line supply: a proportional directional valve fed at constant pressure.

The architecture the thesis' pump control replaces (its introduction: valve-controlled cylinders lose about
35 % of their input in the control valves). In the valve-controlled crane (fmus/valve_hydraulics)
a 4/3 proportional directional valve takes the place of the pump between the two lines and the
accumulator; the rest of figure 4.3 stays (POCVs no. 10, check valves no. 5, relief valves no. 12, the 3/2
valve, the accumulator, which is the valve's tank here) but for the orifice (POCV no. 4, filter, cooler):
it is the closed pump circuit's charge path, and the valve's B-T edge takes its place (circuit.py):

    u > 0 (extend):   P -> line A: K_v,A u sqrt(p_S - p_PA),     line B -> T: K_v,B u sqrt(p_PB - p_T)
    u < 0 (retract):  line A -> T: K_v,A |u| sqrt(p_PA - p_T),   P -> line B: K_v,B |u| sqrt(p_S - p_PB)

with the critical-centre spool's opening u in [-1, 1], the edges as the sqrt orifices of valves.py (with
the same laminar resistance in series), K_v,B = r K_v,A (r matched to A_r / A_p) and a check valve in the
P port (no flow back into the supply). The supply is a pressure-compensated pump that holds p_S and draws
what the P edges pass from the tank (the accumulator node, so that the circuit stays closed and its oil is
conserved as in the rig). p_S is ``parameters[SUPPLY_PRESSURE]``: constant (``supply_mode`` 0), or with a
load-sensing supply the pressure its compensator has reached, held over a step (load_sensing.py).

**From the controller's speed reference to the spool.** The crane's controller commands a motor speed
omega_ref; the flow it stands for is the pump's displacement flow Q_d = K_V eta_p omega, with omega the
drive's response to omega_ref (eq 4.1-4.4, the same law and limits: the spool and its electronics are
assumed as fast as the rig's servo drive, so that the two cranes differ in how the flow is made, not in
how fast). The valve's electronics inverts the flow equation of the metering edge of line A at the measured
pressures: u = Q_d / (K_v,A sqrt(dp_A)) (an electronic pressure compensation, down to a drop of
MINIMUM_COMPENSATED_DROP), clipped at full opening, so that the edge passes exactly Q_d while it can; fully
open it passes what sqrt(dp_A) allows. The edge of
line B has the same opening: during a lift it meters the rod side out against the back pressure that
builds up there, during a descent it fills the rod side from P.

**The supply's energy.** The pump turns at the constant omega_S and its swash plate sets the displacement that
holds p_S: it delivers the supply flow Q_S (through the P edges) plus its own leakage Q_L = (K_L,int +
K_L,ext) (p_S - p_T) (pump.py's coefficients), and needs the torque T = (Q_S + Q_L) (p_S - p_T) / omega_S +
T_loss(omega_S) + T_loss,p(omega_S, p_S - p_T); the drive (electric_drive.py) turns that into electrical
power, with its converter's no-load loss besides. The pressure-dependent friction T_loss,p = C_f K_V |p_S -
p_T| (pump.py) takes the pump's full displacement K_V, whatever its swash plate's angle: the pressure presses
the pistons, slippers and the valve plate whatever the stroke, so that the supply pays it in its zero-stroke
standby too. Nothing is recovered: a valve-controlled crane burns the load's potential energy in the edge that
meters the descent. Pressures in Pa (gauge), flows in m^3/s, powers in W.
"""

from __future__ import annotations

from numba import njit

from . import pump
from .parameters import (
    PROPORTIONAL_VALVE_AREA_RATIO,
    PROPORTIONAL_VALVE_FLOW_COEFFICIENT,
    SUPPLY_PRESSURE,
    SUPPLY_PUMP_SPEED,
    VALVE_LAMINAR_RESISTANCE,
)
from .valves import series_orifice_flow

__all__ = ["MINIMUM_COMPENSATED_DROP", "metering_flows", "supply_powers", "valve_operating_point"]

MINIMUM_COMPENSATED_DROP = 5.0e5
"""[Pa] the smallest pressure drop across edge A the electronics compensates for (assumed): below it the
opening stays the one that passes the demand at 5 bar, so that it is proportional to the demand near zero
demand (no jump of the spool when the demand changes sign) and the compensation's gain stays finite."""


@njit(cache=True)
def _full_opening_flow(pressure_drop: float, coefficient: float, parameters):
    """(Q, dQ/d dp) of one metering edge fully open, for the drop dp [Pa] in its flow direction."""
    flow, per_pressure, _ = series_orifice_flow(
        pressure_drop, coefficient, parameters[VALVE_LAMINAR_RESISTANCE]
    )
    return flow, per_pressure


@njit(cache=True)
def _meter_edge_A(pressure_drop: float, demand: float, coefficient: float, parameters):
    """Edge A as the electronics opens it for the flow demand |Q_d| [m^3/s] at the drop dp [Pa] across it
    (in its flow direction): (Q, dQ/d dp, u, du/d dp), with Q the flow it passes and u >= 0 its opening.

    u = |Q_d| / Q_full(dp), at most 1, and Q = |Q_d| exactly while u < 1. Below MINIMUM_COMPENSATED_DROP the
    opening is the one that would pass the demand at that drop: the compensation's gain stays finite, and
    the opening goes to 0 with the demand whatever the pressures."""
    full, full_slope = _full_opening_flow(pressure_drop, coefficient, parameters)
    compensated = pressure_drop >= MINIMUM_COMPENSATED_DROP
    if compensated:
        reference, reference_slope = full, full_slope
    else:
        reference = _full_opening_flow(MINIMUM_COMPENSATED_DROP, coefficient, parameters)[0]
        reference_slope = 0.0
    if reference <= demand:  # fully open
        return full, full_slope, 1.0, 0.0
    opening = demand / reference
    if compensated:  # d(u Q_full)/d dp = 0 here
        return demand, 0.0, opening, -demand * reference_slope / (reference * reference)
    return opening * full, opening * full_slope, opening, 0.0


@njit(cache=True)
def metering_flows(
    pressure_pump_A: float, pressure_pump_B: float, pressure_tank: float, speed: float, parameters
):
    """The valve's flows at the line pressures p_PA, p_PB and the tank pressure p_T [Pa] for the drive's
    response omega [rad/s] to the speed reference (the flow demand K_V eta_p omega).

    Returns (a, da/dp_PA, da/dp_T, b, db/dp_PA, db/dp_PB, db/dp_T, u, throttling, supply flow):
    a and b [m^3/s] are the flows the valve brings into line A and line B (the tank gets -(a + b)),
    u in [-1, 1] the spool opening, the throttling power [W] of the two open edges (>= 0) and the supply flow
    Q_S >= 0 [m^3/s] through the P port.
    """
    demand = pump.delivered_flow(speed, parameters)
    coefficient_A = parameters[PROPORTIONAL_VALVE_FLOW_COEFFICIENT]
    coefficient_B = coefficient_A * parameters[PROPORTIONAL_VALVE_AREA_RATIO]
    supply = parameters[SUPPLY_PRESSURE]
    if demand >= 0.0:  # extend: P -> A meters in, B -> T meters out
        flow_in, flow_in_slope, opening, opening_slope = _meter_edge_A(
            supply - pressure_pump_A, demand, coefficient_A, parameters
        )
        if flow_in < 0.0:  # the P-port check valve stops any backflow into the supply
            flow_in, flow_in_slope = 0.0, 0.0
        opening_per_line = -opening_slope  # d u / d p_PA: the drop falls as p_PA rises
        out, out_slope = _full_opening_flow(pressure_pump_B - pressure_tank, coefficient_B, parameters)
        flow_out = opening * out
        throttling = flow_in * (supply - pressure_pump_A) + flow_out * (pressure_pump_B - pressure_tank)
        return (
            flow_in,
            -flow_in_slope,
            0.0,
            -flow_out,
            -out * opening_per_line,
            -opening * out_slope,
            opening * out_slope,
            opening,
            throttling,
            flow_in,
        )
    # retract: A -> T meters out, P -> B meters in
    flow_out, out_slope, opening, opening_slope = _meter_edge_A(
        pressure_pump_A - pressure_tank, -demand, coefficient_A, parameters
    )
    into_B, into_B_slope = _full_opening_flow(supply - pressure_pump_B, coefficient_B, parameters)
    if into_B <= 0.0:  # the P-port check valve
        into_B, into_B_slope = 0.0, 0.0
    flow_in = opening * into_B
    throttling = flow_out * (pressure_pump_A - pressure_tank) + flow_in * (supply - pressure_pump_B)
    return (
        -flow_out,
        -out_slope,
        out_slope,
        flow_in,
        into_B * opening_slope,
        -opening * into_B_slope,
        -into_B * opening_slope,
        -opening,
        throttling,
        flow_in,
    )


@njit(cache=True)
def valve_operating_point(
    pressure_pump_A: float, pressure_pump_B: float, pressure_tank: float, speed: float, parameters
):
    """(spool opening u [-1, 1], throttling power [W], supply flow Q_S [m^3/s]) at the pressures [Pa] and
    the drive's response omega [rad/s] (:func:`metering_flows`)."""
    result = metering_flows(pressure_pump_A, pressure_pump_B, pressure_tank, speed, parameters)
    return result[7], result[8], result[9]


@njit(cache=True)
def supply_powers(supply_flow: float, pressure_tank: float, parameters):
    """(shaft torque [N m], hydro-mechanical loss [W], pressure-dependent hydro-mechanical loss [W],
    volumetric loss [W]) of the supply pump at its constant speed omega_S, delivering ``supply_flow`` Q_S
    [m^3/s] at p_S from the tank at p_T [Pa]."""
    rise = parameters[SUPPLY_PRESSURE] - pressure_tank
    speed = parameters[SUPPLY_PUMP_SPEED]
    leakage = (
        pump.internal_leakage_coefficient(parameters) + pump.external_leakage_coefficient(parameters)
    ) * rise
    friction = pump.friction_torque(speed, parameters)
    pressure_friction = pump.pressure_friction_torque(speed, rise, parameters)
    torque = (supply_flow + leakage) * rise / speed + friction + pressure_friction
    return torque, friction * speed, pressure_friction * speed, leakage * rise

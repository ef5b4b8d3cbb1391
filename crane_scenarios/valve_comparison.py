"""Pump control against valve control: the runs, table and figure of docs/valve-control.md.

``python -m crane_scenarios.valve_comparison [--out DIR] [--system SSP] [--valve-fmu FMU]`` runs the
benchmark's controller on two trajectories (the benchmark's 2800 rpm one and the 1000 rpm one, each with its
static hold and reopening), once with the rig's pump-controlled hydraulics and twice with
CraneValveHydraulics swapped in (``--fmu hydraulics=...``): fed at constant pressure and by its
load-sensing supply (``supply_mode`` = 1, the valve sized for the margin: LOAD_SENSING), and the benchmark
again at other supply pressures; it writes ``DIR/valve-comparison.md`` (the tables) and
``DIR/valve-control.png`` (the figure), and keeps each run's results under ``DIR/runs/``. Nothing is
tuned: every run is the scenario as it is, with the valve's parameters at their documented defaults but
the supply pressure and the load-sensing crane's settings.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from crane_build.user_build import CRANE_SYSTEM, crane_build_folder
from crane_scenarios.runner import run_scenario
from master.simulation import SimulationResult

__all__ = [
    "CASES",
    "LOSS_GROUPS",
    "Case",
    "comparison_row",
    "main",
    "markdown_tables",
    "operating_point",
    "operating_point_table",
]

BAR = 1.0e5
SUPPLY_PRESSURE = "hydraulics.supply_pressure"
SUPPLY_MODE = "hydraulics.supply_mode"
LOAD_SENSING_FLOW_COEFFICIENT = 30.0e-3 / 60.0 / math.sqrt(20.0 * BAR)
"""[m^3/(s Pa^0.5)] K_v,A of the load-sensing crane's valve: an edge passes 30 l/min (the rig pump's flow at
3000 rpm) at the 20 bar margin, as a valve for a load-sensing system is chosen for the drop its margin
leaves it (the constant-pressure crane's valve, rated at 35 bar, would open fully at 23 l/min there)."""
LOAD_SENSING = {
    SUPPLY_MODE: 1.0,
    "hydraulics.proportional_valve_flow_coefficient": LOAD_SENSING_FLOW_COEFFICIENT,
}
"""The load-sensing crane's settings (the sweep files energy-sensitivity-load-sensing.toml and
load-sensing-margin.toml give the same values)."""


@dataclass(frozen=True)
class Case:
    """One run of the comparison: a trajectory, the hydraulics (``pump`` or ``valve``) and its settings."""

    trajectory: str
    hydraulics: str
    parameters: dict[str, Any] = field(default_factory=dict)
    stop_time: float | None = None

    @property
    def name(self) -> str:
        """A folder name: ``benchmark-valve-140bar``."""
        slug = "benchmark" if self.trajectory.startswith("benchmark") else "1000rpm"
        if self.hydraulics == "pump":
            return f"{slug}-pump"
        if self.load_sensing:
            return f"{slug}-valve-load-sensing"
        return f"{slug}-valve-{self.supply_pressure / BAR:.0f}bar"

    @property
    def load_sensing(self) -> bool:
        """Whether the valve-controlled crane's supply is the load-sensing one."""
        return self.hydraulics == "valve" and self.parameters.get(SUPPLY_MODE, 0.0) == 1.0

    @property
    def supply_pressure(self) -> float:
        """[Pa] the valve-controlled crane's p_S (its default unless the case sets it)."""
        from fmus.hydraulics.parameters import default_parameters

        return float(self.parameters.get(SUPPLY_PRESSURE, default_parameters()["supply_pressure"]))


COMPARISON_CONTROLLER = {"controller.flow_gain_estimation": False}
"""The controller of every run: the benchmark's with the flow gain estimate off, as the sweep files of the
sensitivity, the supply pressure and the load-sensing margin have it (the estimate changes the net energies
by 0.15 % or less, docs/valve-control.md)."""

_BENCHMARK = "benchmark (2800 rpm)"
_SLOW = "1000 rpm trajectory"
_ONE_THOUSAND_RPM = {"controller.trajectory": 0}  # TrajectoryVariant.BENCHMARK_1000_RPM
CASES = (
    Case(_BENCHMARK, "pump"),
    Case(_BENCHMARK, "valve"),
    Case(_SLOW, "pump", _ONE_THOUSAND_RPM, 37.0),
    Case(_SLOW, "valve", _ONE_THOUSAND_RPM, 37.0),
    Case(_BENCHMARK, "valve", LOAD_SENSING),
    Case(_SLOW, "valve", {**_ONE_THOUSAND_RPM, **LOAD_SENSING}, 37.0),
    *(Case(_BENCHMARK, "valve", {SUPPLY_PRESSURE: pressure * BAR}) for pressure in (120.0, 170.0, 200.0)),
)
"""The comparison's runs: the two trajectories with the three cranes, then the benchmark at other p_S."""
TRACKED = ("benchmark-pump", "benchmark-valve-140bar", "benchmark-valve-load-sensing")
"""The runs whose position error the figure draws."""

LOSS_GROUPS = {
    "drive (motor, converter, no-load, brake resistor)": (
        "motor",
        "converter",
        "converter_no_load",
        "brake_resistor",
    ),
    "pump (friction, pressure friction, leakage)": (
        "pump_friction",
        "pump_pressure_friction",
        "pump_leakage",
    ),
    "proportional valve": ("proportional_valve",),
    "cylinder seals (friction)": ("seal_friction",),
    "rig valves (POCVs, check, relief, orifice, 3/2)": (
        "pocv",
        "check_valves",
        "relief_valves",
        "orifice",
        "directional_valve",
    ),
    "boom (friction, damping)": ("boom_friction", "boom_damping"),
}
"""The losses of the energy balance (crane_scenarios/energy_balance.py), in the figure's groups."""


def comparison_row(case: Case, summary: dict[str, Any]) -> dict[str, Any]:
    """The figures of one run from its summary.json: energies [J], tracking [mm], the run's verdicts."""
    balance = summary["energy_balance"]
    losses = balance["losses_J"]
    return {
        "case": case.name,
        "trajectory": case.trajectory,
        "hydraulics": case.hydraulics,
        "supply_pressure_bar": case.supply_pressure / BAR if case.hydraulics == "valve" else None,
        "load_sensing": case.load_sensing,
        "drawn_J": balance["electrical_drawn_J"],
        "fed_back_J": balance["electrical_fed_back_J"],
        "net_electrical_J": balance["electrical_drawn_J"] - balance["electrical_fed_back_J"],
        **{group: sum(losses.get(name, 0.0) for name in names) for group, names in LOSS_GROUPS.items()},
        "stored_change_J": sum(balance["stored_changes_J"].values()),
        "residual_J": balance["residual_J"],
        "mean_error_mm": summary["mean_abs_position_error_mm"],
        "max_error_mm": summary["max_abs_position_error_mm"],
        "position_drop_mm": summary["position_drop_mm"],
        "demands_met": summary["demands_met"],
        "cycle": _cycle(summary),
    }


def operating_point(column: Any) -> dict[str, float]:
    """Where a valve-controlled run's valve worked, from its recorded columns (``column(label)``) [bar]:
    the mean supply pressure p_S while lifting and while lowering (``pressure_supply``: constant, or the
    load-sensing supply's), the flow-weighted drop across the P edge while lifting (P -> A) and while
    lowering (P -> B), the mean rod-side pressure while lifting and the mean p_A while lowering, the highest
    p_A, and p_A - p_PA at the end of the hold (the last row in the holding mode with the POCVs closed)."""
    supply = column("hydraulics.pressure_supply")[1:]  # row 0: the start values
    flow = column("hydraulics.supply_flow")[1:]
    opening = column("hydraulics.proportional_valve_opening")[1:]
    line_A, line_B = column("hydraulics.pressure_pump_A")[1:], column("hydraulics.pressure_pump_B")[1:]
    chamber_A, chamber_B = column("hydraulics.pressure_A")[1:], column("hydraulics.pressure_B")[1:]
    lifting, lowering = (opening > 0.05) & (flow > 0.0), (opening < -0.05) & (flow > 0.0)
    holding = np.flatnonzero(
        (np.rint(column("controller.mode")[1:]) == 2) & (column("controller.pocv_open")[1:] < 0.5)
    )
    end_of_hold = holding[-1] if holding.size else None

    def weighted(drop: np.ndarray, rows: np.ndarray) -> float:
        return float(np.sum(flow[rows] * drop[rows]) / np.sum(flow[rows]) / BAR)

    return {
        "lifting_supply_pressure_bar": float(np.mean(supply[lifting]) / BAR),
        "lowering_supply_pressure_bar": float(np.mean(supply[lowering]) / BAR),
        "lifting_supply_edge_drop_bar": weighted(supply - line_A, lifting),
        "lifting_rod_side_bar": float(np.mean(chamber_B[lifting]) / BAR),
        "lowering_supply_edge_drop_bar": weighted(supply - line_B, lowering),
        "lowering_piston_side_bar": float(np.mean(chamber_A[lowering]) / BAR),
        "highest_pressure_A_bar": float(np.max(chamber_A) / BAR),
        "end_of_hold_line_difference_bar": (
            float((chamber_A[end_of_hold] - line_A[end_of_hold]) / BAR) if end_of_hold is not None else None
        ),
    }


def operating_point_table(points: dict[str, dict[str, float]]) -> str:
    """The valve-controlled runs' operating points (:func:`operating_point`) as Markdown [bar]."""
    lines = [
        "| run | p_S, lifting | p_S, lowering | P-A drop, lifting | p_B, lifting | P-B drop, lowering "
        "| p_A, lowering | highest p_A | p_A - p_PA, end of hold |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, point in points.items():
        values = [_number(value, 1) for value in point.values()]
        lines.append(f"| {label} | " + " | ".join(f"{value} bar" for value in values) + " |")
    return "\n".join(lines) + "\n"


def _cycle(summary: dict[str, Any]) -> str:
    """The run's cycle verdict in a few words."""
    if not summary["cycle_completed"]:
        return "missing " + ", ".join(summary["missing_stages"])
    not_needed = summary.get("stages_not_needed") or []
    return "completed" + (f" ({', '.join(not_needed)} not needed)" if not_needed else "")


def _number(value: float | None, digits: int = 0) -> str:
    return "-" if value is None else f"{value:,.{digits}f}".replace(",", " ")


def markdown_tables(rows: Sequence[dict[str, Any]]) -> str:
    """The energy table (kJ) and the tracking table (mm) of the rows, as Markdown. The net electrical
    energy with a brake resistor (``drive_regeneration_share`` = 0) is the energy drawn: the audit does not
    feed back into the motion, so the braking energy a regenerative drive feeds back is burnt instead
    (tests/hydraulics/test_energy_audit.py); the losses are the regenerative drive's."""
    group_columns = [group.split(" (")[0] for group in LOSS_GROUPS]  # "pump (friction, ...)": "pump"
    lines = [
        "| run | net electrical, regenerative | net electrical, brake resistor | fed back | "
        + " | ".join(group_columns)
        + " | stored change | balance residual |",
        "|---" * (len(group_columns) + 6) + "|",
    ]
    for row in rows:
        groups = [_number(row[group] / 1e3, 2) for group in LOSS_GROUPS]
        lines.append(
            f"| {_label(row)} | {_number(row['net_electrical_J'] / 1e3, 2)} kJ "
            f"| {_number(row['drawn_J'] / 1e3, 2)} kJ | {_number(row['fed_back_J'] / 1e3, 2)} | "
            + " | ".join(groups)
            + f" | {row['stored_change_J']:+.1f} J | {row['residual_J']:+.1e} J |"
        )
    lines += [
        "",
        "| run | mean abs(x - x_ref) | max abs(x - x_ref) | position drop at reopening | hard demands "
        "| cycle |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {_label(row)} | {_number(row['mean_error_mm'], 3)} mm | {_number(row['max_error_mm'], 3)} mm"
            f" | {_number(row['position_drop_mm'], 3)} mm | {'met' if row['demands_met'] else 'NOT met'} "
            f"| {row['cycle']} |"
        )
    return "\n".join(lines) + "\n"


def _label(row: dict[str, Any]) -> str:
    if row["hydraulics"] == "pump":
        return f"{row['trajectory']}, pump-controlled"
    if row["load_sensing"]:
        return f"{row['trajectory']}, valve-controlled, load sensing"
    return f"{row['trajectory']}, valve-controlled, p_S = {row['supply_pressure_bar']:.0f} bar"


def run_case(case: Case, system: Path, valve_fmu: Path, out: Path) -> SimulationResult:
    """Run one case; its result (``result.summary`` is its summary.json)."""
    stop_time = {} if case.stop_time is None else {"stop_time": case.stop_time}  # else the scenario's
    result, _, _ = run_scenario(
        "benchmark",
        out_dir=out / case.name,
        parameters={**COMPARISON_CONTROLLER, **case.parameters},
        fmu={"hydraulics": valve_fmu} if case.hydraulics == "valve" else None,
        system=system,
        progress=False,
        **stop_time,
    )
    if result.status != "completed":
        raise RuntimeError(f"{case.name}: the run stopped ({result.status}): {result.error}")
    return result


def draw(rows: Sequence[dict[str, Any]], tracking: dict[str, Any], path: Path) -> Path:
    """The comparison's figure: where the electrical energy goes in each run, the supply pressure's effect,
    and the benchmark's tracking error with each hydraulics."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(3, 1, figsize=(10.0, 14.0), gridspec_kw={"height_ratios": [2.2, 1.0, 1.0]})
    default = Case(_BENCHMARK, "valve").supply_pressure / BAR
    main_rows = [
        row
        for row in rows
        if row["hydraulics"] == "pump" or row["load_sensing"] or row["supply_pressure_bar"] == default
    ]
    colours = plt.get_cmap("tab10").colors
    _draw_losses_and_fed_back(axes[0], main_rows, colours)

    valve_rows = sorted(
        (
            row
            for row in rows
            if row["hydraulics"] == "valve" and not row["load_sensing"] and row["trajectory"] == _BENCHMARK
        ),
        key=lambda row: row["supply_pressure_bar"],
    )
    pressures = [row["supply_pressure_bar"] for row in valve_rows]
    axes[1].plot(
        pressures, [row["net_electrical_J"] / 1e3 for row in valve_rows], "ko-", label="net electrical"
    )
    axes[1].plot(
        pressures,
        [row["proportional valve"] / 1e3 for row in valve_rows],
        "s-",
        color=colours[2],
        label="proportional valve, throttling",
    )
    pump = next(row for row in rows if row["hydraulics"] == "pump" and row["trajectory"] == _BENCHMARK)
    axes[1].axhline(
        pump["net_electrical_J"] / 1e3,
        color="tab:blue",
        linestyle="--",
        label="pump-controlled, net with regeneration",
    )
    axes[1].axhline(
        pump["drawn_J"] / 1e3,
        color="tab:blue",
        linestyle=":",
        label="pump-controlled, net with a brake resistor",
    )
    for index, row in enumerate(valve_rows):
        last = index == len(valve_rows) - 1
        axes[1].annotate(  # below the rising line, the last one to its left
            f"mean |e| {row['mean_error_mm']:.2f} mm" + ("" if row["demands_met"] else " (demands NOT met)"),
            (row["supply_pressure_bar"], row["net_electrical_J"] / 1e3),
            xytext=(-6 if last else 6, -14),
            textcoords="offset points",
            ha="right" if last else "left",
            fontsize=8,
        )
    axes[1].set_xlabel("supply pressure p_S [bar]")
    axes[1].set_ylabel("energy [kJ]")
    axes[1].set_ylim(0.0, 1.5 * max(row["net_electrical_J"] for row in valve_rows) / 1e3)
    axes[1].legend(fontsize=8, loc="upper left")
    axes[1].set_title("Benchmark, valve-controlled: the supply pressure's effect")

    for name, (time, error) in tracking.items():
        axes[2].plot(time[1:], 1e3 * error[1:], linewidth=0.8, label=name)  # row 0: the start values
    axes[2].set_xlabel("time [s]")
    axes[2].set_ylabel("x_ref - x [mm]")
    axes[2].legend(fontsize=8)
    axes[2].set_title("Benchmark: position error (hold and reopening included)")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def _draw_losses_and_fed_back(axis, rows: Sequence[dict[str, Any]], colours) -> None:
    """Per run a bar of its losses stacked by component, labelled with its net electrical energy with a
    regenerative drive and with a brake resistor, and under it a bar of the energy its drive fed back."""
    positions, labels = [], []
    for index, row in enumerate(rows):
        losses_at, fed_back_at = 2.6 * index, 2.6 * index + 1.0
        left = 0.0
        for group_index, group in enumerate(LOSS_GROUPS):
            width = row[group] / 1e3
            axis.barh(
                losses_at,
                width,
                left=left,
                height=0.8,
                color=colours[group_index],
                label=group if index == 0 else None,
            )
            left += width
        axis.annotate(
            f"net {row['net_electrical_J'] / 1e3:.1f} kJ regenerative, {row['drawn_J'] / 1e3:.1f} kJ "
            "with a brake resistor",
            (left, losses_at),
            xytext=(5, 0),
            textcoords="offset points",
            va="center",
            fontsize=7.5,
        )
        fed_back = row["fed_back_J"] / 1e3
        axis.barh(
            fed_back_at,
            fed_back,
            height=0.8,
            color="tab:cyan",
            hatch="//",
            label="fed back by the drive (regenerative)" if index == 0 else None,
        )
        axis.annotate(
            f"{fed_back:.1f} kJ fed back",
            (fed_back, fed_back_at),
            xytext=(5, 0),
            textcoords="offset points",
            va="center",
            fontsize=7.5,
        )
        positions += [losses_at, fed_back_at]
        labels += [
            _label(row).replace(", valve", "\nvalve").replace(", pump", "\npump") + ": losses",
            "fed back",
        ]
    axis.set_yticks(positions, labels, fontsize=7.5)
    axis.invert_yaxis()
    axis.set_xlim(0.0, 1.75 * max(sum(row[group] for group in LOSS_GROUPS) for row in rows) / 1e3)
    axis.set_xlabel(
        "electrical energy over the run [kJ]: the losses stacked by component, and the energy fed back"
    )
    axis.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=2)
    axis.set_title("Where the electrical energy goes (the benchmark and the 1000 rpm trajectory)")


def add_crane_file_arguments(parser: argparse.ArgumentParser) -> None:
    """``--system`` and ``--valve-fmu``, the two files a comparison of the two cranes runs."""
    parser.add_argument("--system", type=Path, default=None, help="default: crane.ssp of the crane's build")
    parser.add_argument(
        "--valve-fmu", type=Path, default=None, help="default: the crane's build's CraneValveHydraulics.fmu"
    )


def crane_files_found(arguments: argparse.Namespace) -> bool:
    """Fill in the crane's build (the checkout's, else the user cache's) where ``--system`` or
    ``--valve-fmu`` was not given; False, with an error printed, if a file does not exist."""
    if arguments.system is None or arguments.valve_fmu is None:
        build = crane_build_folder()
        arguments.system = arguments.system or build / CRANE_SYSTEM
        arguments.valve_fmu = arguments.valve_fmu or build / "fmus" / "CraneValveHydraulics.fmu"
    for path in (arguments.system, arguments.valve_fmu):
        if not path.is_file():
            print(f"error: {path} does not exist", file=sys.stderr)
            return False
    return True


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m crane_scenarios.valve_comparison", description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("out") / "valve-comparison")
    add_crane_file_arguments(parser)
    arguments = parser.parse_args(argv)
    if not crane_files_found(arguments):
        return 2
    out = arguments.out
    rows, tracking, points = [], {}, {}
    for case in CASES:
        print(f"running {case.name} ...", flush=True)
        result = run_case(case, arguments.system, arguments.valve_fmu, out / "runs")
        rows.append(comparison_row(case, result.summary))
        if case.hydraulics == "valve":
            points[_label(rows[-1])] = operating_point(result.column)
        if case.trajectory == _BENCHMARK and case.name in TRACKED:  # the benchmark with each crane
            error = result.column("controller.cylinder_position_reference") - result.column(
                "mechanics.cylinder_position"
            )
            tracking[_label(rows[-1])] = (result.column("time"), error)
    tables = markdown_tables(rows) + "\n" + operating_point_table(points)
    out.mkdir(parents=True, exist_ok=True)
    (out / "valve-comparison.md").write_text(tables, encoding="utf-8")
    figure = draw(rows, tracking, out / "valve-control.png")
    print(tables)
    print(f"tables  {out / 'valve-comparison.md'}\nfigure  {figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""How far the energy comparison of docs/valve-control.md rests on the assumed loss parameters.

``python -m crane_scenarios.energy_sensitivity [--out DIR] [--workers N] [--system SSP]`` runs three sweep
files on Dask (``crane_scenarios/scenarios/sweeps/energy-sensitivity-*.toml``, each a ``[one_at_a_time]``
design, docs/sweep.md): the benchmark with each crane (the pump-controlled rig, the valve-controlled crane
with its constant-pressure supply, and with its load-sensing supply) at the defaults and with each assumed
loss parameter of the drive, the pump and the cylinder's seals (parameters.py, source "assumed") halved
and doubled one at a time, in the three cranes alike (the valve cranes' supply pump and drive use the same
models); an efficiency has its loss 1 - eta halved and doubled. Each sweep writes ``DIR/CRANE/sweep.csv``
and skips its complete runs on a rerun.

The regeneration share is the other choice the comparison rests on and is not a loss coefficient: the
pump-controlled crane's net electrical energy without regeneration (``drive_regeneration_share`` = 0, a
brake resistor) is its energy drawn, since the audit does not feed back into the motion (tests/hydraulics/
test_energy_audit.py); every run gives both. Writes ``DIR/sensitivity.md`` (the table),
``DIR/sensitivity.json`` and ``DIR/energy-sensitivity.png`` (the losses of each crane stacked, with its
fed-back energy as a bar of its own, and the tornado of each valve crane's ratio to the pump crane).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from crane_build.user_build import CRANE_SYSTEM, crane_build_folder
from crane_scenarios.sweep import run_sweep_file
from fmus.hydraulics.parameters import PARAMETERS
from master.sweep import STATUS_OK

__all__ = [
    "CRANES",
    "LOSS_PARAMETERS",
    "changed_value",
    "crane_energies",
    "main",
    "ratio_table",
]

CRANES = {
    "pump": "energy-sensitivity-pump",
    "valve": "energy-sensitivity-valve",
    "load_sensing": "energy-sensitivity-load-sensing",
}
"""Each crane's sweep file (crane_scenarios/scenarios/sweeps/), the pump-controlled crane first."""
CRANE_LABELS = {
    "pump": "pump-controlled",
    "valve": "valve, 140 bar",
    "load_sensing": "valve, load sensing",
}
VALVE_CRANES = ("valve", "load_sensing")
FACTORS = (0.5, 2.0)
"""Each assumed loss halved and doubled."""
SEAL_PARAMETERS = ("seal_friction_preload", "seal_friction_coefficient_A", "seal_friction_coefficient_B")
"""The seals' assumed friction, F_s0, k_A and k_B (fmus/common/seal_friction.py); the band v_band shapes the
friction at rest and is no loss coefficient. The pivot's Coulomb torques are held at their defaults while
these move (docs/valve-control.md)."""
LOSS_PARAMETERS = tuple(
    spec.name
    for spec in PARAMETERS
    if spec.source.startswith("assumed")
    and spec.name != "drive_regeneration_share"
    and spec.name.startswith(("pump_", "motor_", "converter_", "drive_"))
) + SEAL_PARAMETERS
"""The assumed loss parameters of the drive and the pump (parameters.py), then the seals', in the table's
order: the rotor's inertia among them (its J_rotor alpha passes through the drive's losses)."""
_DEFAULTS = {spec.name: spec.default for spec in PARAMETERS}
LOSS_GROUPS = {
    "drive": ("motor", "converter", "converter_no_load", "brake_resistor"),
    "pump": ("pump_friction", "pump_pressure_friction", "pump_leakage"),
    "proportional valve": ("proportional_valve",),
    "cylinder seals": ("seal_friction",),
    "rig valves": ("pocv", "check_valves", "relief_valves", "orifice", "directional_valve"),
    "boom": ("boom_friction", "boom_damping"),
}
"""The losses of the energy balance (crane_scenarios/energy_balance.py) in the figure's groups."""
GROUP_COLOURS = ("tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:gray", "tab:olive", "tab:cyan")
"""The loss groups' and the fed-back energy's colours (the tornado's green and red are its factors')."""


def changed_value(name: str, factor: float) -> float:
    """The parameter's value with its loss times ``factor``: the coefficient itself, or for an efficiency
    eta the loss share 1 - eta."""
    default = _DEFAULTS[name]
    if name.endswith("efficiency"):
        return 1.0 - factor * (1.0 - default)
    return factor * default


def _variation(row: Mapping[str, Any]) -> tuple[str, float]:
    """(the loss parameter changed, "-" for none; the factor on its loss) of a sweep row."""
    for name in LOSS_PARAMETERS:
        value = float(row[f"hydraulics.{name}"])
        if value != _DEFAULTS[name]:
            for factor in FACTORS:
                if abs(value - changed_value(name, factor)) <= 1e-12 * abs(value):
                    return name, factor
            raise ValueError(f"run {row['run_id']}: {name} = {value!r} is no factor of {FACTORS} on its loss")
    return "-", 1.0


def crane_energies(rows: Sequence[Mapping[str, Any]]) -> dict[tuple[str, float], dict[str, float]]:
    """One crane's sweep rows by variation: energy drawn, fed back and net [J] and each loss group [J]."""
    energies = {}
    for row in rows:
        if row["status"] != STATUS_OK:
            raise RuntimeError(f"run {row['run_id']} did not complete: {row['error']}")
        energies[_variation(row)] = {
            "drawn": float(row["energy_drawn_J"]),
            "fed_back": float(row["energy_fed_back_J"]),
            "net": float(row["energy_net_electrical_J"]),
            **{
                group: sum(float(row.get(f"energy_loss_{name}_J") or 0.0) for name in names)
                for group, names in LOSS_GROUPS.items()
            },
        }
    return energies


def ratio_table(
    cranes: Mapping[str, Mapping[tuple[str, float], Mapping[str, float]]],
) -> list[dict[str, Any]]:
    """Per variation (the defaults first): each crane's net electrical energy [J] (the pump crane's also
    without regeneration: its energy drawn) and each valve crane's ratio to the pump crane either way."""
    table = []
    for variation, pump in cranes["pump"].items():
        parameter, factor = variation
        entry: dict[str, Any] = {
            "parameter": parameter,
            "factor": factor,
            "value": None if parameter == "-" else changed_value(parameter, factor),
            "pump_net_J": pump["net"],
            "pump_drawn_J": pump["drawn"],
        }
        for crane in VALVE_CRANES:
            net = cranes[crane][variation]["net"]
            entry[f"{crane}_net_J"] = net
            entry[f"{crane}_ratio"] = net / pump["net"]
            entry[f"{crane}_ratio_without_regeneration"] = net / pump["drawn"]
        table.append(entry)
    return sorted(table, key=lambda entry: entry["parameter"] != "-")


def _range(table: Sequence[Mapping[str, Any]], key: str) -> str:
    values = [entry[key] for entry in table]
    return f"{table[0][key]:.2f} ({min(values):.2f}-{max(values):.2f})"


def markdown(table: Sequence[Mapping[str, Any]]) -> str:
    """The table as Markdown, with each ratio's range over the variations."""
    lines = [
        "| loss parameter | value | pump-controlled: net (drawn) | valve, 140 bar: net | load sensing: net "
        "| ratio 140 bar (no regeneration) | ratio load sensing (no regeneration) |",
        "|---|---|---|---|---|---|---|",
    ]
    for entry in table:
        value = (
            "defaults" if entry["value"] is None else f"{entry['value']:.4g} ({entry['factor']:g} x the loss)"
        )
        ratios = " | ".join(
            f"{entry[f'{crane}_ratio']:.2f} ({entry[f'{crane}_ratio_without_regeneration']:.2f})"
            for crane in VALVE_CRANES
        )
        lines.append(
            f"| {entry['parameter']} | {value} | {entry['pump_net_J'] / 1e3:.2f} "
            f"({entry['pump_drawn_J'] / 1e3:.2f}) kJ | {entry['valve_net_J'] / 1e3:.2f} kJ "
            f"| {entry['load_sensing_net_J'] / 1e3:.2f} kJ | {ratios} |"
        )
    lines.append("")
    for crane in VALVE_CRANES:
        lines.append(
            f"ratio {CRANE_LABELS[crane]} / pump-controlled: {_range(table, f'{crane}_ratio')} with "
            f"regeneration, {_range(table, f'{crane}_ratio_without_regeneration')} without"
        )
    return "\n".join(lines) + "\n"


def draw(
    cranes: Mapping[str, Mapping[tuple[str, float], Mapping[str, float]]],
    table: Sequence[Mapping[str, Any]],
    path: Path,
) -> Path:
    """Left: each crane's losses at the defaults stacked, and its fed-back energy as a bar of its own.
    Right: the tornado of each valve crane's ratio to the pump crane, with and without regeneration, as
    each loss is halved and doubled, the parameters ordered by the largest swing."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    base = table[0]
    tornado_rows = len({entry["parameter"] for entry in table[1:]}) * len(VALVE_CRANES)
    figure, axes = plt.subplots(  # 0.42 inch a tornado row, so that its two-line labels do not overlap
        1,
        3,
        figsize=(16.0, max(5.8, 1.6 + 0.42 * tornado_rows)),
        gridspec_kw={"width_ratios": [1.2, 1.0, 1.0], "wspace": 0.55},
    )
    _draw_losses(axes[0], cranes)
    parameters = sorted(
        {entry["parameter"] for entry in table[1:]},
        key=lambda name: (
            -max(
                abs(entry[f"{crane}_ratio"] - base[f"{crane}_ratio"])
                for entry in table
                if entry["parameter"] == name
                for crane in VALVE_CRANES
            )
        ),
    )
    for axis, suffix, title in (
        (axes[1], "_ratio", "ratio to the pump crane, with regeneration"),
        (axes[2], "_ratio_without_regeneration", "without regeneration (brake resistor)"),
    ):
        _draw_tornado(axis, table, parameters, suffix, title)
    axes[2].set_yticklabels([])
    handles = [plt.Rectangle((0, 0), 1, 1, color=colour) for colour in ("tab:green", "tab:red")]
    handles += [plt.Line2D([], [], color="black", linewidth=0.8, linestyle=style) for style in ("-", "--")]
    labels = ["loss halved", "loss doubled", *(f"{CRANE_LABELS[crane]}, defaults" for crane in VALVE_CRANES)]
    figure.legend(handles, labels, loc="lower right", ncol=4, fontsize=8)
    figure.suptitle(
        "Benchmark: where the electrical energy goes, and the ratio as each assumed loss is "
        "halved and doubled",
        fontsize=10,
    )
    figure.subplots_adjust(left=0.09, right=0.98, top=0.9, bottom=0.1)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def _draw_losses(axis, cranes) -> None:
    import matplotlib.pyplot as plt

    rows = []  # (label, {group: kJ}) from the top
    for crane, label in CRANE_LABELS.items():
        defaults = cranes[crane][("-", 1.0)]
        rows.append((f"{label}\nlosses", {group: defaults[group] / 1e3 for group in LOSS_GROUPS}))
        rows.append((f"{label}\nfed back", {"fed back": defaults["fed_back"] / 1e3}))
    colours = dict(zip((*LOSS_GROUPS, "fed back"), GROUP_COLOURS, strict=True))
    for position, (_, parts) in enumerate(rows):
        left = 0.0
        for group, energy in parts.items():
            axis.barh(position, energy, left=left, color=colours[group], height=0.6)
            left += energy
        axis.annotate(
            f"{left:.1f} kJ",
            (left, position),
            xytext=(4, 0),
            textcoords="offset points",
            va="center",
            fontsize=7,
        )
    axis.set_yticks(range(len(rows)), [label for label, _ in rows], fontsize=7)
    axis.invert_yaxis()
    axis.set_xlabel("energy over the benchmark [kJ] (defaults, electrical)", fontsize=8)
    axis.margins(x=0.15)
    axis.set_title("losses by component, and the energy fed back", fontsize=9)
    handles = [plt.Rectangle((0, 0), 1, 1, color=colour) for colour in colours.values()]
    axis.legend(handles, list(colours), fontsize=7, loc="lower right")


def _draw_tornado(axis, table, parameters, suffix: str, title: str) -> None:
    base = table[0]
    labels = []
    for block, name in enumerate(parameters):
        for offset, crane in enumerate(VALVE_CRANES):
            position = 2.6 * block + 1.1 * offset
            labels.append((position, f"{name}\n{CRANE_LABELS[crane]}"))
            for entry in (entry for entry in table if entry["parameter"] == name):
                halved = entry["factor"] < 1.0
                key = f"{crane}{suffix}"
                axis.barh(
                    position + (-0.22 if halved else 0.22),
                    entry[key] - base[key],
                    left=base[key],
                    color="tab:green" if halved else "tab:red",
                    height=0.42,
                )
    for offset, crane in enumerate(VALVE_CRANES):
        key = f"{crane}{suffix}"
        axis.axvline(base[key], color="black", linewidth=0.8, linestyle="-" if offset == 0 else "--")
    axis.set_yticks([position for position, _ in labels], [label for _, label in labels], fontsize=6)
    axis.invert_yaxis()
    axis.set_xlabel("net electrical energy, valve crane / pump crane", fontsize=8)
    defaults = ", ".join(f"{CRANE_LABELS[crane]} {base[f'{crane}{suffix}']:.2f}" for crane in VALVE_CRANES)
    axis.set_title(f"{title}\ndefaults: {defaults}", fontsize=8)
    axis.grid(True, axis="x", alpha=0.3)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m crane_scenarios.energy_sensitivity", description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("out") / "energy-sensitivity")
    parser.add_argument("--system", type=Path, default=None, help="default: crane.ssp of the crane's build")
    parser.add_argument(
        "--workers", type=int, default=None, help="local Dask workers (default: one per core)"
    )
    arguments = parser.parse_args(argv)
    system = arguments.system or crane_build_folder() / CRANE_SYSTEM
    out = arguments.out
    cranes = {}
    for crane, sweep_file in CRANES.items():
        report, _ = run_sweep_file(sweep_file, out / crane, workers=arguments.workers, system=system)
        if report.interrupted:
            return 130
        cranes[crane] = crane_energies(report.rows)
    table = ratio_table(cranes)
    text = markdown(table)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sensitivity.md").write_text(text, encoding="utf-8")
    (out / "sensitivity.json").write_text(json.dumps(table, indent=1), encoding="utf-8")
    figure = draw(cranes, table, out / "energy-sensitivity.png")
    print(text)
    print(f"table   {out / 'sensitivity.md'}\nfigure  {figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

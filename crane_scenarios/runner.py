"""Running a scenario: the master's run, then the figures of merit, figures and a short report.

``python -m master run NAME [--out DIR] [--set ...] [--fmu ...] [--plot]`` calls :func:`run_scenario`. The
run writes what ``simulate`` writes (``results.csv``, ``summary.json``) and adds the scenario, its figures of
merit and, with ``plot``, ``scenario.png``, ``reopening.png`` and ``report.md`` to the same folder. A failed
or interrupted run still gets its metrics over the rows it computed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from crane_scenarios.metrics import REQUIRED, crane_metrics
from crane_scenarios.scenario import Scenario, load_scenario
from master.errors import MasterError
from master.observer import atomic_write_text, write_json
from master.simulation import SimulationResult, simulate

METRIC_LABELS = {
    "mean_abs_position_error_mm": ("mean |x - x_ref| while tracking", "mm"),
    "max_abs_position_error_mm": ("max |x - x_ref| while tracking", "mm"),
    "position_drop_mm": ("position drop at reopening", "mm"),
    "pressure_drop_bar": ("p_A drop at reopening", "bar"),
    "pressure_settling_s": ("p_A settling after reopening", "s"),
    "peak_motor_speed_rpm": ("peak motor speed", "rpm"),
    "energy_in_J": ("motor energy delivered", "J"),
    "energy_recovered_J": ("motor energy recovered", "J"),
}


def run_scenario(
    name: str,
    out_dir: str | Path | None = None,
    parameters: dict[str, Any] | None = None,
    fmu: dict[str, str | Path] | None = None,
    plot: bool = False,
    stop_time: float | None = None,
    step_size: float | None = None,
    coupling: str | None = None,
    progress: bool | None = None,
    on_start: Any = None,
    system: str | Path | None = None,
) -> tuple[SimulationResult, dict[str, float | None], Scenario]:
    """Run the scenario ``name``; ``parameters`` override its own, ``system`` its system file.

    Returns the result, the figures of merit and the scenario.
    """
    scenario = load_scenario(name)
    system = Path(system) if system is not None else scenario.system
    if not system.is_file():
        raise MasterError(
            "the crane system does not exist yet: run `python build.py` first", file=str(system)
        )
    values = {**scenario.parameters, **(parameters or {})}
    step = scenario.step_size if step_size is None else step_size
    result = simulate(
        system,
        stop_time=scenario.stop_time if stop_time is None else stop_time,
        step_size=step,
        coupling=coupling or scenario.coupling,
        fmu=fmu,
        parameters=values,
        record=None,
        out_dir=out_dir,
        progress=progress,
        on_start=on_start,
    )
    missing = [label for label in REQUIRED if label not in {c.label for c in result.columns}]
    if missing:
        raise MasterError(
            f"the run did not record {', '.join(missing)}: a replacement FMU must keep the "
            "contract's outputs (docs/interfaces.md)",
            file=str(scenario.file),
        )
    metrics = crane_metrics(result.column, step) if len(result.values) > 1 else dict.fromkeys(METRIC_LABELS)
    result.summary.update(
        {"scenario": name, "scenario_description": scenario.description, "thesis": scenario.thesis, **metrics}
    )
    if out_dir is not None:
        out = Path(out_dir)
        write_json(out / "summary.json", result.summary)
        if plot and len(result.values) > 2:
            from crane_scenarios.figures import scenario_figures

            for path in scenario_figures(result.column, name, out):
                result.files[path.stem] = path
            result.files["report"] = out / "report.md"
            atomic_write_text(result.files["report"], report(scenario, result, metrics))
    return result, metrics, scenario


def metrics_table(metrics: dict[str, float | None]) -> list[tuple[str, str]]:
    """(label, value with unit) rows for printing."""
    rows = []
    for key, (label, unit) in METRIC_LABELS.items():
        value = metrics.get(key)
        rows.append((label, "-" if value is None else f"{value:.3f} {unit}"))
    return rows


def _escape_pipes(text: str) -> str:
    """Markdown table cells cannot hold a bare |."""
    return text.replace("|", r"\|")


def report(scenario: Scenario, result: SimulationResult, metrics: dict[str, float | None]) -> str:
    """A short Markdown report: what was run, the figures of merit, the figures."""
    summary = result.summary
    lines = [
        f"# {scenario.name}",
        "",
        scenario.description + ".",
        "",
        f"Thesis: {scenario.thesis}. Run: {summary['status']}, {summary['steps']} steps of "
        f"{summary['step_size_s']} s ({summary['coupling']}), real-time factor "
        f"{summary['realtime_factor']:.1f}."
        if summary.get("realtime_factor")
        else "",
        "",
        "| figure of merit | value |",
        "|---|---|",
        *(f"| {_escape_pipes(label)} | {value} |" for label, value in metrics_table(metrics)),
        "",
        "Parameters: " + ", ".join(f"`{key} = {value}`" for key, value in summary["parameters"].items()),
        "",
        "![the run](scenario.png)",
    ]
    if "reopening" in result.files:
        lines += ["", "![the POCV reopening](reopening.png)"]
    return "\n".join(lines) + "\n"

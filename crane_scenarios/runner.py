"""Running a scenario: the master's run, then the figures of merit, figures and a short report.

``python -m master run NAME [--out DIR] [--set ...] [--fmu ...] [--plot]`` calls :func:`run_scenario`. The
run writes what ``simulate`` writes (``results.csv``, ``summary.json``) and adds the scenario, its figures of
merit, which stages of the hold cycle it went through, the hard demands and the controller's fallbacks
(:mod:`crane_scenarios.cycle`), the energy balance (:mod:`crane_scenarios.energy_balance`, nested as
``energy_balance`` and flat as :data:`~crane_scenarios.energy_balance.ENERGY_FIELDS`) and, with ``plot``,
``scenario.png``, ``reopening.png``, ``energy.png`` and ``report.md`` to the same folder. A failed or
interrupted run still gets its metrics over the rows it computed, and says so.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

from crane_scenarios.cycle import DEMANDS, STAGES, WARNING_COLUMN, default_stages, evaluate_run
from crane_scenarios.energy_balance import (
    BALANCE_COLUMNS,
    OPTIONAL_BALANCE_COLUMNS,
    EnergyBalance,
    energy_fields,
    energy_rows,
    energy_trace,
)
from crane_scenarios.metrics import ENERGY_COLUMNS, REQUIRED, crane_metrics
from crane_scenarios.scenario import SCENARIO_FOLDER, Scenario, load_scenario
from crane_scenarios.start_state import start_at_rest
from master.errors import MasterError
from master.observer import atomic_write_text, write_json
from master.options import RunOptions
from master.simulation import SimulationResult, simulate
from master.system import UnmatchedLeaveOutError, labels_named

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
TRACKING_FIGURES = ("mean_abs_position_error_mm", "max_abs_position_error_mm")


SCENARIO_FIXED_OPTIONS = ("start_time", "record", "output_interval", "checkpoint_interval")
"""The fields of :class:`~master.options.RunOptions` a scenario run keeps at their defaults: it starts at
0 s and records every output at every step (but those it leaves out), which its figures of merit read; it
has no resume to checkpoint for."""


def scenario_options(scenario: Scenario) -> RunOptions:
    """The options of a run of ``scenario`` as its file gives them: stop time, step size, coupling, start
    values and the columns left out; every other output recorded."""
    return RunOptions(
        stop_time=scenario.stop_time,
        step_size=scenario.step_size,
        coupling=scenario.coupling,
        parameters=scenario.parameters,
        leave_out=scenario.leave_out,
    )


def _refuse_leaving_out_what_the_metrics_read(names: tuple[str, ...], flag: str, file: str) -> None:
    """A MasterError if a name of ``names`` (given as ``flag``) would leave out a column the figures of merit
    need (:data:`~crane_scenarios.metrics.REQUIRED`)."""
    for name in names:
        needed = labels_named(name, REQUIRED)
        if needed:
            raise MasterError(
                f"{flag} {name}: leaves out {', '.join(needed)}, which the figures of merit read", file=file
            )


def run_scenario(
    name: str,
    options: RunOptions | None = None,
    *,
    out_dir: str | Path | None = None,
    on_start: Callable[[str], None] | None = None,
    system: str | Path | None = None,
    folder: Traversable = SCENARIO_FOLDER,
    **option_values: Any,
) -> tuple[SimulationResult, dict[str, float | None], Scenario]:
    """Run the scenario ``name`` of ``folder`` (default: the package's scenarios, as
    :func:`~crane_scenarios.scenario.load_scenario`) with ``options`` (default: the scenario's own,
    :func:`scenario_options`); ``system`` replaces its system file.

    The options may also be changed one by one as keywords, by the field names of
    :class:`~master.options.RunOptions` (``run_scenario("benchmark", stop_time=5.0, fmu={...})``): they
    replace those of ``options``, but ``parameters`` adds its start values to theirs and ``leave_out`` its
    names to theirs. A changed ballast or start angle gets the hydraulics' matching holding force
    (:func:`~crane_scenarios.start_state.start_at_rest`); ``plot`` draws the scenario's figures, not the
    master's. The options of :data:`SCENARIO_FIXED_OPTIONS` must keep their defaults, and ``leave_out`` must
    not name a column of :data:`~crane_scenarios.metrics.REQUIRED`; a name of the scenario file's
    ``leave_out`` that matches no output is refused naming that file.

    Returns the result, the figures of merit and the scenario. ``result.summary`` (and ``summary.json``) also
    holds the scenario's name and the fields of :data:`crane_scenarios.cycle.SUMMARY_FIELDS`: the stages the
    scenario describes (its file's ``stages``, else :func:`~crane_scenarios.cycle.default_stages` of the
    parameters with the overrides) and which of them the run went through, the hard demands, the fallbacks.
    """
    scenario = load_scenario(name, folder)
    system = Path(system) if system is not None else scenario.system
    if not system.is_file():
        raise MasterError(
            "the crane system does not exist yet: run `python build.py` first", file=str(system)
        )
    options = scenario_options(scenario) if options is None else options
    added = option_values.pop("parameters", None) or {}
    left_out = tuple(option_values.pop("leave_out", None) or ())
    _refuse_leaving_out_what_the_metrics_read(options.leave_out, "leave_out", str(scenario.file))
    _refuse_leaving_out_what_the_metrics_read(left_out, "--leave-out", str(scenario.file))
    options = options.replace(
        **option_values,
        parameters={**options.parameters, **added},
        leave_out=tuple(dict.fromkeys((*options.leave_out, *left_out))),
    )
    defaults = RunOptions()
    fixed = [field for field in SCENARIO_FIXED_OPTIONS if getattr(options, field) != getattr(defaults, field)]
    if fixed:
        raise MasterError(
            f"a scenario run keeps {', '.join(fixed)} at the default: it starts at 0 s and its figures of "
            "merit read every output at every step",
            file=str(scenario.file),
        )
    values = start_at_rest(dict(options.parameters))
    plot, step = options.plot, options.step_size
    options = options.replace(parameters=values, plot=False)  # the scenario's figures are drawn below
    try:
        result = simulate(system, options, out_dir=out_dir, on_start=on_start)
    except UnmatchedLeaveOutError as error:
        if error.name not in scenario.leave_out:
            raise
        raise MasterError(
            f"leave_out {error.name}: matches no output of the crane system", file=str(scenario.file)
        ) from error
    missing = [label for label in REQUIRED if label not in {c.label for c in result.columns}]
    if missing:
        raise MasterError(
            f"the run did not record {', '.join(missing)}: a replacement FMU must keep the "
            "contract's outputs (docs/interfaces.md)",
            file=str(scenario.file),
        )
    # what crane_metrics, evaluate_run and the energy balance read: 36 of the benchmark's 75 columns
    result.read_columns(
        [
            "time",
            *REQUIRED,
            *ENERGY_COLUMNS.values(),
            WARNING_COLUMN,
            *BALANCE_COLUMNS,
            *OPTIONAL_BALANCE_COLUMNS,
        ]
    )
    rows = result.row_count
    metrics = crane_metrics(result.column, step) if rows > 1 else dict.fromkeys(METRIC_LABELS)
    expected = scenario.stages if scenario.stages is not None else default_stages(values)
    labels = [c.label for c in result.columns] if rows else []
    verdict = evaluate_run(result.column, labels, step, metrics, expected, values)
    if result.status != "completed" and verdict["tracking_error_covers"] is not None:
        verdict["tracking_error_covers"] += (
            f", up to t = {result.summary['end_time_s']:.6g} s where the run stopped ({result.status})"
        )
    result.summary.update(
        {
            "scenario": name,
            "scenario_description": scenario.description,
            "thesis": scenario.thesis,
            **metrics,
            **verdict,
        }
    )
    trace = energy_trace(result.column) if rows > 1 else None
    balance = None if trace is None else trace.at(-1)
    result.summary["energy_balance"] = None if balance is None else balance.as_dict()
    result.summary.update(energy_fields(balance))  # the same figures flat, for the sweep's table
    if out_dir is not None:
        out = Path(out_dir)
        write_json(out / "summary.json", result.summary)
        if plot and rows > 2:
            from crane_scenarios.figures import energy_figure, scenario_figures

            title = name
            if result.summary["cycle_completed"] is False:
                title += " (cycle NOT completed: missing " + ", ".join(result.summary["missing_stages"]) + ")"
            for path in scenario_figures(result.column, title, out):
                result.files[path.stem] = path
            if trace is not None:
                result.files["energy"] = energy_figure(
                    trace, f"{name}: where the energy went", out / "energy.png"
                )
            result.files["report"] = out / "report.md"
            atomic_write_text(result.files["report"], report(scenario, result, metrics))
    return result, metrics, scenario


def partial_tracking(summary: dict[str, Any] | None) -> str | None:
    """What the tracking figures cover when that is not the whole cycle of a completed run, else None."""
    if summary is None or summary.get("tracking_error_covers") is None:
        return None
    if summary.get("cycle_completed") is False or summary.get("status", "completed") != "completed":
        return summary["tracking_error_covers"]
    return None


def metrics_table(
    metrics: dict[str, float | None], summary: dict[str, Any] | None = None
) -> list[tuple[str, str]]:
    """(label, value with unit) rows for printing; with the run's ``summary``, a tracking figure over part of
    the run says which part."""
    rows = []
    partial = partial_tracking(summary)
    for key, (label, unit) in METRIC_LABELS.items():
        value = metrics.get(key)
        text = "-" if value is None else f"{value:.3f} {unit}"
        if partial is not None and key in TRACKING_FIGURES and value is not None:
            text += f" (over {partial})"
        rows.append((label, text))
    return rows


def _demand_outcome(summary: dict[str, Any], name: str) -> str:
    """A failed demand with its figure: ``mean |x - x_ref| <= 1 mm: 1.050 mm``."""
    demand = next(d for d in DEMANDS if d.name == name)
    value = summary.get(demand.figure)
    if value is not None:
        return f"{demand.text}: {value:.3f} mm"
    missing = "the POCVs did not reopen" if demand.figure == "position_drop_mm" else "no tracking rows"
    return f"{demand.text}: no figure, {missing}"


def verdict_rows(summary: dict[str, Any]) -> list[tuple[str, str]]:
    """(label, value) rows for printing: the stages, the cycle, the hard demands, the fallbacks."""
    expected = summary.get("expected_stages", [])
    times = summary.get("stage_times_s", {})
    not_needed = summary.get("stages_not_needed") or []
    stages = [
        f"{stage} {times[stage]:.3f} s"
        + (" (not needed: p_PA was within 2 bar of p_A)" if stage in not_needed else "")
        if times.get(stage) is not None
        else f"{stage} MISSING"
        for stage in STAGES
        if stage in expected or times.get(stage) is not None
    ]
    completed = summary.get("cycle_completed")
    if completed is None:
        cycle = "no stages expected (the scenario describes no hold cycle)"
    elif completed:
        cycle = "completed"
    else:
        cycle = "NOT completed: missing " + ", ".join(summary["missing_stages"])
    met = summary.get("demands_met")
    applicable = [d for d in DEMANDS if summary.get(f"demand_{d.name}") is not None]
    if met is None:
        demands = "not applicable (open loop)"
    elif met:
        demands = "met (" + "; ".join(d.text for d in applicable) + ")"
    else:
        demands = "NOT met: " + "; ".join(_demand_outcome(summary, n) for n in summary["failed_demands"])
    fallbacks = summary.get("fallbacks")
    return [
        ("stages", ", ".join(stages) or "-"),
        ("cycle", cycle),
        ("hard demands", demands),
        (
            "controller fallbacks",
            f"unknown ({WARNING_COLUMN} not recorded)"
            if fallbacks is None
            else ", ".join(fallbacks) or "none",
        ),
    ]


def verdict_warnings(summary: dict[str, Any]) -> list[str]:
    """The WARNING lines of a run whose cycle did not complete or that missed a hard demand."""
    lines = []
    if summary.get("cycle_completed") is False:
        line = "the cycle did not complete: missing " + ", ".join(summary["missing_stages"])
        if summary.get("tracking_error_covers"):
            line += f"; the tracking error covers {summary['tracking_error_covers']}"
        lines.append(f"WARNING: {line}")
    if summary.get("demands_met") is False:
        failed = "; ".join(_demand_outcome(summary, name) for name in summary["failed_demands"])
        lines.append(f"WARNING: hard demands not met: {failed}")
    return lines


def unmet_requirements(summary: dict[str, Any]) -> list[str]:
    """Why ``run --require-demands`` fails: the cycle did not complete, a demand was missed (empty: it
    passes; a scenario that expects no stages, or to which no demand applies, passes on that count)."""
    reasons = []
    if summary.get("cycle_completed") is False:
        reasons.append("the cycle did not complete (missing " + ", ".join(summary["missing_stages"]) + ")")
    if summary.get("demands_met") is False:
        reasons.append("hard demands not met (" + ", ".join(summary["failed_demands"]) + ")")
    return reasons


def balance_of(summary: dict[str, Any]) -> EnergyBalance | None:
    """The run's energy balance as ``run_scenario`` put it in its summary (None if not recorded)."""
    terms = summary.get("energy_balance")
    if terms is None:
        return None
    return EnergyBalance(
        drawn=terms["electrical_drawn_J"],
        fed_back=terms["electrical_fed_back_J"],
        losses=terms["losses_J"],
        stored_changes=terms["stored_changes_J"],
        swept=terms["swept_compression_J"],
        cylinder_hydraulic=terms["cylinder_hydraulic_J"],
        cylinder_mechanical=terms["cylinder_mechanical_J"],
    )


def energy_table(summary: dict[str, Any]) -> list[tuple[str, str]]:
    """(label, value) rows of the run's energy balance, for printing."""
    return energy_rows(balance_of(summary))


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
        *(f"| {_escape_pipes(label)} | {value} |" for label, value in metrics_table(metrics, summary)),
        "",
        "| cycle and demands | |",
        "|---|---|",
        *(f"| {label} | {_escape_pipes(value)} |" for label, value in verdict_rows(summary)),
        "",
        "| energy balance over the run | |",
        "|---|---|",
        *(f"| {_escape_pipes(label)} | {value} |" for label, value in energy_rows(balance_of(summary))),
        "",
        *(f"**{line}**\n" for line in verdict_warnings(summary)),
        "Parameters: " + ", ".join(f"`{key} = {value}`" for key, value in summary["parameters"].items()),
        "",
        "![the run](scenario.png)",
    ]
    if "reopening" in result.files:
        lines += ["", "![the POCV reopening](reopening.png)"]
    if "energy" in result.files:
        lines += ["", "![where the energy went](energy.png)"]
    return "\n".join(lines) + "\n"

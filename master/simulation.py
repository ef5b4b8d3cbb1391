"""Running a system: the Python API behind ``python -m master simulate``.

>>> from master import simulate
>>> result = simulate("build/crane.ssp", stop_time=10.0, out_dir="out")   # doctest: +SKIP
>>> result.status, result.summary["realtime_factor"]                       # doctest: +SKIP

The run writes ``results.csv`` and ``summary.json`` into ``out_dir`` whatever happens: a failed step or an
interrupt (Ctrl-C, or SIGTERM where the CLI turns it into an interrupt) still writes the rows computed so far
and a summary saying where and why the run ended. Every FMU instance is freed before ``simulate`` returns.
"""

from __future__ import annotations

import math
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from master.algorithm import FixedStepAlgorithm, StepFailure, check_options
from master.errors import MasterError
from master.interrupts import DeferredInterrupt
from master.observer import Column, Recorder, write_json
from master.system import System
from master.system_structure import load_system_structure
from master.timer import RealTimeTimer

PROGRESS_UPDATE_STEPS = 250


@dataclass
class SimulationResult:
    """What a run produced. ``status`` is ``completed``, ``failed`` or ``interrupted``."""

    status: str
    summary: dict[str, Any]
    columns: list[Column]
    values: np.ndarray  # rows of [time, column values...]
    error: MasterError | None = None
    warnings: list[str] = field(default_factory=list)
    files: dict[str, Path] = field(default_factory=dict)

    def column(self, label: str) -> np.ndarray:
        """The values of ``component.variable`` (or ``time``) over the completed rows."""
        if label == "time":
            return self.values[:, 0]
        for index, column in enumerate(self.columns):
            if column.label == label:
                return self.values[:, index + 1]
        raise KeyError(f"{label} was not recorded")


def simulate(
    system: str | Path,
    stop_time: float | None = None,
    step_size: float = 1e-3,
    start_time: float = 0.0,
    coupling: str = "gauss-seidel",
    order: list[str] | None = None,
    fmu: dict[str, str | Path] | None = None,
    parameters: dict[str, str | float | int | bool] | None = None,
    record: list[str] | None = None,
    out_dir: str | Path | None = None,
    plot: bool = False,
    realtime: bool = False,
    progress: bool | None = None,
    echo_log: bool = False,
    on_start: Callable[[str], None] | None = None,
) -> SimulationResult:
    """Run ``system`` (an .ssp or .ssd file) from ``start_time`` to ``stop_time`` with a fixed step.

    ``fmu`` replaces components by other FMUs with the same interface; ``parameters`` sets start values by
    ``component.variable`` (text is parsed by the variable's type); ``record`` lists the variables to record
    (default: every output of every component). ``progress=None`` shows a progress bar only on a terminal
    and only for runs that last longer than a second. Problems with the inputs raise :class:`MasterError`
    before the first step; a failure during the run is returned as ``status == "failed"``. ``on_start`` is
    called with a one-line description when the first step begins.
    """
    structure = load_system_structure(system)
    if stop_time is None:
        stop_time = structure.default_stop_time
    if stop_time is None or not math.isfinite(stop_time) or stop_time <= start_time:
        raise MasterError(
            f"the stop time must be a finite number after the start time {start_time} s, not {stop_time!r}",
            file=str(structure.file),
        )
    check_options(step_size, coupling, str(structure.file))
    steps = math.floor((stop_time - start_time) / step_size + 1e-9)
    if steps < 1:
        raise MasterError(
            f"the stop time {stop_time} s is less than one step ({step_size} s) after the start",
            file=str(structure.file),
        )
    out = None if out_dir is None else Path(out_dir)
    texts = {key: _as_text(value) for key, value in (parameters or {}).items()}
    overrides = {key: Path(value) for key, value in (fmu or {}).items()}

    interrupts = DeferredInterrupt()  # signals are taken between steps, never inside an FMU
    interrupts.start()
    try:
        load_started = time.perf_counter()
        running = System(structure, overrides, texts, record, echo_log=echo_log)
        warnings = list(running.warnings)
        try:
            algorithm = FixedStepAlgorithm(running, step_size, coupling, order)
            interrupts.check()  # a signal while the FMUs loaded
        except BaseException:
            running.free()
            raise
        status, error, failure_time = "completed", None, None
        recorder = Recorder(running.columns, steps)
        timer = None
        bar = None
        loop_started = time.perf_counter()
        try:
            algorithm.initialize(start_time, start_time + steps * step_size)
            algorithm.prepare_recording(recorder)
            bar = _progress_bar(steps, progress)
            if on_start is not None:
                on_start(
                    f"simulating {structure.file}: {len(structure.components)} components, {start_time:g} to "
                    f"{start_time + steps * step_size:g} s in {steps} steps of {step_size:g} s ({coupling})"
                )
            loop_started = time.perf_counter()
            timer = RealTimeTimer(start_time, wall_start=loop_started) if realtime else None
            interrupts.check()
            after_step = _after_step_hook(bar, timer, interrupts)
            algorithm.run(recorder, start_time, steps, after_step)
        except StepFailure as failure:
            status, error, failure_time = "failed", failure.error, failure.time
        except MasterError as failure:
            status, error = "failed", failure
        except KeyboardInterrupt:
            status = "interrupted"
        finally:
            loop_wall = time.perf_counter() - loop_started
            if bar is not None:
                bar.close()
            running.free()
    finally:
        interrupts.stop()
    total_wall = time.perf_counter() - load_started

    completed_steps = max(recorder.rows - 1, 0)
    simulated = completed_steps * step_size
    summary: dict[str, Any] = {
        "status": status,
        "system": str(structure.file),
        "start_time_s": start_time,
        "stop_time_s": stop_time,
        "end_time_s": start_time + simulated,
        "step_size_s": step_size,
        "steps": completed_steps,
        "coupling": coupling,
        "order": [m.name for m in algorithm.order],
        "wall_time_s": loop_wall,
        "total_wall_time_s": total_wall,
        "realtime_factor": (simulated / loop_wall) if loop_wall > 0 and completed_steps else None,
        "wall_time_per_step_us": (1e6 * loop_wall / completed_steps) if completed_steps else None,
        "components": {
            d.name: str(overrides.get(d.name, d.fmu_path or d.fmu_source)) for d in structure.components
        },
        "parameters": texts,
        "recorded_columns": len(recorder.columns),
        "warnings": warnings,
        "error": None if error is None else error.as_dict(),
        "failed_at_time_s": failure_time,
        "python": sys.version.split()[0],
        "machine": platform.platform(),
    }
    if timer is not None:
        summary["realtime_overruns"] = timer.overruns
        summary["realtime_max_lateness_s"] = timer.max_lateness
    result = SimulationResult(status, summary, recorder.columns, recorder.values(), error, warnings)
    if out is not None:
        result.files = write_outputs(result, recorder, out, plot)
    return result


def write_outputs(result: SimulationResult, recorder: Recorder, out: Path, plot: bool) -> dict[str, Path]:
    """Write results.csv, summary.json and, if asked, the figures; return the paths written."""
    out.mkdir(parents=True, exist_ok=True)
    files = {"results": out / "results.csv", "summary": out / "summary.json"}
    recorder.write_csv(files["results"])
    write_json(files["summary"], result.summary)
    if plot and recorder.rows > 1:
        from master.plotting import plot_results

        for path in plot_results(result, out):
            files[path.stem] = path
    return files


def _as_text(value: str | float | int | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _progress_bar(steps: int, progress: bool | None):
    if progress is False or (progress is None and not sys.stderr.isatty()):
        return None
    from tqdm import tqdm

    return tqdm(
        total=steps,
        unit="step",
        delay=0.0 if progress else 1.0,
        file=sys.stderr,
        mininterval=0.25,
        leave=False,
    )


def _after_step_hook(bar, timer: RealTimeTimer | None, interrupts: DeferredInterrupt):
    def after_step(step: int, simulated_time: float) -> None:
        interrupts.check()
        if timer is not None:
            timer.wait_until(simulated_time)
        if bar is not None and step % PROGRESS_UPDATE_STEPS == 0:
            bar.update(PROGRESS_UPDATE_STEPS)

    return after_step

"""Running a system: the Python API behind ``python -m master simulate``.

>>> from master import simulate
>>> result = simulate("build/crane.ssp", stop_time=10.0, out_dir="out")   # doctest: +SKIP
>>> result.status, result.summary["realtime_factor"]                       # doctest: +SKIP

With ``out_dir``, the run streams its rows to ``results.csv`` as it goes (:mod:`master.observer`) and writes
``summary.json`` at its start (``status: running``), rewrites it every second and at its end: a failed step
or an interrupt (Ctrl-C, or SIGTERM where the CLI turns it into an interrupt) ends with the rows computed so
far and a summary saying where and why the run ended; a run killed outright leaves the rows up to about
half a second before the kill and a summary that still says ``running``. Every FMU instance is freed before
``simulate`` returns.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import math
import os
import platform
import shutil
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from master.algorithm import FixedStepAlgorithm, StepFailure, check_options
from master.checkpoint import (
    Checkpoint,
    Checkpointer,
    check_same_options,
    check_states_can_be_saved,
    read_checkpoint,
    restore,
    steps_per_interval,
)
from master.dcp.remote import LinkOptions
from master.errors import MasterError
from master.interrupts import DeferredInterrupt
from master.observer import (
    Column,
    Recorder,
    ResultStream,
    ResultsWriteError,
    read_results,
    wait_until_no_writer,
    write_json,
)
from master.options import RESULT_FORMATS, RunOptions, as_text
from master.slave import FmuCallError
from master.system import Member, System
from master.system_structure import SystemStructure, load_system_structure
from master.timer import HISTOGRAM_BIN_S, RealTimeTimer, claim_the_processor

PROGRESS_UPDATE_STEPS = 250
SUMMARY_INTERVAL_S = 1.0  # [s] of wall time between rewrites of a running run's summary.json


@dataclass
class SimulationResult:
    """What a run produced. ``status`` is ``completed``, ``failed`` or ``interrupted``.

    A run with an output folder streamed its rows to ``results.csv``: :attr:`values` reads them back from
    there when first asked (bit for bit what was recorded), and :meth:`read_columns` reads only the columns
    given, which :meth:`column` then serves (less time and memory where a few columns of many are needed).
    A run without one kept them in memory.
    """

    status: str
    summary: dict[str, Any]
    columns: list[Column]
    error: MasterError | None = None
    warnings: list[str] = field(default_factory=list)
    files: dict[str, Path] = field(default_factory=dict)
    rows_in_memory: np.ndarray | None = None  # rows of [time, column values...], once in memory
    lateness_histogram: np.ndarray | None = None  # --realtime: steps per 1 us bin of lateness
    columns_read: dict[str, np.ndarray] = field(default_factory=dict)  # by read_columns, by label

    @property
    def values(self) -> np.ndarray:
        """The completed rows: ``[time, column values...]`` each."""
        if self.rows_in_memory is None:
            self.rows_in_memory = read_results(self.files["results"]).values
        return self.rows_in_memory

    @property
    def row_count(self) -> int:
        """The number of completed rows (the start row included)."""
        if self.rows_in_memory is None and self.columns_read:
            return len(next(iter(self.columns_read.values())))
        return len(self.values)

    def read_columns(self, labels: Iterable[str]) -> None:
        """Read the recorded ones of ``labels`` (``time`` or ``component.variable``) from results.csv in
        one pass, for :meth:`column`; labels not recorded are left out, and a run in memory reads nothing."""
        if self.rows_in_memory is not None or "results" not in self.files:
            return
        recorded = {"time", *(column.label for column in self.columns)}
        wanted = [
            label for label in dict.fromkeys(labels) if label in recorded and label not in self.columns_read
        ]
        if wanted:
            read = read_results(self.files["results"], wanted)
            self.columns_read.update({label: read.values[:, i] for i, label in enumerate(read.labels)})

    def column(self, label: str) -> np.ndarray:
        """The values of ``component.variable`` (or ``time``) over the completed rows."""
        if self.rows_in_memory is None and label in self.columns_read:
            return self.columns_read[label]
        if label == "time":
            return self.values[:, 0]
        for index, column in enumerate(self.columns):
            if column.label == label:
                return self.values[:, index + 1]
        raise KeyError(f"{label} was not recorded")


def simulate(
    system: str | Path,
    options: RunOptions | None = None,
    *,
    out_dir: str | Path | None = None,
    resume: bool = False,
    on_start: Callable[[str], None] | None = None,
    link_options: LinkOptions | None = None,
    **option_values: Any,
) -> SimulationResult:
    """Run ``system`` (an .ssp or .ssd file) with ``options`` (:class:`~master.options.RunOptions`), from
    its start time to its stop time with a fixed step.

    The options may also be given one by one as keywords, by their field names
    (``simulate(system, stop_time=5.0, coupling="jacobi")``); given with ``options``, they replace its own.
    ``fmu`` replaces components by other FMUs with the same interface; ``parameters`` sets start values by
    ``component.variable`` (text is parsed by the variable's type); ``record`` lists the variables to record
    (default: every output of every component; a name may hold shell wildcards, ``hydraulics.pressure_*``),
    ``leave_out`` the columns to leave out of those (by name or pattern alike; one that matches none is
    refused); ``output_interval`` [s, a whole multiple of the step] records only the communication points
    that lie on its grid from the start. ``progress=None`` shows a progress bar only on a terminal and only
    for runs that last longer than a second. Problems with the inputs raise :class:`MasterError`
    before the first step; a failure during the run is returned as ``status == "failed"``. ``on_start`` is
    called with a one-line description when the first step begins.

    ``checkpoint_interval`` [s of simulated time, a whole multiple of the step] saves a checkpoint that
    often into ``out_dir`` (every FMU must be able to serialize its state). ``resume=True`` continues the
    stopped or killed run in ``out_dir`` from its last checkpoint and appends to its results; the options
    must be the ones that run was started with (:mod:`master.checkpoint`). ``realtime`` paces the
    steps to the wall clock (:mod:`master.timer`); ``catch_up`` then runs the steps after an overrun without
    waiting until the run is on schedule again (by default the schedule moves instead).
    ``results_format="parquet"`` also writes ``results.parquet`` (typed columns, through pyarrow) beside
    results.csv when the run ends.

    ``dcp`` replaces components by DCP slaves, each given by its slave description file (a component whose
    source in the SSD is such a file is one already): stepped in NRT, or in SRT on their own clocks with
    ``realtime``, whose link figures summary.json reports under ``dcp_links`` (:mod:`master.dcp.remote`;
    ``link_options`` sets its timeouts). ``dcp_route`` ``"slave"`` sends the data between two DCP slaves
    straight from one to the other (summary.json's ``dcp_routes``), ``"master"`` relays it.
    """
    if options is None:
        options = RunOptions(**option_values)
    elif not isinstance(options, RunOptions):
        raise TypeError(f"options must be RunOptions, not {type(options).__name__}")
    elif option_values:
        options = options.replace(**option_values)
    plan = _plan_run(system, options, out_dir, resume)
    # Signals are taken between steps, never inside an FMU, and not while the last results are written.
    interrupts = DeferredInterrupt()
    interrupts.start()
    try:
        run = _Run(plan, interrupts, link_options)
        run.step_through(on_start)
        return run.result()
    finally:
        interrupts.stop()


@dataclass(frozen=True)
class _RunPlan:
    """A run's inputs, checked before anything loads: the system, its options (the stop time resolved),
    the step counts, the output folder and the checkpoint to resume from."""

    structure: SystemStructure
    options: RunOptions
    steps: int
    out: Path | None
    record_every: int
    checkpoint_every: int | None
    saved: dict[str, Any]  # what a checkpoint records of the options
    checkpoint: Checkpoint | None

    @property
    def file(self) -> str:
        return str(self.structure.file)

    @property
    def first_step(self) -> int:
        return 0 if self.checkpoint is None else self.checkpoint.step

    @property
    def texts(self) -> dict[str, str]:
        return {key: as_text(value) for key, value in self.options.parameters.items()}

    @property
    def overrides(self) -> dict[str, Path]:
        return {key: Path(value) for key, value in self.options.fmu.items()}

    @property
    def dcp_overrides(self) -> dict[str, Path]:
        return {key: Path(value) for key, value in self.options.dcp.items()}


def _plan_run(system: str | Path, options: RunOptions, out_dir: str | Path | None, resume: bool) -> _RunPlan:
    """Read the system file and check the options against it; find the checkpoint to resume from."""
    structure = load_system_structure(system)
    file = str(structure.file)
    if options.stop_time is None:
        options = options.replace(stop_time=structure.default_stop_time)
    steps = _check_times(options, file)
    out = None if out_dir is None else Path(out_dir)
    if out is not None:
        _check_output_folder(out)
    _check_results_format(options.results_format, file)
    late = options.dcp_max_late_steps
    if isinstance(late, bool) or not isinstance(late, int) or late < 0:
        raise MasterError(
            f"--dcp-max-late-steps must be a whole number of steps, at least 0, not {late!r}", file=file
        )
    record_every = 1
    if options.output_interval is not None:
        record_every = steps_per_interval(
            options.output_interval, options.step_size, "--output-interval", file
        )
    checkpoint_every = None
    if options.checkpoint_interval is not None:
        checkpoint_every = steps_per_interval(
            options.checkpoint_interval, options.step_size, "--checkpoint-interval", file
        )
        if out is None:
            raise MasterError("checkpoints need an output folder", file=file)
    saved = options.checkpointed(structure.file)
    checkpoint = None
    if resume:
        if out is None:
            raise MasterError("resuming needs the output folder of the run to resume", file=file)
        wait_until_no_writer(out / "results.csv")  # a killed run's writer may be finishing its rows
        checkpoint = _checkpoint_to_resume(out, saved)
    return _RunPlan(structure, options, steps, out, record_every, checkpoint_every, saved, checkpoint)


def _check_times(options: RunOptions, file: str) -> int:
    """The number of steps of the run; a MasterError for times or a step that make no run."""
    start_time, stop_time, step_size = options.start_time, options.stop_time, options.step_size
    if not math.isfinite(start_time):
        raise MasterError(f"the start time must be a finite number, not {start_time!r}", file=file)
    if stop_time is None or not math.isfinite(stop_time) or stop_time <= start_time:
        raise MasterError(
            f"the stop time must be a finite number after the start time {start_time} s, not {stop_time!r}",
            file=file,
        )
    check_options(step_size, options.coupling, file)
    steps = math.floor((stop_time - start_time) / step_size + 1e-9)
    if steps < 1:
        raise MasterError(
            f"the stop time {stop_time} s is less than one step ({step_size} s) after the start", file=file
        )
    return steps


def _check_results_format(results_format: str, file: str) -> None:
    """Refuse an unknown results format, and parquet without pyarrow."""
    if results_format not in RESULT_FORMATS:
        raise MasterError(
            f"unknown results format {results_format!r}; choose one of {', '.join(RESULT_FORMATS)}", file=file
        )
    if results_format == "parquet" and importlib.util.find_spec("pyarrow") is None:
        raise MasterError("--format parquet needs pyarrow (pip install pyarrow)", file=file)


class _Run:
    """One run as it goes: the loaded system, its recording, and what its summary reports.

    Making one loads the system and prepares the recording (freeing the FMUs if that fails);
    :meth:`step_through` initialises and steps it, and :meth:`result` closes the results and writes the
    summary.
    """

    def __init__(
        self, plan: _RunPlan, interrupts: DeferredInterrupt, link_options: LinkOptions | None
    ) -> None:
        options = plan.options
        self.plan, self.options, self.interrupts = plan, options, interrupts
        self.load_started = time.perf_counter()
        self.system = System(
            plan.structure,
            plan.overrides,
            plan.texts,
            options.record,
            echo_log=options.echo_log,
            dcp_overrides=plan.dcp_overrides,
            realtime=options.realtime,
            link_options=link_options,
            dcp_route=options.dcp_route,
            leave_out=options.leave_out,
            max_late_steps=options.dcp_max_late_steps,
        )
        self.stream: ResultStream | None = None
        try:
            self.algorithm = FixedStepAlgorithm(
                self.system, options.step_size, options.coupling, options.order
            )
            self.algorithm.steps_done = plan.first_step
            if plan.checkpoint_every is not None:
                check_states_can_be_saved(self.system)
            self.recorder = self._recorder()
        except BaseException:
            self.system.free()
            raise
        self.warnings = [*self.system.warnings, *self.algorithm.warnings]
        self.status, self.error = "completed", None
        self.failure_time: float | None = None
        self.failure_step: int | None = None
        self.timer: RealTimeTimer | None = None
        self.realtime_granted: dict[str, Any] | None = None
        self.bar = None
        self.loop_started = self.loop_ended = time.perf_counter()
        self.components = {
            d.name: str(
                plan.dcp_overrides.get(d.name, plan.overrides.get(d.name, d.fmu_path or d.fmu_source))
            )
            for d in plan.structure.components
        }
        self.machine = (
            platform.platform()
        )  # once: it takes milliseconds, and a summary is written every second

    def _recorder(self) -> Recorder:
        """The recorder of the run: in memory, or streaming to the output folder (checked for space)."""
        plan, columns = self.plan, self.system.columns
        if plan.out is None:
            recorder = _allocate_recorder(columns, plan.steps // plan.record_every, plan.file)
        self.interrupts.check()  # a signal while the FMUs loaded
        if plan.out is not None:
            _check_disk_space(plan.out, columns, plan.steps // plan.record_every, plan.file)
            plan.out.mkdir(parents=True, exist_ok=True)
            self.stream = ResultStream(
                plan.out / "results.csv",
                plan.out / "summary.json",
                columns,
                start=None if plan.checkpoint is None else plan.checkpoint.results_bytes,
                parquet=plan.out / "results.parquet" if self.options.results_format == "parquet" else None,
            )
            recorder = Recorder(columns, plan.steps + 1, self.stream)
            if plan.checkpoint is not None:
                recorder.handed_over = plan.checkpoint.rows  # the rows up to the checkpoint are in the file
        return recorder

    def describe(self, status: str, loop_wall: float | None = None) -> dict[str, Any]:
        """The summary of the run as it stands (``running``) or as it ended (after ``loop_wall``)."""
        plan, options = self.plan, self.options
        step_size = options.step_size
        if loop_wall is None:
            loop_wall = time.perf_counter() - self.loop_started
        completed_steps = self.algorithm.steps_done
        simulated = completed_steps * step_size
        stepped = (completed_steps - plan.first_step) * step_size  # by this process
        summary: dict[str, Any] = {
            "status": status,
            "system": plan.file,
            "start_time_s": options.start_time,
            "stop_time_s": options.stop_time,
            "end_time_s": options.start_time + simulated,
            "step_size_s": step_size,
            "steps": completed_steps,
            "coupling": options.coupling,
            "order": [m.name for m in self.algorithm.order],
            "wall_time_s": loop_wall,
            "total_wall_time_s": time.perf_counter() - self.load_started,
            "realtime_factor": (stepped / loop_wall) if loop_wall > 0 and stepped > 0 else None,
            "wall_time_per_step_us": (1e6 * loop_wall * step_size / stepped) if stepped > 0 else None,
            "components": self.components,
            "parameters": plan.texts,
            "recorded_columns": len(self.recorder.columns),
            "recorded_rows": self.recorder.recorded,
            "output_interval_s": step_size * plan.record_every,
            "results_format": options.results_format,
            "warnings": self.warnings,
            "error": None if self.error is None else self.error.as_dict(),
            "failed_at_time_s": self.failure_time,
            "failed_at_step": self.failure_step,  # the step from failed_at_time_s that did not complete
            "interrupted_by": self.interrupts.received if status == "interrupted" else None,
            "checkpoint_interval_s": options.checkpoint_interval,
            "resumed_at_step": None if plan.checkpoint is None else plan.checkpoint.step,
            "python": sys.version.split()[0],
            "machine": self.machine,
        }
        if self.timer is not None:
            summary.update(self.timer.report())
            summary["realtime_granted"] = self.realtime_granted
        for member in self.system.members.values():
            for key, entry in member.slave.summary_entries().items():
                summary.setdefault(key, {})[member.name] = entry
        return summary

    def step_through(self, on_start: Callable[[str], None] | None) -> None:
        """Initialise the system and take the steps; a failure or an interrupt ends the run with its status.
        Every FMU instance is freed at the end."""
        try:
            self._initialise_and_step(on_start)
        except StepFailure as failure:
            self.status, self.error = "failed", failure.error
            self.failure_time, self.failure_step = failure.time, failure.step
        except MasterError as failure:  # in initialisation
            self.status, self.error, self.failure_time = "failed", failure, self.options.start_time
        except ResultsWriteError as failure:
            self._writing_failed(failure)
        except KeyboardInterrupt:
            self.status = "interrupted"
        finally:
            self.loop_ended = time.perf_counter()
            if self.bar is not None:
                self.bar.close()
            self.warnings += self.system.free()

    def _initialise_and_step(self, on_start: Callable[[str], None] | None) -> None:
        plan, options = self.plan, self.options
        if self.stream is not None:
            self.stream.send_summary(self.describe("running"))
        self.algorithm.initialize(options.start_time, options.start_time + plan.steps * options.step_size)
        if plan.checkpoint is not None:
            restore(self.system, plan.checkpoint)
        self.algorithm.prepare_recording(self.recorder)
        self.bar = _progress_bar(plan.steps - plan.first_step, options.progress)
        if on_start is not None:
            on_start(self._first_line())
        # a signal from here on is taken after the first step: the results then hold t_0 and t_1
        report = None if self.stream is None else _SummaryUpdates(self.recorder, self.stream, self.describe)
        checkpoints = None
        if plan.checkpoint_every is not None and self.stream is not None:
            checkpoints = Checkpointer(
                self.system, self.recorder, self.stream, plan.saved, plan.checkpoint_every
            )
        others = [] if self.stream is None else [self.stream.process.pid]
        pacing = claim_the_processor(others) if options.realtime else contextlib.nullcontext(None)
        with pacing as granted:
            self.realtime_granted = granted
            self.loop_started = time.perf_counter()
            if options.realtime:
                self._start_the_clock()
            after_step = _after_step_hook(self.bar, self.timer, self.interrupts, report, checkpoints)
            self.algorithm.run(
                self.recorder, options.start_time, plan.steps, after_step, plan.first_step, plan.record_every
            )

    def _start_the_clock(self) -> None:
        """A paced run: the DCP slaves' clocks, then the master's timer from the loop's start."""
        options = self.options
        clocked = self.system.members_on_own_clocks()
        if clocked:
            self.loop_started = start_own_clocks(clocked, options.step_size)
        # a slave's own clock does not move after the master's overruns: the master catches up
        keep_schedule = options.catch_up or bool(clocked)
        resumed_time = options.start_time + self.plan.first_step * options.step_size
        self.timer = RealTimeTimer(
            resumed_time, wall_start=self.loop_started, catch_up=keep_schedule, collect_garbage=True
        )

    def _first_line(self) -> str:
        """What the run says when its first step begins."""
        plan, options = self.plan, self.options
        resumed = "" if plan.checkpoint is None else f", resumed at t = {plan.checkpoint.time:g} s"
        return (
            f"simulating {plan.structure.file}: {len(plan.structure.components)} components, "
            f"{options.start_time:g} to {options.start_time + plan.steps * options.step_size:g} s in "
            f"{plan.steps} steps of {options.step_size:g} s ({options.coupling}){resumed}"
        )

    def _writing_failed(self, failure: ResultsWriteError) -> None:
        self.status, self.error = "failed", _results_write_failure(failure, self.plan.out)
        self.failure_time = self.options.start_time + self.algorithm.steps_done * self.options.step_size

    def result(self) -> SimulationResult:
        """Close the results (the writer's last rows), then the result, with summary.json and the figures
        written if the run has an output folder."""
        loop_wall = self.loop_ended - self.loop_started
        if self.stream is not None:
            try:
                self.recorder.flush()
            except ResultsWriteError:
                pass  # the writer ended: close() says why
            try:
                self.stream.close()
            except ResultsWriteError as failure:
                if self.error is None:
                    self._writing_failed(failure)
        result = SimulationResult(
            self.status,
            self.describe(self.status, loop_wall),
            self.recorder.columns,
            self.error,
            self.warnings,
            rows_in_memory=self.recorder.values() if self.stream is None else None,
            lateness_histogram=None if self.timer is None else self.timer.histogram,
        )
        if self.plan.out is not None:
            result.files = write_outputs(result, self.plan.out, self.options.plot, self.interrupts)
        return result


def start_own_clocks(clocked: list[Member], step_size: float) -> float:
    """Start the clocks of the members that step on their own (soft real-time DCP slaves) at the next whole
    second but one of the wall clock (DCP's STC_run gives its start time in whole seconds of Unix time);
    wait until one and a half steps after it and return that instant on :func:`time.perf_counter`, where
    the master's own paced loop starts: a slave ends its first step one step after its clock's start, so
    its first outputs are there for the master's first step, half a step ahead of it (where a slave's first
    step takes longer, the master waits for its outputs and then catches up)."""
    start = int(time.time()) + 2
    instant = time.perf_counter() + (start - time.time())
    for member in clocked:
        try:
            member.slave.start_clock(start, instant)
        except FmuCallError as error:
            raise MasterError(str(error), file=member.slave.source_label, component=member.name) from error
    instant += 1.5 * step_size
    while time.perf_counter() < instant:
        time.sleep(min(0.01, max(instant - time.perf_counter(), 0.0)))
    for member in clocked:  # a slow first step: the master catches up after it
        try:
            member.slave.await_first_outputs()
        except FmuCallError as error:
            raise MasterError(str(error), file=member.slave.source_label, component=member.name) from error
    return instant


def write_outputs(
    result: SimulationResult,
    out: Path,
    plot: bool,
    interrupts: DeferredInterrupt | None = None,
) -> dict[str, Path]:
    """Write the figures if asked and summary.json last (results.csv is written already); return the paths.

    With ``interrupts`` (active while this runs), a signal that arrives while the files are written skips
    the figures and makes a completed run's summary say ``interrupted``.
    """
    # A completed run took no signal during its steps: any signal noted came after them.
    signals_before = 0 if interrupts is None or result.status == "completed" else interrupts.count

    def signalled_since_the_run() -> bool:
        return interrupts is not None and interrupts.count > signals_before

    out.mkdir(parents=True, exist_ok=True)
    files = {"results": out / "results.csv", "summary": out / "summary.json"}
    if (out / "results.parquet").is_file() and result.summary.get("results_format") == "parquet":
        files["parquet"] = out / "results.parquet"
    result.files = files
    try:
        if plot and result.summary["steps"] > 0 and not signalled_since_the_run():
            from master.plotting import plot_lateness, plot_results

            for path in plot_results(result, out):
                files[path.stem] = path
            if result.lateness_histogram is not None and result.lateness_histogram.any():
                figure = out / "realtime_lateness.png"
                path = plot_lateness(result.lateness_histogram, HISTOGRAM_BIN_S, figure)
                files[path.stem] = path
    except OSError as problem:  # a full disk, say: the results and the summary matter more
        result.warnings.append(f"{out}: the figures were not written: {problem}")
    if result.status == "completed" and signalled_since_the_run():
        result.status = "interrupted"
        result.summary.update(
            status="interrupted", interrupted_by=interrupts.received, interrupted_while="writing the results"
        )
    try:
        write_json(files["summary"], result.summary)
    except OSError as problem:
        failure = MasterError(f"cannot write the summary: {problem}", file=str(files["summary"]))
        if result.error is None:
            result.status, result.error = "failed", failure
        else:
            result.warnings.append(str(failure))
    return files


class _SummaryUpdates:
    """Rewrites summary.json (``status: running``) every :data:`SUMMARY_INTERVAL_S` of wall time."""

    def __init__(self, recorder: Recorder, stream: ResultStream, describe: Callable[[str], dict]) -> None:
        self.recorder = recorder
        self.stream = stream
        self.describe = describe
        self.due = time.perf_counter() + SUMMARY_INTERVAL_S

    def __call__(self) -> None:
        now = time.perf_counter()
        if now >= self.due:
            self.recorder.flush()  # the summary counts the rows that are in the file
            self.stream.send_summary(self.describe("running"))
            self.due = now + SUMMARY_INTERVAL_S


def _results_write_failure(failure: ResultsWriteError, out: Path) -> MasterError:
    """The run's error when the results writer failed (a full disk, say)."""
    return MasterError(f"writing the results failed: {failure}", file=str(out))


def _nearest_existing(path: Path) -> Path:
    """``path`` or the nearest of its parents that exists (where a folder to be created would go)."""
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    return existing


def _check_output_folder(out: Path) -> None:
    """Refuse, before anything runs, an output folder that is a file or cannot be created or written."""
    existing = _nearest_existing(out)
    if not existing.is_dir():
        what = "the output folder is a file" if existing == out else f"{existing} is a file, not a folder"
        raise MasterError(f"cannot write the results there: {what}", file=str(out))
    if not os.access(existing, os.W_OK | os.X_OK):
        raise MasterError(f"cannot write the results there: {existing} is not writable", file=str(out))


def _allocate_recorder(columns: list[Column], steps: int, file: str) -> Recorder:
    """The recorder for ``steps`` steps, or a MasterError if that recording cannot fit in memory."""
    needed = (steps + 1) * (len(columns) + 1) * 8
    physical = _physical_memory()
    problem = None
    if physical is not None and needed > physical:
        problem = f"more than this machine's {physical / 1e9:.3g} GB of memory"
    else:
        try:
            return Recorder(columns, steps + 1)
        except (MemoryError, ValueError) as error:  # ValueError: more rows than numpy can index
            problem = f"more than can be allocated ({error})"
    raise MasterError(
        f"recording {steps:.6g} steps of {len(columns)} columns needs {needed / 1e9:.3g} GB, {problem}: "
        "shorten the run, lengthen the step or --record fewer variables",
        file=file,
    )


def _checkpoint_to_resume(out: Path, options: dict[str, Any]) -> Checkpoint:
    """The last checkpoint of the run in ``out``, if that run did not complete and had these options."""
    summary_path = out / "summary.json"
    try:
        status = json.loads(summary_path.read_text(encoding="utf-8")).get("status")
    except (OSError, ValueError, AttributeError):
        status = None  # a run killed before its first summary: the checkpoint decides
    if status == "completed":
        raise MasterError("nothing to resume: the run completed", file=str(summary_path))
    checkpoint = read_checkpoint(out)
    check_same_options(checkpoint, options, out)
    return checkpoint


def _check_disk_space(out: Path, columns: list[Column], steps: int, file: str) -> None:
    """Refuse a run whose results.csv cannot fit on the disk of ``out`` even at two bytes a value (one
    digit and a comma: no value is shorter)."""
    needed = (steps + 1) * (len(columns) + 1) * 2
    free = shutil.disk_usage(_nearest_existing(out)).free
    if needed > free:
        raise MasterError(
            f"recording {steps:.6g} steps of {len(columns)} columns needs at least {needed / 1e9:.3g} GB "
            f"of disk for results.csv, more than the {free / 1e9:.3g} GB free there: shorten the run, "
            "lengthen the step or --record fewer variables",
            file=file,
        )


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None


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


def _after_step_hook(
    bar,
    timer: RealTimeTimer | None,
    interrupts: DeferredInterrupt,
    report: _SummaryUpdates | None,
    checkpoints: Checkpointer | None,
):
    # what takes time (a checkpoint, a summary) comes before the wait: it uses the step's slack when paced
    def after_step(step: int, simulated_time: float) -> None:
        if checkpoints is not None:
            checkpoints.after_step(step, simulated_time)
        interrupts.check()
        if step % PROGRESS_UPDATE_STEPS == 0:
            if bar is not None:
                bar.update(PROGRESS_UPDATE_STEPS)
            if report is not None:
                report()
        if timer is not None:
            timer.wait_until(simulated_time)

    return after_step

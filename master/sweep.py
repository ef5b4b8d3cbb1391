"""Parameter sweeps on Dask: many independent runs of the master, one row each, restartable.

This is the generic half of a sweep command: it knows parameter names (``component.variable``), system
files, processes and Dask, and nothing of what is swept. The other half (what a sweep file names, which
command line each run is, the figures of merit, a figure) belongs to the plugin command that uses it (for
the crane, ``python -m master sweep`` of the ``crane_scenarios`` package); it imports this module, never
the other way round.

- **Parameter space**: :func:`parameter_space` reads a sweep file's ``[grid]`` (every combination) and
  ``[sample]`` (a seeded random sample) tables; :func:`settable_variables` and :func:`normalise_values`
  check the names and values against the FMUs of a system file without loading any FMU.
- **Run identity**: :func:`run_identifier` is the run's index and a short hash of what defines it, so a rerun
  of the same sweep finds the same folders ``OUT/runs/<id>/``.
- **One run**: :func:`execute_run` is the Dask task. It runs ``python -m master ARGUMENTS`` in a fresh
  child process (``python -m master.sweep`` is that child's entry point, :func:`master.cli.main` with the
  run's arguments, so a plugin's command such as ``run SCENARIO`` is found through its entry point as on the
  command line), so Python FMU module state never leaks from one run into the next and a crashing FMU takes
  down only its own process; it returns the exit code and the run's ``summary.json``.
- **The sweep**: :func:`run_sweep` skips runs whose ``summary.json`` says ``completed``, submits the others,
  and rewrites ``OUT/sweep.csv`` (and ``sweep.parquet`` if pyarrow is importable) atomically each time a run
  finishes. Ctrl-C (or SIGTERM) asks the running runs to stop after their current step, keeps every
  finished row and returns with ``interrupted`` set.
- **Workers**: :func:`dask_client` starts a LocalCluster of single-threaded worker processes, or connects
  to an existing scheduler.
"""

from __future__ import annotations

import csv
import ctypes
import hashlib
import io
import itertools
import json
import logging
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import threading
import time
import uuid
import zipfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from master.errors import MasterError
from master.observer import atomic_write_text

Value = bool | int | float | str

STATUS_OK, STATUS_FAILED, STATUS_INTERRUPTED = "ok", "failed", "interrupted"
EXIT_INTERRUPTED = 130
RUN_LOG = "output.log"  # the child process's stdout and stderr, in the run's folder
STOP_POLL_S = 0.5  # how often a running task looks whether the sweep was interrupted
CHILD_STOP_TIMEOUT_S = 60.0  # how long a child asked to stop may take to write its results
INTERRUPT_GRACE_S = 90.0  # how long the client waits for the running runs after Ctrl-C
PARENT_PID_VARIABLE = "MASTER_SWEEP_PARENT_PID"
PACKAGE_ROOT = Path(__file__).resolve().parent.parent  # the folder that holds the ``master`` package
DISTRIBUTIONS = ("uniform", "log_uniform", "integers", "choice")
SAMPLE_KEYS = ("count", "seed")
PR_SET_PDEATHSIG = 1  # linux/prctl.h


# ----------------------------------------------------------------------------------------------------------
# The parameter space


@dataclass(frozen=True)
class ParameterSpace:
    """The swept names (grid first, then sample, each in file order) and one value dict per point."""

    names: list[str]
    points: list[dict[str, Value]]


def _is_scalar(value: object) -> bool:
    return isinstance(value, bool | int | float | str)


def _check_name(name: str, where: str, file: str) -> None:
    component, _, variable = name.partition(".")
    if not component or not variable:
        raise MasterError(f'{where} {name!r}: a parameter is named "component.variable"', file=file)


def grid_points(grid: Mapping[str, Any], file: str) -> list[dict[str, Value]]:
    """Every combination of the ``[grid]`` lists, the last name varying fastest."""
    if not isinstance(grid, Mapping) or not grid:
        raise MasterError("[grid] is empty: give at least one name = [values]", file=file)
    for name, values in grid.items():
        _check_name(name, "[grid]", file)
        if not isinstance(values, list) or not values:
            raise MasterError(
                f"[grid] {name!r}: expected a non-empty list of values, not {values!r}", file=file
            )
        for value in values:
            if not _is_scalar(value):
                raise MasterError(
                    f"[grid] {name!r}: {value!r} is not a number, a Boolean or a string", file=file
                )
        if len(set(map(repr, values))) != len(values):
            raise MasterError(f"[grid] {name!r}: a value appears twice in {values!r}", file=file)
    names = list(grid)
    return [dict(zip(names, combination, strict=True)) for combination in itertools.product(*grid.values())]


def _check_distribution(name: str, distribution: Any, file: str) -> tuple[str, list[Any]]:
    where = f"[sample] {name!r}"
    if not isinstance(distribution, Mapping) or len(distribution) != 1:
        raise MasterError(
            f"{where}: expected one of {{ uniform = [low, high] }}, {{ log_uniform = [low, high] }}, "
            f"{{ integers = [low, high] }}, {{ choice = [values] }}, not {distribution!r}",
            file=file,
        )
    ((kind, arguments),) = distribution.items()
    if kind not in DISTRIBUTIONS:
        raise MasterError(
            f"{where}: unknown distribution {kind!r} (known: {', '.join(DISTRIBUTIONS)})", file=file
        )
    if not isinstance(arguments, list) or not arguments:
        raise MasterError(f"{where}: {kind} needs a non-empty list, not {arguments!r}", file=file)
    if kind == "choice":
        if not all(_is_scalar(value) for value in arguments):
            raise MasterError(f"{where}: choice values must be numbers, Booleans or strings", file=file)
        return kind, arguments
    numbers = [value for value in arguments if isinstance(value, int | float) and not isinstance(value, bool)]
    if len(arguments) != 2 or len(numbers) != 2 or not all(math.isfinite(value) for value in numbers):
        raise MasterError(
            f"{where}: {kind} needs [low, high], two finite numbers, not {arguments!r}", file=file
        )
    low, high = numbers
    if not low < high:
        raise MasterError(f"{where}: {kind} needs low < high, not {arguments!r}", file=file)
    if kind == "log_uniform" and low <= 0:
        raise MasterError(f"{where}: log_uniform needs 0 < low, not {arguments!r}", file=file)
    if kind == "integers" and not all(isinstance(value, int) for value in numbers):
        raise MasterError(f"{where}: integers needs two integers, not {arguments!r}", file=file)
    return kind, numbers


def _draw(kind: str, arguments: list[Any], uniform: float) -> Value:
    """One value of a distribution from one uniform number in [0, 1)."""
    if kind == "uniform":
        low, high = arguments
        return low + (high - low) * uniform
    if kind == "log_uniform":
        low, high = arguments
        return math.exp(math.log(low) + (math.log(high) - math.log(low)) * uniform)
    if kind == "integers":
        low, high = arguments
        return low + min(int(uniform * (high - low + 1)), high - low)
    return arguments[min(int(uniform * len(arguments)), len(arguments) - 1)]


def sample_points(sample: Mapping[str, Any], file: str) -> list[dict[str, Value]]:
    """``count`` points drawn from the ``[sample]`` distributions with ``random.Random(seed)``.

    Only ``Random.random()`` is used (its sequence for a given seed is the same in every Python version);
    the points are drawn one after another, each name in file order.
    """
    if not isinstance(sample, Mapping):
        raise MasterError("[sample] must be a table", file=file)
    for key in SAMPLE_KEYS:
        if key not in sample:
            raise MasterError(
                f"[sample]: the key {key!r} is missing (a sample needs a count and a seed, so that a rerun "
                "draws the same points)",
                file=file,
            )
    count, seed = sample["count"], sample["seed"]
    if not isinstance(count, int) or isinstance(count, bool) or count < 1:
        raise MasterError(f"[sample] count: expected a positive integer, not {count!r}", file=file)
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise MasterError(f"[sample] seed: expected an integer, not {seed!r}", file=file)
    distributions = {}
    for name, distribution in sample.items():
        if name in SAMPLE_KEYS:
            continue
        _check_name(name, "[sample]", file)
        distributions[name] = _check_distribution(name, distribution, file)
    if not distributions:
        raise MasterError("[sample] is empty: give at least one name = { distribution }", file=file)
    generator = random.Random(seed)
    return [
        {
            name: _draw(kind, arguments, generator.random())
            for name, (kind, arguments) in distributions.items()
        }
        for _ in range(count)
    ]


def parameter_space(content: Mapping[str, Any], file: str) -> ParameterSpace:
    """The points of a sweep file's ``[grid]`` and ``[sample]``; with both, each grid point x each sample."""
    if "grid" not in content and "sample" not in content:
        raise MasterError("the sweep has neither a [grid] nor a [sample] table: nothing to run", file=file)
    grid = grid_points(content["grid"], file) if "grid" in content else [{}]
    sample = sample_points(content["sample"], file) if "sample" in content else [{}]
    both = set(grid[0]) & set(sample[0])
    if both:
        raise MasterError(f"{', '.join(sorted(both))}: both in [grid] and in [sample]", file=file)
    points = [{**grid_point, **sample_point} for grid_point in grid for sample_point in sample]
    return ParameterSpace(names=[*grid[0], *sample[0]], points=points)


# ----------------------------------------------------------------------------------------------------------
# Names and values against the system's FMUs


@dataclass(frozen=True)
class VariableInfo:
    """What a sweep needs to know of a variable: its type (the SSP name: an FMI 3.0 Float64 is Real, an Int32
    Integer), causality and variability."""

    type_name: str
    causality: str
    variability: str


def settable_variables(system: str | Path) -> dict[str, dict[str, VariableInfo]]:
    """``{component: {variable: info}}`` from the modelDescription.xml of each FMU of ``system``.

    Reads the files only; no FMU is loaded (this runs in the sweep's client process).
    """
    from fmpy import read_model_description

    from master.system_structure import load_system_structure, ssp_type_name

    structure = load_system_structure(system)
    variables: dict[str, dict[str, VariableInfo]] = {}
    for component in structure.components:
        if component.fmu_path is not None:
            label, data = str(component.fmu_path), component.fmu_path.read_bytes()
        else:
            label, data = f"{structure.file}!{component.fmu_source}", component.fmu_bytes_loader()
        try:
            description = read_model_description(io.BytesIO(data), validate=False)
        except (zipfile.BadZipFile, KeyError, OSError, ValueError) as error:
            raise MasterError(
                f"cannot read the FMU's modelDescription.xml ({error})", file=label, component=component.name
            ) from error
        variables[component.name] = {
            variable.name: VariableInfo(
                ssp_type_name(variable.type), variable.causality, variable.variability
            )
            for variable in description.modelVariables
        }
    return variables


def normalise_value(value: Value, info: VariableInfo, where: str, file: str) -> Value:
    """``value`` as the Python type of the variable's FMI type, or a MasterError naming ``where``."""
    if info.type_name == "Real" and isinstance(value, int | float) and not isinstance(value, bool):
        if not math.isfinite(value):
            raise MasterError(f"{where}: {value!r} is not a finite number", file=file)
        return float(value)
    if (
        info.type_name in ("Integer", "Enumeration")
        and isinstance(value, int)
        and not isinstance(value, bool)
    ):
        return value
    if info.type_name == "Boolean" and isinstance(value, bool):
        return value
    if info.type_name == "String" and isinstance(value, str):
        return value
    raise MasterError(f"{where}: {value!r} is not a value of this {info.type_name} variable", file=file)


def check_name(
    name: str, variables: Mapping[str, Mapping[str, VariableInfo]], where: str, file: str
) -> VariableInfo:
    """The variable ``component.variable`` of the system, if it can be set; else a MasterError."""
    component, _, variable = name.partition(".")
    if component not in variables:
        raise MasterError(
            f"{where} {name!r}: no component {component!r} (the system has: {', '.join(variables)})",
            file=file,
        )
    info = variables[component].get(variable)
    if info is None:
        raise MasterError(
            f"{where} {name!r}: the component {component!r} has no variable {variable!r}", file=file
        )
    if info.causality not in ("parameter", "input") or info.variability == "constant":
        raise MasterError(
            f"{where} {name!r}: cannot be set, it is a {info.variability} {info.causality}", file=file
        )
    return info


def normalise_values(
    values: Mapping[str, Value], variables: Mapping[str, Mapping[str, VariableInfo]], where: str, file: str
) -> dict[str, Value]:
    """``values`` checked against the system (names settable, types right) and converted to their types."""
    checked = {}
    for name, value in values.items():
        info = check_name(name, variables, where, file)
        checked[name] = normalise_value(value, info, f"{where} {name!r}", file)
    return checked


def as_text(value: Value) -> str:
    """A value as ``--set`` text: exact for floats (``repr``), ``true``/``false`` for Booleans."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


# ----------------------------------------------------------------------------------------------------------
# Runs


def run_identifier(index: int, definition: Mapping[str, Any], width: int = 4) -> str:
    """``<index>-<hash>``: the run's place in the sweep and 8 hex digits of SHA-256 of its definition.

    ``definition`` is everything that makes the run what it is (for a crane sweep: the scenario, the stop
    time and every parameter value); it is hashed as JSON with sorted keys, floats written exactly.
    """
    text = json.dumps(definition, sort_keys=True, allow_nan=False, separators=(",", ":"))
    return f"{index:0{width}d}-{hashlib.sha256(text.encode('utf-8')).hexdigest()[:8]}"


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its id, the swept values for its row, and the master CLI arguments.

    ``arguments`` follow ``python -m master`` (for example ``run NAME --set ...``) and lack ``--out``, which
    :func:`execute_run` adds: the run's folder ``<runs folder>/<run_id>``.
    """

    index: int
    run_id: str
    values: dict[str, Value]
    arguments: tuple[str, ...]


@dataclass
class RunOutcome:
    """What one run left behind: the child's exit code, its summary.json, the end of its output.

    ``stopped`` says that the sweep's interrupt asked the run to stop.
    """

    exit_code: int | None
    summary: dict[str, Any] | None
    log_tail: list[str] = field(default_factory=list)
    process_wall_time_s: float | None = None
    stopped: bool = False


def read_summary(folder: Path) -> dict[str, Any] | None:
    """The run's summary.json, or None if it is missing or unreadable."""
    try:
        return json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def completed_summary(folder: Path, figures: Sequence[str]) -> dict[str, Any] | None:
    """The summary of a run that needs no rerun: status ``completed``, every figure present, results.csv."""
    summary = read_summary(folder)
    if summary is None or summary.get("status") != "completed" or not (folder / "results.csv").is_file():
        return None
    if any(name not in summary for name in figures):
        return None  # the process ended between writing the master's summary and adding the figures
    return summary


def _stop_event(name: str | None) -> Any:
    if name is None:
        return None
    from distributed import Event

    return Event(name)


def _stop_requested(event: Any) -> bool:
    if event is None:
        return False
    try:
        return bool(event.is_set())
    except Exception:  # the scheduler cannot be reached now: go on (a worker that loses it ends, and so
        return False  # does its run, see _end_with_parent)


def _child_environment() -> dict[str, str]:
    environment = dict(os.environ)
    path = environment.get("PYTHONPATH")
    environment["PYTHONPATH"] = str(PACKAGE_ROOT) + (os.pathsep + path if path else "")
    environment[PARENT_PID_VARIABLE] = str(os.getpid())
    return environment


def _wait_for_child(process: subprocess.Popen, event: Any) -> tuple[int, bool]:
    """The child's exit code, and whether it was asked to stop because the sweep was interrupted.

    SIGTERM rather than SIGINT: the master takes both alike (it stops after its current step and writes its
    results), but the child inherits the worker's ignored SIGINT until it has imported the master, whereas
    SIGTERM ends it at once in that phase, when it has computed nothing yet.
    """
    while True:
        try:
            return process.wait(timeout=STOP_POLL_S), False
        except subprocess.TimeoutExpired:
            pass
        if _stop_requested(event):
            process.send_signal(signal.SIGTERM)
            try:
                return process.wait(timeout=CHILD_STOP_TIMEOUT_S), True
            except subprocess.TimeoutExpired:
                process.kill()
                return process.wait(), True


def _log_tail(path: Path, lines: int = 20) -> list[str]:
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return []
    return [line for line in text.splitlines() if line.strip()][-lines:]


def execute_run(run: SweepRun, runs_folder: str, stop_event_name: str | None = None) -> RunOutcome | None:
    """Run one sweep run in a fresh child process and wait for it (the Dask task).

    The run's folder is emptied first (a previous, unfinished attempt), then holds what the master writes
    and ``output.log``. Returns None without running if the sweep was interrupted before the task started.
    """
    event = _stop_event(stop_event_name)
    if _stop_requested(event):
        return None
    folder = Path(runs_folder) / run.run_id
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    command = [sys.executable, "-m", "master.sweep", *run.arguments, "--out", str(folder)]
    started = time.perf_counter()
    with open(folder / RUN_LOG, "wb") as log:
        process = subprocess.Popen(
            command,
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=PACKAGE_ROOT,
            env=_child_environment(),
        )
        try:
            exit_code, stopped = _wait_for_child(process, event)
        except BaseException:
            process.kill()
            process.wait()
            raise
    return RunOutcome(
        exit_code=exit_code,
        summary=read_summary(folder),
        log_tail=_log_tail(folder / RUN_LOG),
        process_wall_time_s=time.perf_counter() - started,
        stopped=stopped,
    )


def _error_text(outcome: RunOutcome) -> str:
    error = (outcome.summary or {}).get("error")
    if error:
        where = [part for part in (error.get("file"), error.get("component")) if part]
        if error.get("variable"):
            where.append(str(error["variable"]))
        return ": ".join([*where, str(error.get("message", ""))])
    messages = [line for line in outcome.log_tail if line.startswith("error:")]
    if messages:
        return messages[-1].removeprefix("error:").strip()
    code = outcome.exit_code
    if code is not None and code < 0:
        return f"the run's process was killed by {signal.Signals(-code).name}"
    if outcome.log_tail:
        return f"exit code {code}: {outcome.log_tail[-1]}"
    return f"exit code {code}"


def outcome_status(outcome: RunOutcome) -> tuple[str, str]:
    """(status, error text) of a run: ok, failed or interrupted."""
    status = (outcome.summary or {}).get("status")
    if outcome.exit_code == 0 and status == "completed":
        return STATUS_OK, ""
    if status == "interrupted" or outcome.exit_code == EXIT_INTERRUPTED or outcome.stopped:
        summary = outcome.summary or {}
        if "end_time_s" in summary:
            return STATUS_INTERRUPTED, (
                f"interrupted at t = {summary['end_time_s']:.6g} s of {summary['stop_time_s']:.6g} s"
            )
        return STATUS_INTERRUPTED, "interrupted before the first step"
    return STATUS_FAILED, _error_text(outcome)


RUN_FIGURES = ("stop_time_s", "steps", "wall_time_s", "realtime_factor")  # of every run, also a failed one


def make_row(run: SweepRun, outcome: RunOutcome, figures: Sequence[str]) -> dict[str, Any]:
    """The sweep table's row of a run: id, swept values, status, error, figures.

    A run that is not ``ok`` keeps only the figures that say how far it got (``RUN_FIGURES``); its other
    figures of merit stay empty, as they would describe a part of the run only.
    """
    status, error = outcome_status(outcome)
    error = " ".join(error.split())  # one line: FMU messages may hold line breaks
    summary = outcome.summary or {}
    row: dict[str, Any] = {"run_id": run.run_id, **run.values, "status": status, "error": error}
    for name in figures:
        keep = status == STATUS_OK or name in RUN_FIGURES
        row[name] = summary.get(name) if keep else None
    return row


# ----------------------------------------------------------------------------------------------------------
# The table


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_table(out_dir: Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> dict[str, Path]:
    """Write ``sweep.csv`` (and ``sweep.parquet`` if pyarrow is importable) atomically; return the paths."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(column)) for column in columns])
    files = {"table": out_dir / "sweep.csv"}
    atomic_write_text(files["table"], buffer.getvalue())
    parquet = _write_parquet(out_dir / "sweep.parquet", columns, rows)
    if parquet is not None:
        files["parquet"] = parquet
    return files


def _write_parquet(path: Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> Path | None:
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        return None
    table = pyarrow.table({column: [row.get(column) for row in rows] for column in columns})
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        pyarrow.parquet.write_table(table, temporary)
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path


# ----------------------------------------------------------------------------------------------------------
# Workers


@contextmanager
def _ignoring_sigint() -> Iterator[None]:
    """SIGINT ignored while worker processes are spawned: they inherit it and survive a terminal's Ctrl-C.

    The sweep's client takes Ctrl-C and stops the runs itself; a worker killed by it would lose its run's
    outcome. The master's child processes take SIGINT again (see :func:`child_main`).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def dask_client(scheduler: str | None, workers: int | None, announce: Callable[[str], None]) -> Iterator[Any]:
    """A Dask client: connected to ``scheduler``, or to a new LocalCluster of ``workers`` processes.

    The LocalCluster has one single-threaded worker process per core (``workers`` default:
    ``os.cpu_count()``); each run also gets a child process of its own (:func:`execute_run`).
    """
    from distributed import Client, LocalCluster

    if scheduler is not None:
        if workers is not None:
            raise MasterError(
                "--workers sets the size of a local cluster; it cannot be used with --scheduler"
            )
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as error:
            raise MasterError(f"cannot connect to the Dask scheduler ({error})", file=scheduler) from error
        try:
            threads = {
                address: info.get("nthreads") for address, info in client.scheduler_info()["workers"].items()
            }
            announce(f"connected to {scheduler}: {len(threads)} workers, {sum(threads.values())} threads")
            for address, count in threads.items():
                if count != 1:
                    announce(
                        f"warning: the worker {address} has {count} threads, so it runs {count} runs at once"
                    )
            yield client
        finally:
            client.close()
        return
    count = (os.cpu_count() or 1) if workers is None else workers
    if count < 1:
        raise MasterError(f"--workers {count}: at least one worker is needed")
    with _ignoring_sigint():
        cluster = LocalCluster(
            n_workers=count,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
    try:
        client = Client(cluster)
        try:
            announce(f"local Dask cluster: {count} single-threaded worker process{'es' if count > 1 else ''}")
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


# ----------------------------------------------------------------------------------------------------------
# The sweep


@dataclass
class SweepReport:
    """What a sweep did: the table's rows, how many runs were skipped and ran, whether it was interrupted."""

    rows: list[dict[str, Any]]
    columns: list[str]
    total: int
    skipped: int
    ran: int
    interrupted: bool
    files: dict[str, Path] = field(default_factory=dict)

    def count(self, status: str) -> int:
        """How many rows have ``status`` (ok, failed or interrupted)."""
        return sum(1 for row in self.rows if row["status"] == status)


def _progress_bar(total: int, initial: int, progress: bool | None) -> Any:
    if progress is False or (progress is None and not sys.stderr.isatty()):
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", file=sys.stderr, dynamic_ncols=True)


def run_sweep(
    runs: Sequence[SweepRun],
    out_dir: str | Path,
    parameter_names: Sequence[str],
    figures: Sequence[str],
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    announce: Callable[[str], None] | None = None,
) -> SweepReport:
    """Run ``runs`` on Dask, one task each, and keep ``out_dir/sweep.csv`` up to date.

    Runs whose folder ``out_dir/runs/<id>`` holds a completed summary are not run again; their rows come
    from that summary. A failed run is a row with its error; the sweep goes on. KeyboardInterrupt (Ctrl-C,
    or SIGTERM where the CLI turns it into one) stops the sweep: the running runs are asked to stop after
    their current step and are recorded ``interrupted``, runs not started get no row, finished rows stay.
    """
    out = Path(out_dir).resolve()
    runs_folder = out / "runs"
    say = announce or (lambda line: print(line, file=sys.stderr, flush=True))
    columns = ["run_id", *parameter_names, "status", "error", *figures]
    rows: dict[str, dict[str, Any]] = {}
    todo = []
    for run in runs:
        summary = completed_summary(runs_folder / run.run_id, figures)
        if summary is None:
            todo.append(run)
        else:
            rows[run.run_id] = make_row(run, RunOutcome(exit_code=0, summary=summary), figures)
    order = {run.run_id: run.index for run in runs}

    def table() -> list[dict[str, Any]]:
        return sorted(rows.values(), key=lambda row: order[row["run_id"]])

    out.mkdir(parents=True, exist_ok=True)
    files = write_table(out, columns, table())
    report = SweepReport([], columns, len(runs), len(runs) - len(todo), 0, False, files)
    if len(todo) < len(runs):
        say(
            f"{len(runs) - len(todo)} of {len(runs)} runs are complete in {runs_folder} and are not run again"
        )
    if todo:
        bar = None  # made once the cluster is up, so that its start's messages do not cut into the bar

        def tell(line: str) -> None:
            if bar is None:
                say(line)
            else:
                bar.write(line, file=sys.stderr)

        def finished(run: SweepRun, outcome: RunOutcome) -> None:
            row = make_row(run, outcome, figures)
            rows[run.run_id] = row
            report.files = write_table(out, columns, table())
            report.ran += 1
            line = f"run {run.run_id}: {row['status']}" + (f": {row['error']}" if row["error"] else "")
            if bar is None or row["status"] != STATUS_OK:
                tell(line)
            if bar is not None:
                bar.update(1)

        try:
            local_workers = min(workers or os.cpu_count() or 1, len(todo))  # no idle worker processes
            with dask_client(scheduler, workers if scheduler else local_workers, say) as client:
                bar = _progress_bar(len(runs), len(runs) - len(todo), progress)
                report.interrupted = _submit_and_collect(client, todo, str(runs_folder), finished, tell)
        except KeyboardInterrupt:
            report.interrupted = True
        finally:
            if bar is not None:
                bar.close()
    report.rows = table()
    report.files = write_table(out, columns, report.rows)
    return report


def _submit_and_collect(
    client: Any,
    todo: Sequence[SweepRun],
    runs_folder: str,
    finished: Callable[[SweepRun, RunOutcome], None],
    say: Callable[[str], None],
) -> bool:
    """Submit one task per run and record each as it finishes; True if interrupted."""
    from distributed import Event, as_completed

    session = uuid.uuid4().hex[:12]
    stop_name = f"master-sweep-stop-{session}"
    stop = Event(stop_name, client=client)
    session_started = time.time()
    futures = {}
    for run in todo:
        future = client.submit(
            execute_run,
            run,
            runs_folder,
            stop_name,
            key=f"sweep-{run.run_id}-{session}",
            pure=False,
            retries=0,
        )
        futures[future] = run
    pending = set(futures)
    try:
        for future in as_completed(list(futures)):
            pending.discard(future)
            finished(futures[future], _outcome_of(future))
        return False
    except KeyboardInterrupt:
        pass
    # The event stays set: a task that starts or looks later stops too (it is one name on the scheduler).
    say("interrupted: asking the running runs to stop after their current step (Ctrl-C again: do not wait)")
    stop.set()
    try:
        for future in as_completed(list(pending), timeout=INTERRUPT_GRACE_S):
            pending.discard(future)
            outcome = _outcome_of(future)
            if outcome is not None:
                finished(futures[future], outcome)
    except (KeyboardInterrupt, TimeoutError):
        pass
    for future in pending:
        future.cancel()
        run = futures[future]
        log = Path(runs_folder) / run.run_id / RUN_LOG
        if log.is_file() and log.stat().st_mtime >= session_started:  # it started in this session
            finished(run, RunOutcome(None, read_summary(log.parent), stopped=True))
    return True


def _outcome_of(future: Any) -> RunOutcome | None:
    """The task's outcome; an exception of the task itself (not of the run) becomes a failed outcome."""
    try:
        return future.result()
    except KeyboardInterrupt:
        raise
    except Exception as error:
        return RunOutcome(exit_code=None, summary=None, log_tail=[f"error: the sweep task failed: {error!r}"])


# ----------------------------------------------------------------------------------------------------------
# The child process of a run: ``python -m master.sweep <master CLI arguments>``


def _end_with_parent() -> None:
    """Linux: have the kernel send SIGTERM to this process when the worker that started it dies.

    SIGTERM makes the master stop after its current step and write its results, as Ctrl-C does, so a run
    never outlives the sweep that started it.
    """
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        return
    expected = os.environ.get(PARENT_PID_VARIABLE)
    if expected and os.getppid() != int(expected):  # the worker died before prctl took effect
        os._exit(EXIT_INTERRUPTED)


def child_main(arguments: list[str]) -> None:
    """Run ``python -m master ARGUMENTS`` as a sweep's child: taking SIGINT again, ending with its worker."""
    _end_with_parent()
    signal.signal(signal.SIGINT, signal.default_int_handler)  # the worker process ignores SIGINT
    from master.cli import main

    main(arguments)  # ends the process with os._exit


if __name__ == "__main__":
    child_main(sys.argv[1:])

"""The command line.

    python -m master simulate SYSTEM --stop-time T [options]   run any .ssp / .ssd system
    python -m master list                                      the crane scenarios
    python -m master run NAME [options]                        run a crane scenario by name
    python -m master sweep SWEEP_FILE --out DIR [options]      a parameter sweep of a scenario on Dask

Exit codes: 0 the run completed; 1 the run failed during stepping (results up to the failure are written);
2 bad input (a file, component, variable or option; nothing was run); 3 an internal error of the master
(with its traceback); 4 ``run --require-demands`` only: the run completed but its hold cycle did not
complete or it missed a hard demand of chapter 3 (docs/scenarios.md); 130 interrupted by SIGINT or SIGTERM
(results so far are written). For ``sweep``: 0
every run completed, 1 at least one run failed (its row says why), 2 a bad sweep file, 130 interrupted.

The process ends with ``os._exit`` after flushing its output: pythonfmu 0.7 can abort the interpreter's
own exit-time cleanup ("corrupted double-linked list") after Python FMUs were loaded, even when every
instance was freed. Every file is written and closed before that point.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import traceback
from pathlib import Path

from master.algorithm import COUPLINGS
from master.errors import MasterError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL_ERROR, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
EXIT_DEMANDS_NOT_MET = 4  # run --require-demands: the cycle did not complete or a hard demand was missed


def _add_run_options(command: argparse.ArgumentParser, defaults_from: str) -> None:
    """The options that ``simulate`` and ``run`` share; ``defaults_from`` names where defaults come from."""
    command.add_argument(
        "--stop-time", type=float, default=None, help=f"simulated end time [s] ({defaults_from})"
    )
    command.add_argument(
        "--step-size", type=float, default=None, help=f"communication step [s] ({defaults_from})"
    )
    command.add_argument(
        "--coupling",
        choices=COUPLINGS,
        default=None,
        help="gauss-seidel (components in SSD order) or jacobi (as libcosim and ecos); "
        f"default: {defaults_from}",
    )
    command.add_argument(
        "--fmu",
        action="append",
        default=[],
        metavar="COMPONENT=FILE.fmu",
        help="replace a component by another FMU with the same interface (repeatable)",
    )
    command.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="COMPONENT.VARIABLE=VALUE",
        help="set a parameter or input start value (repeatable)",
    )
    command.add_argument(
        "--out", default=None, help="folder for results.csv and summary.json (default ./out/...)"
    )
    command.add_argument("--plot", action="store_true", help="also write PNG figures")
    command.add_argument("--no-progress", action="store_true", help="never show a progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m master", description=__doc__.split("\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    simulate = commands.add_parser("simulate", help="run a system given as an .ssp or .ssd file")
    simulate.add_argument(
        "system", help="the system: an .ssp archive, or an .ssd file with its FMUs beside it"
    )
    _add_run_options(simulate, "default: the SSD's stop time, 0.001 s, gauss-seidel")
    simulate.add_argument(
        "--start-time", type=float, default=0.0, help="simulated start time [s] (default 0)"
    )
    simulate.add_argument(
        "--order", default=None, help="Gauss-Seidel order as comma-separated component names"
    )
    simulate.add_argument(
        "--record",
        action="append",
        default=None,
        metavar="COMPONENT.VARIABLE",
        help="record this variable (repeatable; default: every output of every component)",
    )
    simulate.add_argument(
        "--realtime", action="store_true", help="pace the steps to the wall clock, count overruns"
    )
    simulate.add_argument(
        "--log", action="store_true", help="print the FMUs' warnings and errors as they come"
    )
    commands.add_parser("list", help="list the crane scenarios (scenarios/*.toml)")
    run = commands.add_parser("run", help="run a crane scenario by name and print its figures of merit")
    run.add_argument("name", help="the scenario (see `python -m master list`)")
    run.add_argument("--system", default=None, help="another crane system file (default: the scenario's)")
    run.add_argument(
        "--require-demands",
        action="store_true",
        help=f"exit with {EXIT_DEMANDS_NOT_MET} if the run completed but its hold cycle did not, or it "
        "missed a hard demand (mean error <= 1 mm, max <= 10 mm, drop at reopening < 1 mm)",
    )
    _add_run_options(run, "default: the scenario's")
    sweep = commands.add_parser(
        "sweep", help="run a parameter sweep of a crane scenario on Dask, one row per run (docs/sweep.md)"
    )
    sweep.add_argument(
        "sweep_file", help="a sweep file (TOML), or the name of an example in scenarios/sweeps/"
    )
    sweep.add_argument(
        "--out",
        required=True,
        help="folder for sweep.csv, sweep.png and runs/<id>/ (rerun: skips complete runs)",
    )
    sweep.add_argument(
        "--scheduler", default=None, metavar="tcp://HOST:8786", help="use this Dask scheduler's workers"
    )
    sweep.add_argument(
        "--workers",
        type=int,
        default=None,
        help="size of the local cluster: single-threaded worker processes (default: one per core)",
    )
    sweep.add_argument("--system", default=None, help="another crane system file (default: the scenario's)")
    sweep.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    return parser


def _pairs(items: list[str], option: str) -> dict[str, str]:
    pairs = {}
    for item in items:
        key, separator, value = item.partition("=")
        if not separator or not key:
            raise MasterError(f"{option} {item!r}: expected NAME=VALUE")
        pairs[key.strip()] = value.strip()
    return pairs


def _announce(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def run_simulate(arguments: argparse.Namespace) -> int:
    from master.simulation import simulate

    result = simulate(
        arguments.system,
        stop_time=arguments.stop_time,
        step_size=1e-3 if arguments.step_size is None else arguments.step_size,
        start_time=arguments.start_time,
        coupling=arguments.coupling or "gauss-seidel",
        order=None if arguments.order is None else [n.strip() for n in arguments.order.split(",")],
        fmu=_pairs(arguments.fmu, "--fmu"),
        parameters=_pairs(arguments.set, "--set"),
        record=arguments.record,
        out_dir=Path(arguments.out or "out"),
        plot=arguments.plot,
        realtime=arguments.realtime,
        progress=False if arguments.no_progress else None,
        echo_log=arguments.log,
        on_start=_announce,
    )
    print_table(summary_rows(result.summary, result.files))
    return finish(result)


def run_list() -> int:
    from crane_scenarios.scenario import load_scenario, scenario_names

    names = scenario_names()
    width = max(len(name) for name in names)
    for name in names:
        scenario = load_scenario(name)
        print(f"{name:<{width}}  {scenario.stop_time:5.1f} s  {scenario.description}")
    return EXIT_OK


def run_scenario_command(arguments: argparse.Namespace) -> int:
    """``run``: the scenario, its figures of merit, cycle and demands; the exit code of its status, or
    EXIT_DEMANDS_NOT_MET with ``--require-demands`` when the completed run missed its cycle or a demand."""
    from crane_scenarios.runner import (
        metrics_table,
        run_scenario,
        unmet_requirements,
        verdict_rows,
        verdict_warnings,
    )

    result, metrics, scenario = run_scenario(
        arguments.name,
        out_dir=Path(arguments.out or Path("out") / arguments.name),
        parameters=_pairs(arguments.set, "--set"),
        fmu=_pairs(arguments.fmu, "--fmu"),
        plot=arguments.plot,
        stop_time=arguments.stop_time,
        step_size=arguments.step_size,
        coupling=arguments.coupling,
        progress=False if arguments.no_progress else None,
        on_start=_announce,
        system=arguments.system,
    )
    print(f"{scenario.name}: {scenario.description}")
    summary = result.summary
    print_table(metrics_table(metrics, summary) + verdict_rows(summary) + summary_rows(summary, result.files))
    for line in verdict_warnings(summary):
        print(line)
    sys.stdout.flush()
    code = finish(result)
    unmet = unmet_requirements(summary)
    if code == EXIT_OK and arguments.require_demands and unmet:
        print(f"error: --require-demands: {'; '.join(unmet)}", file=sys.stderr)
        return EXIT_DEMANDS_NOT_MET
    return code


def run_sweep_command(arguments: argparse.Namespace) -> int:
    """``sweep``: run the sweep file's runs on Dask; 0 all ok, 1 a run failed, 130 interrupted."""
    from crane_scenarios.sweep import run_sweep_file

    signal.signal(signal.SIGINT, signal.default_int_handler)  # also when started with SIGINT ignored
    report, sweep = run_sweep_file(
        arguments.sweep_file,
        Path(arguments.out),
        scheduler=arguments.scheduler,
        workers=arguments.workers,
        system=arguments.system,
        progress=False if arguments.no_progress else None,
        announce=_announce,
    )
    failed, interrupted = report.count("failed"), report.count("interrupted")
    print(
        f"{sweep.file.name}: {report.total} runs: {report.count('ok')} ok, {failed} failed, {interrupted} "
        f"interrupted; {report.ran} ran now, {report.skipped} were complete already"
    )
    print_table([(name, str(path)) for name, path in report.files.items()])
    if report.interrupted:
        print(
            "interrupted: the finished runs are in the table; run the same command again to go on",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    return EXIT_FAILED if failed else EXIT_OK


def finish(result) -> int:
    """Print the run's warnings and error; the exit code of its status."""
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    if result.status == "failed":
        print(f"error: {result.error}", file=sys.stderr)
        return EXIT_FAILED
    if result.status == "interrupted":
        print("interrupted: the results computed so far are written", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_OK


def summary_rows(summary: dict, files: dict[str, Path]) -> list[tuple[str, str]]:
    simulated = summary["end_time_s"] - summary["start_time_s"]
    rows = [
        ("status", summary["status"]),
        ("simulated", f"{simulated:.6g} s of {summary['stop_time_s']:.6g} s"),
        ("steps", f"{summary['steps']} x {summary['step_size_s']:.6g} s ({summary['coupling']})"),
        (
            "wall time",
            f"{summary['wall_time_s']:.3f} s stepping, {summary['total_wall_time_s']:.3f} s in all",
        ),
    ]
    if summary.get("realtime_factor") is not None:
        rows.append(
            (
                "real-time factor",
                f"{summary['realtime_factor']:.2f} ({summary['wall_time_per_step_us']:.1f} us per step)",
            )
        )
    if "realtime_overruns" in summary:
        rows.append(
            (
                "real-time overruns",
                f"{summary['realtime_overruns']} "
                f"(max lateness {1e3 * summary['realtime_max_lateness_s']:.3f} ms)",
            )
        )
    rows += [(name, str(path)) for name, path in files.items()]
    return rows


def print_table(rows: list[tuple[str, str]]) -> None:
    width = max(len(label) for label, _ in rows)
    for label, value in rows:
        print(f"{label:<{width}}  {value}")
    sys.stdout.flush()


def _raise_interrupt(signal_number: int, frame: object) -> None:  # signal handler signature
    raise KeyboardInterrupt(signal.Signals(signal_number).name)


def main(argv: list[str] | None = None) -> None:
    """Parse, run, flush, and end the process with the exit code (see the module docstring)."""
    arguments = build_parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    commands = {
        "simulate": lambda: run_simulate(arguments),
        "list": run_list,
        "run": lambda: run_scenario_command(arguments),
        "sweep": lambda: run_sweep_command(arguments),
    }
    try:
        code = commands[arguments.command]()
    except MasterError as error:
        print(f"error: {error}", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted before the first step: nothing was written", file=sys.stderr)
        code = EXIT_INTERRUPTED
    except Exception:  # a bug of the master itself: show it, and still end the process cleanly
        traceback.print_exc()
        code = EXIT_INTERNAL_ERROR
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)

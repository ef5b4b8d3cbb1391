"""The command line: ``python -m master simulate SYSTEM --stop-time T [options]``.

Exit codes: 0 the run completed; 1 the run failed during stepping (results up to the failure are written);
2 bad input (a file, component, variable or option; nothing was run); 130 interrupted by SIGINT or SIGTERM
(results so far are written); 3 an internal error of the master (with its traceback).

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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m master", description=__doc__.split("\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("simulate", help="run a system given as an .ssp or .ssd file")
    run.add_argument("system", help="the system: an .ssp archive, or an .ssd file with its FMUs beside it")
    run.add_argument(
        "--stop-time", type=float, default=None, help="simulated end time [s] (default: the SSD's)"
    )
    run.add_argument("--start-time", type=float, default=0.0, help="simulated start time [s] (default 0)")
    run.add_argument("--step-size", type=float, default=1e-3, help="communication step [s] (default 0.001)")
    run.add_argument(
        "--coupling",
        choices=COUPLINGS,
        default="gauss-seidel",
        help="gauss-seidel (default; components in SSD order) or jacobi (as libcosim and ecos)",
    )
    run.add_argument("--order", default=None, help="Gauss-Seidel order as comma-separated component names")
    run.add_argument(
        "--fmu",
        action="append",
        default=[],
        metavar="COMPONENT=FILE.fmu",
        help="replace a component by another FMU with the same interface (repeatable)",
    )
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="COMPONENT.VARIABLE=VALUE",
        help="set a parameter or input start value (repeatable)",
    )
    run.add_argument(
        "--record",
        action="append",
        default=None,
        metavar="COMPONENT.VARIABLE",
        help="record this variable (repeatable; default: every output of every component)",
    )
    run.add_argument("--out", default="out", help="folder for results.csv and summary.json (default ./out)")
    run.add_argument("--plot", action="store_true", help="also write PNG figures of the recorded variables")
    run.add_argument(
        "--realtime", action="store_true", help="pace the steps to the wall clock, count overruns"
    )
    run.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    run.add_argument(
        "--log", action="store_true", help="print the FMUs' warning and error messages as they come"
    )
    return parser


def _pairs(items: list[str], option: str) -> dict[str, str]:
    pairs = {}
    for item in items:
        key, separator, value = item.partition("=")
        if not separator or not key:
            raise MasterError(f"{option} {item!r}: expected NAME=VALUE")
        pairs[key.strip()] = value.strip()
    return pairs


def run_simulate(arguments: argparse.Namespace) -> int:
    from master.simulation import simulate

    result = simulate(
        arguments.system,
        stop_time=arguments.stop_time,
        step_size=arguments.step_size,
        start_time=arguments.start_time,
        coupling=arguments.coupling,
        order=None if arguments.order is None else [n.strip() for n in arguments.order.split(",")],
        fmu=_pairs(arguments.fmu, "--fmu"),
        parameters=_pairs(arguments.set, "--set"),
        record=arguments.record,
        out_dir=Path(arguments.out),
        plot=arguments.plot,
        realtime=arguments.realtime,
        progress=False if arguments.no_progress else None,
        echo_log=arguments.log,
        on_start=lambda line: print(line, file=sys.stderr, flush=True),
    )
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    print_summary(result.summary, result.files)
    if result.status == "failed":
        print(f"error: {result.error}", file=sys.stderr)
        return EXIT_FAILED
    if result.status == "interrupted":
        print("interrupted: the results computed so far are written", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_OK


def print_summary(summary: dict, files: dict[str, Path]) -> None:
    rows = [
        ("status", summary["status"]),
        (
            "simulated",
            f"{summary['end_time_s'] - summary['start_time_s']:.6g} s of {summary['stop_time_s']:.6g} s",
        ),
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
    for name, path in files.items():
        rows.append((name, str(path)))
    width = max(len(label) for label, _ in rows)
    for label, value in rows:
        print(f"{label:<{width}}  {value}")
    sys.stdout.flush()


def _raise_interrupt(signal_number: int, frame: object) -> None:
    raise KeyboardInterrupt(signal.Signals(signal_number).name)


def main(argv: list[str] | None = None) -> None:
    """Parse, run, flush, and end the process with the exit code (see the module docstring)."""
    parser = build_parser()
    arguments = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        code = run_simulate(arguments)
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

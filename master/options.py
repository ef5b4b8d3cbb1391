"""The options of a run: one typed record that the command line, :func:`master.simulation.simulate`,
checkpoints and the sweeps build and read.

Each option is a field of :class:`RunOptions`, written once with its type, unit, default and help text, and
the metadata of :mod:`master.command_fields` that says how the command line spells it and how it reads
(from which the command line's flags are built, :meth:`RunOptions.add_to`), and under which key a
checkpoint records it (``saved``): the options a checkpoint records are the ones that define the run's
results, so a resumed run must have the same ones. The other options (pacing, figures, progress, the FMUs'
log) say how a run is watched and may change from one part of a run to the next.

>>> options = RunOptions(stop_time=2.0, parameters={"plant.mass": 1.5})
>>> options.command_line()
['--stop-time', '2.0', '--set', 'plant.mass=1.5']
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from master.algorithm import COUPLINGS
from master.command_fields import COMMA_LIST, LIST, NEGATED_SWITCH, PAIRS, SWITCH, SWITCHES, CommandRecord
from master.command_fields import option as _option
from master.dcp.remote import MAX_LATE_STEPS
from master.system import DCP_ROUTES

RESULT_FORMATS = ("csv", "parquet")  # parquet: results.parquet beside results.csv
Value = bool | int | float | str
"""A start value as the Python API and the sweep files give it."""


@dataclass(frozen=True)
class RunOptions(CommandRecord):
    """How to run a system: its times, coupling, replaced components, start values, what to record and
    keep, and how to watch the run.

    ``stop_time`` None takes the system file's default stop time. The containers are stored as given
    (``order``, ``record`` and ``leave_out`` as tuples); :meth:`checkpointed` gives them in the form a
    checkpoint keeps.
    """

    start_time: float = _option(
        0.0, flag="--start-time", unit="s", saved="start_time_s", help="simulated start time"
    )
    stop_time: float | None = _option(
        None,
        flag="--stop-time",
        unit="s",
        saved="stop_time_s",
        help="simulated end time",
        default_text="the SSD's stop time",
    )
    step_size: float = _option(
        1e-3, flag="--step-size", unit="s", saved="step_size_s", help="communication step"
    )
    coupling: str = _option(
        "gauss-seidel",
        flag="--coupling",
        saved="coupling",
        choices=COUPLINGS,
        help="gauss-seidel (the components one after another, in the SSD's order or --order) or jacobi "
        "(all exchange, then all step, as libcosim and ecos)",
    )
    order: tuple[str, ...] | None = _option(
        None,
        flag="--order",
        saved="order",
        form=COMMA_LIST,
        metavar="A,B,C",
        help="Gauss-Seidel order as comma-separated component names",
        default_text="the SSD's order",
    )
    fmu: Mapping[str, str | Path] = _option(
        flag="--fmu",
        saved="fmu",
        form=PAIRS,
        factory=dict,
        metavar="COMPONENT=FILE.fmu",
        help="replace a component by another FMU with the same interface (repeatable)",
    )
    dcp: Mapping[str, str | Path] = _option(
        flag="--dcp",
        saved="dcp",
        form=PAIRS,
        factory=dict,
        metavar="COMPONENT=SLAVE.xml",
        help="replace a component by the DCP slave its slave description file describes, stepped in NRT "
        "(with --realtime: SRT) over UDP/IPv4 (repeatable; docs/dcp.md)",
    )
    dcp_route: str = _option(
        DCP_ROUTES[0],
        flag="--dcp-route",
        choices=DCP_ROUTES,
        help="slave: the connections between two DCP slaves go straight from one to the other, as DCP "
        "intends (the master still records the outputs); master: the master relays them",
    )
    parameters: Mapping[str, Value] = _option(
        flag="--set",
        saved="parameters",
        form=PAIRS,
        factory=dict,
        metavar="COMPONENT.VARIABLE=VALUE",
        help="set a parameter or input start value, text parsed by the variable's type (repeatable)",
    )
    record: tuple[str, ...] | None = _option(
        None,
        flag="--record",
        saved="record",
        form=LIST,
        metavar="COMPONENT.VARIABLE",
        help="record this variable, or every variable a pattern with shell wildcards matches "
        "('hydraulics.pressure_*'; repeatable)",
        default_text="every output of every component",
    )
    leave_out: tuple[str, ...] = _option(
        (),
        flag="--leave-out",
        saved="leave_out",
        form=LIST,
        metavar="COMPONENT.VARIABLE",
        help="leave this variable out of the recorded columns (every output, or what --record chose), or "
        "every one a pattern with shell wildcards matches ('controller.estimated_*'; one that matches none "
        "is refused; repeatable)",
    )
    checkpoint_interval: float | None = _option(
        None,
        flag="--checkpoint-interval",
        unit="s",
        saved="checkpoint_interval_s",
        metavar="S",
        help="save a checkpoint (every FMU's serialized state) every S seconds of simulated time, a whole "
        "multiple of the step",
        default_text="no checkpoints",
    )
    output_interval: float | None = _option(
        None,
        flag="--output-interval",
        unit="s",
        saved="output_interval_s",
        metavar="H",
        help="record every H seconds of simulated time only, a whole multiple of the step",
        default_text="every step",
    )
    results_format: str = _option(
        "csv",
        flag="--format",
        saved="results_format",
        choices=RESULT_FORMATS,
        help="csv: results.csv; parquet: also results.parquet (typed columns, pyarrow) beside it",
    )
    # how the run is watched (not recorded in a checkpoint)
    realtime: bool = _option(
        False,
        flag="--realtime",
        form=SWITCH,
        help="pace the steps to the wall clock; report the lateness and overruns (and DCP slaves' links)",
    )
    catch_up: bool = _option(
        False,
        flag="--catch-up",
        form=SWITCH,
        help="with --realtime: after an overrun, run the steps without waiting until on schedule again "
        "(without it the schedule moves by the overrun)",
    )
    dcp_max_late_steps: int = _option(
        MAX_LATE_STEPS,
        flag="--dcp-max-late-steps",
        metavar="N",
        help="with --realtime: the SRT steps in a row without new outputs from a DCP slave that the run "
        "tolerates, each keeping the last values; one more fails the run (docs/dcp.md)",
    )
    plot: bool = _option(False, flag="--plot", form=SWITCH, help="also write PNG figures")
    progress: bool | None = _option(
        None,
        flag="--no-progress",
        form=NEGATED_SWITCH,
        help="never show a progress bar (without it: on a terminal only, for runs over a second)",
    )
    echo_log: bool = _option(
        False, flag="--log", form=SWITCH, help="print the FMUs' warnings and errors as they come"
    )

    def __post_init__(self) -> None:
        for name in ("order", "record", "leave_out"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, tuple):
                object.__setattr__(self, name, tuple(value))
        for name in ("fmu", "dcp", "parameters"):
            object.__setattr__(self, name, dict(getattr(self, name) or {}))

    def replace(self, **changes: Any) -> RunOptions:
        """These options with ``changes`` (field names and values)."""
        return dataclasses.replace(self, **changes)

    def command_line(self, base: RunOptions | None = None) -> list[str]:
        """The command-line arguments that give the options that differ from ``base`` (default: the
        defaults), in field order: what :meth:`from_arguments` reads back into these options."""
        base = base or RunOptions()
        arguments: list[str] = []
        for option in dataclasses.fields(self):
            value = getattr(self, option.name)
            if value == getattr(base, option.name):
                continue
            flag, form = option.metadata["flag"], option.metadata["form"]
            if form == PAIRS:
                arguments += [
                    item for key, item in value.items() for item in (flag, f"{key}={as_text(item)}")
                ]
            elif form == LIST:
                arguments += [item for name in value for item in (flag, name)]
            elif form == COMMA_LIST:
                arguments += [flag, ",".join(value)]
            elif form in SWITCHES:
                arguments.append(flag)
            else:
                arguments += [flag, as_text(value)]
        return arguments

    def checkpointed(self, system: str | Path) -> dict[str, Any]:
        """What a checkpoint records of a run of ``system`` with these options (JSON types, paths
        resolved, start values as text); ``dcp`` only if it replaces a component."""
        saved: dict[str, Any] = {"system": str(Path(system).resolve())}
        for option in dataclasses.fields(self):
            key, value = option.metadata["saved"], getattr(self, option.name)
            if key is None or (option.name == "dcp" and not value):
                continue
            if option.name in ("fmu", "dcp"):
                value = {name: str(Path(path).resolve()) for name, path in value.items()}
            elif option.name == "parameters":
                value = {name: as_text(item) for name, item in value.items()}
            elif isinstance(value, tuple):
                value = list(value)
            saved[key] = value
        return saved

    @classmethod
    def from_checkpoint(cls, saved: Mapping[str, Any]) -> RunOptions:
        """The options a checkpoint recorded (:meth:`checkpointed`); those it lacks or holds as null are
        the defaults."""
        values = {}
        for option in dataclasses.fields(cls):
            key = option.metadata["saved"]
            if key is not None and saved.get(key) is not None:
                values[option.name] = saved[key]
        return cls(**values)


def as_text(value: Value) -> str:
    """A value as ``--set`` text: exact for floats (``repr``), ``true``/``false`` for Booleans."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)

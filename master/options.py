"""The options of a run: one typed record that the command line, :func:`master.simulation.simulate`,
checkpoints and the sweeps build and read.

Each option is a field of :class:`RunOptions`, written once with its type, unit, default and help text. Its
metadata says how the command line spells it (``flag``; the option's argparse destination follows from the
flag), how it reads (``form``, ``metavar``, ``choices``; the value's type is the field's), what its default
means where the value alone does not say it (``default_text``), and under which key a checkpoint records it
(``saved``): the options a checkpoint records are the ones that define the run's results, so a resumed run
must have the same ones. The other options (pacing, figures, progress, the FMUs' log) say how a run is
watched and may change from one part of a run to the next. :func:`master.cli.add_run_options` builds the
command line's flags from this metadata alone (:meth:`RunOptions.flags`).

>>> options = RunOptions(stop_time=2.0, parameters={"plant.mass": 1.5})
>>> options.command_line()
['--stop-time', '2.0', '--set', 'plant.mass=1.5']
"""

from __future__ import annotations

import argparse
import dataclasses
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from master.algorithm import COUPLINGS
from master.errors import MasterError
from master.system import DCP_ROUTES

RESULT_FORMATS = ("csv", "parquet")  # parquet: results.parquet beside results.csv
Value = bool | int | float | str
"""A start value as the Python API and the sweep files give it."""

PAIRS = "pairs"  # a repeatable NAME=VALUE option, a dict
LIST = "list"  # a repeatable option, a tuple of its values
COMMA_LIST = "comma list"  # one option holding comma-separated names, a tuple
SWITCH = "switch"  # an option without a value: True when given
NEGATED_SWITCH = "negated switch"  # an option without a value: False when given (--no-progress)
REPEATABLE = (PAIRS, LIST)
SWITCHES = (SWITCH, NEGATED_SWITCH)


def _option(
    default: Any = None,
    *,
    flag: str,
    help: str = "",  # the word argparse uses
    unit: str | None = None,
    saved: str | None = None,
    form: str | None = None,
    metavar: str | None = None,
    choices: Sequence[str] | None = None,
    default_text: str | None = None,
    factory: Any = None,
) -> Any:
    """A field of :class:`RunOptions`: its default (or default ``factory``) and its metadata."""
    metadata = {
        "flag": flag,
        "help": help,
        "unit": unit,
        "saved": saved,
        "form": form,
        "metavar": metavar,
        "choices": None if choices is None else tuple(choices),
        "default_text": default_text,
    }
    if factory is not None:
        return field(default_factory=factory, metadata=metadata)
    return field(default=default, metadata=metadata)


@dataclass(frozen=True)
class Flag:
    """How the command line spells one option of :class:`RunOptions` (from its field's metadata).

    ``value_type`` is what argparse converts a value with (float, int or str; None for a switch or a
    repeatable option, whose items stay text); ``default`` is the help text's words for the default, None
    for a switch (a switch not given is off).
    """

    name: str
    flag: str
    destination: str
    form: str | None
    value_type: type | None
    metavar: str | None
    choices: tuple[str, ...] | None
    help: str
    default: str | None


@dataclass(frozen=True)
class RunOptions:
    """How to run a system: its times, coupling, replaced components, start values, what to record and
    keep, and how to watch the run.

    ``stop_time`` None takes the system file's default stop time. The containers are stored as given
    (``order`` and ``record`` as tuples); :meth:`checkpointed` gives them in the form a checkpoint keeps.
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
        for name in ("order", "record"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, tuple):
                object.__setattr__(self, name, tuple(value))
        for name in ("fmu", "dcp", "parameters"):
            object.__setattr__(self, name, dict(getattr(self, name) or {}))

    def replace(self, **changes: Any) -> RunOptions:
        """These options with ``changes`` (field names and values)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def given(cls, arguments: argparse.Namespace) -> dict[str, Any]:
        """The options given on a command line, by field name: those of the parsed ``arguments`` whose
        command has the option and whose value is not the one an option left out has (None, no item,
        a switch not given)."""
        given = {}
        for option in dataclasses.fields(cls):
            flag, form = option.metadata["flag"], option.metadata["form"]
            value = getattr(arguments, _destination(flag), None)
            if value is None or (form in (*REPEATABLE, *SWITCHES) and not value):
                continue
            if form == PAIRS:
                value = parse_pairs(value, flag)
            elif form == COMMA_LIST:
                value = tuple(name.strip() for name in value.split(","))
            elif form == NEGATED_SWITCH:
                value = False
            given[option.name] = value
        return given

    @classmethod
    def from_arguments(cls, arguments: argparse.Namespace, defaults: RunOptions | None = None) -> RunOptions:
        """The options of a command line: those given (:meth:`given`), the others from ``defaults``."""
        return dataclasses.replace(defaults or cls(), **cls.given(arguments))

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

    @classmethod
    def flags(cls, default_texts: Mapping[str, str] | None = None) -> list[Flag]:
        """How the command line spells each option, in field order. ``default_texts`` gives, by field
        name, the words for a default that the command takes from elsewhere (``{"stop_time": "the
        scenario's"}``)."""
        types = typing.get_type_hints(cls)
        flags = []
        for option in dataclasses.fields(cls):
            metadata = option.metadata
            flags.append(
                Flag(
                    name=option.name,
                    flag=metadata["flag"],
                    destination=_destination(metadata["flag"]),
                    form=metadata["form"],
                    value_type=_value_type(types[option.name], metadata["form"]),
                    metavar=metadata["metavar"],
                    choices=metadata["choices"],
                    help=metadata["help"] + (f" [{metadata['unit']}]" if metadata["unit"] else ""),
                    default=(default_texts or {}).get(option.name, cls.default_text(option.name)),
                )
            )
        return flags

    @classmethod
    def default_text(cls, name: str) -> str | None:
        """The default of the option ``name`` as a help text says it (``0.001 s``); None for a switch."""
        option = next(option for option in dataclasses.fields(cls) if option.name == name)
        metadata = option.metadata
        if metadata["form"] in SWITCHES:
            return None
        if metadata["default_text"] is not None:
            return metadata["default_text"]
        default = option.default_factory() if option.default is dataclasses.MISSING else option.default
        if default is None or (metadata["form"] in REPEATABLE and not default):
            return "none"
        text = f"{default:g}" if isinstance(default, float) else str(default)
        return f"{text} {metadata['unit']}" if metadata["unit"] else text


def _value_type(annotation: Any, form: str | None) -> type | None:
    """What argparse converts an option's value with: the field's float or int (None allowed), else
    text; None for a switch or a repeatable option."""
    if form in SWITCHES or form in REPEATABLE:
        return None
    kinds = [kind for kind in typing.get_args(annotation) or (annotation,) if kind is not type(None)]
    return kinds[0] if len(kinds) == 1 and kinds[0] in (float, int) else str


def _destination(flag: str) -> str:
    """The argparse destination of an option (``--step-size``: ``step_size``)."""
    return flag.removeprefix("--").replace("-", "_")


def parse_pairs(items: Sequence[str], option: str) -> dict[str, str]:
    """``NAME=VALUE`` items of a repeatable option as a dict; a MasterError names the option otherwise."""
    pairs = {}
    for item in items:
        split = _assignment_split(item)
        if split is None or not item[:split].strip():
            raise MasterError(f"{option} {item!r}: expected NAME=VALUE")
        pairs[item[:split].strip()] = item[split + 1 :].strip()
    return pairs


def _assignment_split(item: str) -> int | None:
    """The index of the ``=`` between name and value in ``item``: the first one outside a quoted name.

    FMI's structured names may hold quoted parts in which ``=`` is a character of the name and ``\\'`` an
    escaped quote (``first.'gain = 2'=3`` sets the variable ``'gain = 2'``). A quote that never closes is no
    quoted part (a flat name such as ``it's``): then the first ``=`` counts. None if there is no such ``=``.
    """
    quoted = escaped = False
    for index, character in enumerate(item):
        if escaped:
            escaped = False
        elif quoted and character == "\\":
            escaped = True
        elif character == "'":
            quoted = not quoted
        elif character == "=" and not quoted:
            return index
    if quoted:
        return item.find("=") if "=" in item else None
    return None


def as_text(value: Value) -> str:
    """A value as ``--set`` text: exact for floats (``repr``), ``true``/``false`` for Booleans."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)

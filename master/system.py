"""The instantiated system: one FMU instance per component and the exchange plan of its connections.

Building a :class:`System` checks everything a connection or a start value can get wrong before the first
step, and names the file, component and variable of each problem: an unknown component or variable, an end
that is not an output or not an input, two values of different FMI types, an input fed twice. An input that
nothing feeds is allowed (it keeps its start value) and reported as a warning.

The exchange plan groups the connections by (source component, target component, type), so that one
exchange is one numpy gather-scatter per group between the preallocated buffers of :mod:`master.slave`.

Connections between two slaves that can exchange data without the master (two DCP slaves) are routed slave
to slave (``dcp_route="slave"``, :data:`DCP_ROUTES`): each pair's connections without a linear transformation
go straight from one to the other in the run (:meth:`master.slave_interface.Slave.route_to`); the master
still reads the source's outputs, records them and sets the target's inputs in initialisation.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from master.dcp.description import is_slave_description
from master.dcp.remote import MAX_LATE_STEPS, LinkOptions, load_dcp_slave
from master.errors import MasterError
from master.fmu_cache import unpack_fmu
from master.observer import Column
from master.slave import FMI_TYPES, ExchangeBuffer, FmuCallError, VariableInfo, load_slave, set_start_value
from master.slave_interface import Slave
from master.system_structure import ComponentDescription, Connection, SystemStructure, parse_value

# how data between two slaves that can exchange it directly travels: straight from one to the other, or
# relayed by the master
DCP_ROUTES = ("slave", "master")


@dataclass
class Transfer:
    """Connections from one component's outputs to another's inputs, of one FMI type.

    A component has a handful of connected inputs, so :meth:`apply` copies value by value between the
    ctypes arrays: for one to a few values that costs a fifth of a numpy gather and scatter, and allocates
    nothing. A linear transformation ``factor * value + offset`` is applied in float64 as numpy would.
    """

    source: ExchangeBuffer
    source_indices: np.ndarray
    target: ExchangeBuffer
    target_indices: np.ndarray
    factor: np.ndarray | None  # None where every connection is the identity
    offset: np.ndarray | None

    def __post_init__(self) -> None:
        pairs = zip(self.source_indices.tolist(), self.target_indices.tolist(), strict=True)
        if self.factor is None:
            self._copies = tuple(pairs)
            self._transforms: tuple = ()
        else:
            self._copies = ()
            self._transforms = tuple(
                (s, t, f, o)
                for (s, t), f, o in zip(pairs, self.factor.tolist(), self.offset.tolist(), strict=True)
            )

    def apply(self) -> None:
        source, target = self.source.values, self.target.values
        for s, t in self._copies:
            target[t] = source[s]
        for s, t, factor, offset in self._transforms:
            target[t] = source[s] * factor + offset


def labels_named(name: str, labels: Iterable[str]) -> list[str]:
    """The ``labels`` (``component.variable``) that ``name`` names: the one equal to it, else every one it
    matches as a pattern with shell wildcards (``*``, ``?``, ``[...]``), in their order."""
    labels = list(labels)
    if name in labels:
        return [name]
    return [label for label in labels if fnmatch.fnmatchcase(label, name)]


class UnmatchedLeaveOutError(MasterError):
    """A name given to leave out of the recording matches none of the columns the run would record."""

    def __init__(self, name: str, file: str) -> None:
        self.name = name
        super().__init__(
            f"--leave-out {name}: matches no recorded column (every output, or the columns --record chose)",
            file=file,
        )


class NonFiniteValueError(Exception):
    """A Real value read from a component (an output, or a recorded variable) is NaN or infinite."""

    def __init__(self, component: str, variable: str, value: float) -> None:
        self.component = component
        self.variable = variable
        self.value = value
        super().__init__(f"{component}.{variable} is {value!r}")


@dataclass
class Member:
    """One component of the running system and its buffers."""

    name: str
    slave: Slave
    inputs: dict[str, ExchangeBuffer] = field(default_factory=dict)  # by FMI type: connected inputs
    outputs: dict[str, ExchangeBuffer] = field(default_factory=dict)  # by FMI type: read after each step
    transfers_in: list[Transfer] = field(default_factory=list)
    real_outputs: ExchangeBuffer | None = None  # outputs["Real"], checked for NaN and infinity

    def set_inputs(self) -> None:
        for transfer in self.transfers_in:
            transfer.apply()
        for buffer in self.inputs.values():
            self.slave.set_values(buffer)

    def get_outputs(self) -> None:
        """Read the outputs; raise :class:`NonFiniteValueError` if a Real one is NaN or infinite.

        A NaN or an infinity would otherwise flow into the connected inputs and the results unnoticed. The
        check is one sum over the Real values read (under a microsecond): NaN and infinities propagate
        through it; a sum that overflows from finite values is told apart by the exact check.
        """
        for buffer in self.outputs.values():
            self.slave.get_values(buffer)
        reals = self.real_outputs
        if reals is not None and not math.isfinite(sum(reals.view.tolist())):
            for name, value in zip(reals.names, reals.view.tolist(), strict=True):
                if not math.isfinite(value):
                    raise NonFiniteValueError(self.name, name, value)


class System:
    """The components of a :class:`SystemStructure`, loaded, instantiated and connected."""

    def __init__(
        self,
        structure: SystemStructure,
        fmu_overrides: dict[str, Path] | None = None,
        start_values: dict[str, str] | None = None,
        record: Sequence[str] | None = None,
        echo_log: bool = False,
        dcp_overrides: dict[str, Path] | None = None,
        realtime: bool = False,
        link_options: LinkOptions | None = None,
        dcp_route: str = DCP_ROUTES[0],
        leave_out: Sequence[str] = (),
        max_late_steps: int = MAX_LATE_STEPS,
    ) -> None:
        self.structure = structure
        self.file = str(structure.file)
        self.warnings: list[str] = []
        self.members: dict[str, Member] = {}
        self.realtime = realtime
        self.link_options = link_options
        self.max_late_steps = max_late_steps
        if dcp_route not in DCP_ROUTES:
            raise MasterError(
                f"unknown DCP route {dcp_route!r}; choose one of {', '.join(DCP_ROUTES)}", file=self.file
            )
        fmu_overrides = dict(fmu_overrides or {})
        dcp_overrides = dict(dcp_overrides or {})
        for name in [*fmu_overrides, *dcp_overrides]:
            structure.component(name)  # raises naming the file if unknown
        for name in fmu_overrides.keys() & dcp_overrides.keys():
            raise MasterError("given both --fmu and --dcp", file=self.file, component=name)
        try:
            for index, description in enumerate(structure.components):
                dcp = dcp_overrides.get(description.name)
                slave = (
                    self._load_dcp(description.name, Path(dcp), index)
                    if dcp is not None
                    else self._load(description, fmu_overrides.get(description.name), echo_log, index)
                )
                self.members[description.name] = Member(description.name, slave)
            for member in self.members.values():
                member.slave.instantiate()
            self._apply_start_values(start_values or {})
            self.columns = self._plan(record, leave_out)
            if dcp_route == "slave":
                self._route_slave_to_slave()
        except BaseException:
            self.free()
            raise

    # ------------------------------------------------------------------------------------------------------
    def members_on_own_clocks(self) -> list[Member]:
        """The members that step on clocks of their own (soft real-time DCP slaves), which a paced run
        starts before its own."""
        return [m for m in self.members.values() if m.slave.runs_on_own_clock]

    def _load_dcp(self, component: str, path: Path, index: int) -> Slave:
        """The DCP slave that the slave description file ``path`` (given with --dcp) describes."""
        if not path.is_file():
            raise MasterError(
                "the DCP slave description given with --dcp does not exist",
                file=str(path),
                component=component,
            )
        data = _read_file(path, component)
        if not is_slave_description(data):
            raise MasterError(
                "not a DCP slave description (its root element must be dcpSlaveDescription)",
                file=str(path),
                component=component,
            )
        return load_dcp_slave(
            component, data, str(path), index, self.realtime, self.link_options, self.max_late_steps
        )

    def _load(
        self, description: ComponentDescription, override: Path | None, echo_log: bool, index: int
    ) -> Slave:
        """The component's slave, of the kind its file is: a DCP slave description or an FMU."""
        if override is not None:
            override = Path(override)
            if not override.is_file():
                raise MasterError(
                    "the replacement FMU given with --fmu does not exist",
                    file=str(override),
                    component=description.name,
                )
            label, data = str(override), _read_file(override, description.name)
        elif description.fmu_path is not None:
            label, data = str(description.fmu_path), _read_file(description.fmu_path, description.name)
        else:
            label, data = f"{self.file}!{description.fmu_source}", description.fmu_bytes_loader()
        if is_slave_description(data):  # a component whose source is a DCP slave description
            return load_dcp_slave(
                description.name, data, label, index, self.realtime, self.link_options, self.max_late_steps
            )
        unpacked = unpack_fmu(data, label, description.name)
        return load_slave(description.name, unpacked, label, echo_log=echo_log)

    def _apply_start_values(self, overrides: dict[str, str]) -> None:
        values: dict[tuple[str, str], tuple[object, str]] = {}
        for description in self.structure.components:
            for parameter in description.parameters.values():
                slave = self.members[description.name].slave
                variable = slave.variable(parameter.variable, parameter.origin)
                slave.refuse_unsupported_type(variable, f"a start value from {parameter.origin}")
                if variable.type_name != parameter.type_name:
                    raise MasterError(
                        f"the SSV gives a {parameter.type_name} value for a {variable.type_name} variable",
                        file=parameter.origin,
                        component=description.name,
                        variable=parameter.variable,
                    )
                values[(description.name, parameter.variable)] = (parameter.value, parameter.origin)
        for key, text in overrides.items():
            component, _, name = key.partition(".")
            if not name:
                raise MasterError(f"--set {key}={text}: expected COMPONENT.VARIABLE=VALUE", file=self.file)
            self.structure.component(component)
            variable = self.members[component].slave.variable(name, "--set")
            self.members[component].slave.refuse_unsupported_type(variable, "--set")
            try:
                value = parse_value(text, variable.type_name)
            except ValueError as error:
                raise MasterError(
                    f"--set: {error} (the variable is {variable.type_name})",
                    file=self.file,
                    component=component,
                    variable=name,
                ) from error
            values[(component, name)] = (value, "--set")
        self.given_start_values = set(values)
        for (component, name), (value, origin) in values.items():
            slave = self.members[component].slave
            variable = slave.variables[name]
            if not variable.settable:
                raise MasterError(
                    f"cannot be set: it is a {variable.variability} {variable.causality}",
                    file=origin,
                    component=component,
                    variable=name,
                )
            set_start_value(slave, name, value)  # refuse_unsupported_type refused FMI 3.0 Enumerations

    def _plan(self, record: Sequence[str] | None, leave_out: Sequence[str]) -> list[Column]:
        """Check every connection, choose the recorded columns, and make each member's exchange buffers and
        the transfers between them; return the columns."""
        connected_inputs: dict[tuple[str, str], str] = {}
        fetch: dict[str, dict[str, list[str]]] = {m: {t: [] for t in FMI_TYPES} for m in self.members}
        feed: dict[str, dict[str, list[str]]] = {m: {t: [] for t in FMI_TYPES} for m in self.members}
        checked = []
        for connection in self.structure.connections:
            source, target = self._check_connection(connection)
            key = (connection.end_component, connection.end_variable)
            if key in connected_inputs:
                raise MasterError(
                    f"input fed by two connections ({connected_inputs[key]} and {connection.describe()})",
                    file=self.file,
                    component=key[0],
                    variable=key[1],
                )
            connected_inputs[key] = connection.describe()
            _append_once(fetch[connection.start_component][source.type_name], connection.start_variable)
            feed[connection.end_component][target.type_name].append(connection.end_variable)
            checked.append((connection, source.type_name))
        self._warn_of_unconnected_inputs(connected_inputs)
        columns = self._columns(record, leave_out)
        for column in columns:
            _append_once(fetch[column.component][column.type_name], column.variable)
        for member in self.members.values():
            member.outputs = {
                t: member.slave.buffer(fetch[member.name][t], t) for t in FMI_TYPES if fetch[member.name][t]
            }
            member.inputs = {
                t: member.slave.buffer(feed[member.name][t], t) for t in FMI_TYPES if feed[member.name][t]
            }
            member.real_outputs = member.outputs.get("Real")
        self._plan_transfers(checked, fetch, feed)
        return columns

    def _route_slave_to_slave(self) -> None:
        """Offer each pair of components the connections between them that carry values unchanged (no
        linear transformation), in the SSD's order, to go straight from one to the other."""
        pairs: dict[tuple[str, str], list[tuple[str, str]]] = {}
        for connection in self.structure.connections:
            start, end = connection.start_component, connection.end_component
            if start != end and (connection.factor, connection.offset) == (1.0, 0.0):
                pairs.setdefault((start, end), []).append(
                    (connection.start_variable, connection.end_variable)
                )
        for (start, end), connections in pairs.items():
            self.members[start].slave.route_to(self.members[end].slave, connections)

    def _check_connection(self, connection: Connection) -> tuple[VariableInfo, VariableInfo]:
        """The source output and target input of ``connection``, if their causalities and types fit."""
        ends = []
        for component, name, role in (
            (connection.start_component, connection.start_variable, "output"),
            (connection.end_component, connection.end_variable, "input"),
        ):
            if component not in self.members:
                raise MasterError(
                    f"connection {connection.describe()}: no component named {component!r}",
                    file=self.file,
                    component=component,
                    variable=name,
                )
            slave = self.members[component].slave
            variable = slave.variable(name, self.file)
            slave.refuse_unsupported_type(variable, f"connection {connection.describe()}")
            if variable.causality != role:
                raise MasterError(
                    f"connection {connection.describe()}: the {'start' if role == 'output' else 'end'}"
                    f" must be an {role}, but it is a {variable.causality}",
                    file=self.file,
                    component=component,
                    variable=name,
                )
            if variable.type_name not in FMI_TYPES:
                raise MasterError(
                    f"connection {connection.describe()}: {variable.type_name} variables cannot be connected",
                    file=self.file,
                    component=component,
                    variable=name,
                )
            ends.append(variable)
        source, target = ends
        if source.type_name != target.type_name:
            raise MasterError(
                f"connection {connection.describe()}: type mismatch, {source.type_name} output "
                f"to {target.type_name} input",
                file=self.file,
                component=connection.end_component,
                variable=connection.end_variable,
            )
        if (connection.factor, connection.offset) != (1.0, 0.0) and source.type_name != "Real":
            raise MasterError(
                f"connection {connection.describe()}: a LinearTransformation needs Real variables",
                file=self.file,
                component=connection.end_component,
                variable=connection.end_variable,
            )
        return source, target

    def _warn_of_unconnected_inputs(self, connected_inputs: Mapping[tuple[str, str], str]) -> None:
        """A warning for each input that nothing feeds and that has no start value given on purpose."""
        for member in self.members.values():
            for variable in member.slave.variables.values():
                key = (member.name, variable.name)
                if (
                    variable.causality == "input"
                    and key not in connected_inputs
                    and key not in self.given_start_values
                ):
                    self.warnings.append(
                        f"{self.file}: {member.name}.{variable.name}: input is not connected; "
                        f"it keeps its start value {variable.start}"
                    )

    def _plan_transfers(
        self,
        checked: list[tuple[Connection, str]],
        fetch: Mapping[str, Mapping[str, list[str]]],
        feed: Mapping[str, Mapping[str, list[str]]],
    ) -> None:
        """One transfer per (source, target, type) of the connections, from buffer indices to indices."""
        groups: dict[tuple[str, str, str], list] = {}
        for connection, type_name in checked:
            groups.setdefault((connection.start_component, connection.end_component, type_name), []).append(
                connection
            )
        for (start, end, type_name), group in groups.items():
            source = self.members[start].outputs[type_name]
            target = self.members[end].inputs[type_name]
            source_names = fetch[start][type_name]
            target_names = feed[end][type_name]
            factors = np.array([c.factor for c in group])
            offsets = np.array([c.offset for c in group])
            identity = bool(np.all(factors == 1.0) and np.all(offsets == 0.0))
            self.members[end].transfers_in.append(
                Transfer(
                    source,
                    np.array([source_names.index(c.start_variable) for c in group]),
                    target,
                    np.array([target_names.index(c.end_variable) for c in group]),
                    None if identity else factors,
                    None if identity else offsets,
                )
            )

    def _columns(self, record: Sequence[str] | None, leave_out: Sequence[str]) -> list[Column]:
        """The recorded columns: every output by default; else each ``component.variable`` of ``record`` in
        its order, where a name with shell wildcards (``*``, ``?``, ``[...]``: ``hydraulics.pressure_*``)
        stands for every Real, Integer or Boolean variable it matches, in the FMUs' order; then without the
        columns ``leave_out`` names, by name or pattern alike (:meth:`_without`)."""
        if record is None:
            columns = [
                Column(m.name, v.name, v.type_name)
                for m in self.members.values()
                for v in m.slave.variables.values()
                if v.causality == "output" and v.type_name in FMI_TYPES
            ]
        else:
            columns = self._recorded_columns(record)
        columns = self._without(columns, leave_out)
        for column in columns:
            if "\n" in column.label or "\r" in column.label:
                raise MasterError(
                    "a name with a line break cannot head a results.csv column; leave it out with --record "
                    "or --leave-out",
                    file=self.file,
                    component=column.component,
                    variable=column.variable,
                )
        return columns

    def _without(self, columns: list[Column], leave_out: Sequence[str]) -> list[Column]:
        """``columns`` but those a name of ``leave_out`` names: the column of that ``component.variable``,
        else (a name with shell wildcards) every column the pattern matches, as ``--record`` reads a name. A
        name that matches none of ``columns`` is refused (:class:`UnmatchedLeaveOutError`): misspelt, it
        would leave its column in silently."""
        labels = [column.label for column in columns]
        left_out: set[str] = set()
        for name in leave_out:
            matched = labels_named(name, labels)
            if not matched:
                raise UnmatchedLeaveOutError(name, self.file)
            left_out.update(matched)
        return [column for column in columns if column.label not in left_out]

    def _recorded_columns(self, record: Sequence[str]) -> list[Column]:
        """The columns ``--record`` names, in its order (see :meth:`_columns`)."""
        columns = []
        for item in record:
            component, _, name = item.partition(".")
            if not name:
                raise MasterError(f"--record {item}: expected COMPONENT.VARIABLE", file=self.file)
            member = self.members.get(component)
            exact = member is not None and name in member.slave.variables
            if not exact and any(character in item for character in "*?["):
                matched = [
                    Column(m.name, v.name, v.type_name)
                    for m in self.members.values()
                    for v in m.slave.variables.values()
                    if v.type_name in FMI_TYPES and fnmatch.fnmatchcase(f"{m.name}.{v.name}", item)
                ]
                if not matched:
                    raise MasterError(
                        f"--record {item}: the pattern matches no Real, Integer or Boolean variable",
                        file=self.file,
                    )
            else:
                self.structure.component(component)
                variable = self.members[component].slave.variable(name, "--record")
                if variable.type_name not in FMI_TYPES:
                    raise MasterError(
                        f"{variable.type_name} variables cannot be recorded",
                        file="--record",
                        component=component,
                        variable=name,
                    )
                matched = [Column(component, name, variable.type_name)]
            for column in matched:
                if column not in columns:  # a variable named twice is recorded once
                    columns.append(column)
        return columns

    # ------------------------------------------------------------------------------------------------------
    def feedthrough_loops(self) -> list[list[tuple[str, str]]]:
        """The algebraic loops: cycles of connections and declared direct feedthrough.

        A node is ``(component, variable)``; the edges are the connections (output to input) and, inside a
        component, input to output where the FMU's ModelStructure lists the input among the output's
        ``dependencies``. An output without a ``dependencies`` attribute declares nothing and adds no edge
        (FMI 2.0 would read it as "depends on every input", but pythonfmu 0.7 omits the attribute on every
        output, whether or not it depends on an input). Returns one cycle per strongly connected group, as
        the nodes in order from an input, each cycle closed by the connection from its last node to its
        first.
        """
        edges: dict[tuple[str, str], list[tuple[str, str]]] = {}
        connected = set()
        for connection in self.structure.connections:
            start = (connection.start_component, connection.start_variable)
            end = (connection.end_component, connection.end_variable)
            edges.setdefault(start, []).append(end)
            edges.setdefault(end, [])
            connected.update((start, end))
        for member in self.members.values():
            for output, inputs in member.slave.direct_feedthrough.items():
                for name in inputs:
                    if (member.name, name) in connected and (member.name, output) in connected:
                        edges[(member.name, name)].append((member.name, output))
        loops = []
        for group in _strongly_connected(edges):
            if len(group) > 1:
                start = next(
                    node
                    for node in group
                    if self.members[node[0]].slave.variables[node[1]].causality == "input"
                )
                loops.append(_shortest_cycle(edges, start, set(group)))
        return loops

    # ------------------------------------------------------------------------------------------------------
    def free(self) -> list[str]:
        """Terminate and free every instance (safe to call more than once); a warning for each that failed
        to (each is freed all the same, and the others after it)."""
        problems = []
        for member in self.members.values():
            for doing, call in (("terminating", member.slave.terminate), ("freeing", member.slave.free)):
                try:
                    call()
                except (FmuCallError, MasterError) as error:
                    problems.append(f"{member.slave.source_label}: {member.name}: {doing} it failed: {error}")
        return problems


def _strongly_connected(edges: dict[tuple[str, str], list[tuple[str, str]]]) -> list[list[tuple[str, str]]]:
    """Tarjan's strongly connected components, iteratively, nodes in insertion order within each group."""
    index: dict[tuple[str, str], int] = {}
    lowest: dict[tuple[str, str], int] = {}
    stack: list[tuple[str, str]] = []
    on_stack: set[tuple[str, str]] = set()
    groups = []
    for root in edges:
        if root in index:
            continue
        work = [(root, iter(edges[root]))]
        index[root] = lowest[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, successors = work[-1]
            advanced = False
            for successor in successors:
                if successor not in index:
                    index[successor] = lowest[successor] = len(index)
                    stack.append(successor)
                    on_stack.add(successor)
                    work.append((successor, iter(edges[successor])))
                    advanced = True
                    break
                if successor in on_stack:
                    lowest[node] = min(lowest[node], index[successor])
            if advanced:
                continue
            work.pop()
            if work:
                lowest[work[-1][0]] = min(lowest[work[-1][0]], lowest[node])
            if lowest[node] == index[node]:
                group = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    group.append(member)
                    if member == node:
                        break
                groups.append(sorted(group, key=index.__getitem__))
    return groups


def _shortest_cycle(
    edges: dict[tuple[str, str], list[tuple[str, str]]], start: tuple[str, str], within: set[tuple[str, str]]
) -> list[tuple[str, str]]:
    """The shortest path from ``start`` back to itself through ``within`` (breadth first), without the end."""
    previous: dict[tuple[str, str], tuple[str, str]] = {}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for successor in edges[node]:
                if successor == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(previous[path[-1]])
                    return path[::-1]
                if successor in within and successor not in previous:
                    previous[successor] = node
                    following.append(successor)
        frontier = following
    raise AssertionError(f"{start} is in a strongly connected group but on no cycle")  # pragma: no cover


def _read_file(path: Path, component: str) -> bytes:
    try:
        return path.read_bytes()
    except OSError as error:
        raise MasterError(f"the FMU cannot be read ({error})", file=str(path), component=component) from error


def _append_once(names: list[str], name: str) -> None:
    if name not in names:
        names.append(name)

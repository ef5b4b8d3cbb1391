"""A DCP slave as a component of the master's system: the master's side of DCP 1.0 over UDP/IPv4.

:class:`DcpSlave` implements :class:`master.slave_interface.Slave`, the interface :mod:`master.system` and
:mod:`master.algorithm` use (variables, exchange buffers, initialisation, steps, terminate, free), so a DCP
slave is wired, set, recorded and stepped like an FMU. Behind it, the master takes the slave through DCP's
state machine, waiting for each acknowledgement and state notification:

======================  ===========================================================================
FMU call                DCP
======================  ===========================================================================
instantiate             STC_register (NRT, or SRT with ``realtime``): ALIVE -> CONFIGURATION; heartbeats
                        (INF_state) from here to STC_deregister, to a slave that monitors them
start values            CFG_parameter for each parameter set (SSD bindings, a scenario, ``--set``)
enter initialisation    CFG_time_res (:meth:`DcpSlave.use_step_size` picked it and the steps), CFG_logging
                        (:mod:`master.dcp.log`), CFG_scope, CFG_output and CFG_steps (one data id for the
                        slave's outputs), CFG_input (one data id for its inputs),
                        CFG_target_network_information (outputs to the master's socket),
                        CFG_source_network_information (inputs at the slave's port); for a peer DCP
                        slave (:meth:`DcpSlave.route_to`) the data ids slave to slave; STC_prepare ->
                        PREPARED; STC_configure -> CONFIGURED
outputs while           DAT_input_output of the inputs; STC_initialize -> INITIALIZED; STC_send_outputs:
initialising            the slave sends its outputs and is CONFIGURED again
exit initialisation     the inputs; STC_run -> SYNCHRONIZED (and the outputs after initialisation, where the
                        slave description announces them); in NRT STC_run again -> RUNNING
step (NRT)              the inputs; STC_do_step -> COMPUTED; when the outputs are read, STC_send_outputs
                        -> the outputs; RUNNING
step (SRT)              the inputs; the newest outputs that arrived (the slave steps on its own clock,
                        started by STC_run at a whole second of the wall clock, :meth:`start_clock`)
terminate               STC_stop -> STOPPED
free                    STC_deregister -> ALIVE
======================  ===========================================================================

Every datagram received is decoded and checked (:func:`master.dcp.protocol.decode`) before it is used; the
socket is connected to the slave's control address, so the operating system drops datagrams of anyone
else. A slave that does not answer within the timeouts of :class:`LinkOptions`, answers with RSP_nack,
reports an error state or (SRT) sends no outputs for too many steps in a row ends the run with a
:class:`DcpLinkError` naming the slave, its address and what happened; the master keeps the results up to
there, as for a failing FMU.
"""

from __future__ import annotations

import collections
import ctypes
import ipaddress
import select
import socket
import struct
import sys
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from master.dcp.description import DcpVariable, SlaveDescription, read_slave_description
from master.dcp.heartbeat import HEARTBEATS_PER_INTERVAL, Heartbeat
from master.dcp.link_statistics import LinkStatistics
from master.dcp.log import (
    REQUESTED_LEVEL,
    LogDataError,
    LogEntry,
    entries_of_log_ack,
    entries_of_notification,
)
from master.dcp.protocol import (
    MAJOR_VERSION,
    MINOR_VERSION,
    STATE_CHANGES,
    WIDENING_SOURCES,
    DataType,
    ErrorCode,
    LogMode,
    OpMode,
    Pdu,
    PduError,
    PduType,
    Scope,
    State,
    TransportProtocol,
    decode,
    encode,
    encode_value,
    ip_field,
    payload_struct,
)
from master.errors import MasterError
from master.slave import ExchangeBuffer, FmuCallError, VariableInfo, find_variable
from master.system_structure import parse_value

if TYPE_CHECKING:
    from master.slave_interface import Slave

_C_TYPES = {"Real": ctypes.c_double, "Integer": ctypes.c_int32, "Boolean": ctypes.c_int}
# Linux's SO_TIMESTAMPNS (SOL_SOCKET; the kernel stamps each datagram's arrival in CLOCK_REALTIME), which
# Python's socket module does not name; the message of the stamp is a struct timespec
_SO_TIMESTAMPNS = 35
_TIMESTAMP = struct.Struct("@qq")
_TIMESTAMP_SPACE = socket.CMSG_SPACE(_TIMESTAMP.size)


def _ask_for_timestamps(udp: socket.socket) -> bool:
    """Whether the kernel stamps the arrival of each datagram on ``udp`` (Linux); else the master takes the
    time it reads a datagram as its arrival, which hides how long it waited in the socket."""
    try:
        udp.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
    except OSError:
        return False
    return True


def _arrival(ancillary: list[tuple[int, int, bytes]]) -> float:
    """The arrival [s, on time.perf_counter] of a datagram received with its kernel timestamp."""
    now_perf, now_real = time.perf_counter(), time.time()
    for level, kind, data in ancillary:
        if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(data) >= _TIMESTAMP.size:
            seconds, nanoseconds = _TIMESTAMP.unpack_from(data)
            return now_perf - max(0.0, now_real - (seconds + 1e-9 * nanoseconds))
    return now_perf


_ERROR_STATES = (State.ERROR_HANDLING, State.ERROR_RESOLVED)
WIDER_THAN_INT32 = (DataType.int64, DataType.uint32, DataType.uint64)
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
MAX_LOG_ENTRIES = 1000  # the newest log entries of a slave kept for summary.json
MAX_SLAVE_ID = 255  # DCP ids are uint8 (0 is the master's)
# the data ids of a system (uint16): 1..510 each slave's own outputs and inputs (load_dcp_slave), then
# each slave's inputs that a peer feeds in the run, given by the master in initialisation, then one for
# each pair of slaves wired slave to slave
_FIRST_INITIAL_INPUTS_ID = 2 * MAX_SLAVE_ID
_FIRST_ROUTE_ID = _FIRST_INITIAL_INPUTS_ID + MAX_SLAVE_ID + 1
MAX_DATA_ID = 65535


def _initial_inputs_data_id(slave_id: int) -> int:
    """The data id of a slave's peer-fed inputs, which the master sends in initialisation only."""
    return _FIRST_INITIAL_INPUTS_ID + slave_id


def _route_data_id(source_id: int, target_id: int) -> int | None:
    """The data id of the outputs slave ``source_id`` sends straight to slave ``target_id``; None where the
    pair's id would not fit DCP's uint16 (slave ids 255 and beyond 254)."""
    data_id = _FIRST_ROUTE_ID + (source_id - 1) * MAX_SLAVE_ID + (target_id - 1)
    return data_id if data_id <= MAX_DATA_ID else None


@dataclass(frozen=True)
class PeerRoute:
    """Outputs of one DCP slave sent straight to inputs of another (one data id, position by position)."""

    data_id: int
    outputs: list[str]  # the sender's, in position order
    inputs: list[str]  # the receiver's, at the same positions
    sender: str  # the components' names
    receiver: str
    source_types: list[DataType]  # the outputs' DCP types, as they travel

    def as_dict(self) -> dict[str, Any]:
        return {
            "to": self.receiver,
            "data_id": self.data_id,
            "connections": [
                f"{self.sender}.{output} -> {self.receiver}.{input_name}"
                for output, input_name in zip(self.outputs, self.inputs, strict=True)
            ],
        }


MAX_LATE_STEPS = 10
"""The SRT steps in a row without new outputs from a DCP slave that a run tolerates by default (each keeps
the last values), while the newest output is also older than that many steps' time: steps that the master
runs back to back after an overrun of its own come faster than the slave's clock and do not count against
the slave. 10: 10 ms at the 1 ms step, where a control loop of this crane still holds (the run's option
``dcp_max_late_steps``, ``--dcp-max-late-steps``, sets another)."""


@dataclass(frozen=True)
class LinkOptions:
    """How long the master waits for a DCP slave.

    ``response_timeout_s``: for each acknowledgement and state notification of a step or of stopping;
    ``setup_timeout_s``: for those of register, configuration, initialisation and the first step (in SRT:
    for the first outputs after the slave's clock started), in which a slave may load and compile its
    model. (How many late SRT steps a run tolerates is a run option, :data:`MAX_LATE_STEPS`.)"""

    response_timeout_s: float = 5.0
    setup_timeout_s: float = 120.0


class DcpLinkError(FmuCallError):
    """The DCP slave failed, did not answer in time, or refused a request: ends the run as failed."""

    def __init__(self, component: str, message: str) -> None:
        Exception.__init__(self, message)
        self.component = component
        self.function = "DCP"
        self.status = 3
        self.messages = [message]


class DcpRefusal(DcpLinkError):
    """The DCP slave answered a request with RSP_nack."""


def load_dcp_slave(
    component: str,
    data: bytes,
    label: str,
    index: int,
    realtime: bool,
    options: LinkOptions | None = None,
    max_late_steps: int = MAX_LATE_STEPS,
) -> DcpSlave:
    """The DCP slave that the slave description ``data`` (read from ``label``) describes, as the component
    at ``index`` of its system: its DCP id is ``index + 1`` (1..255), its outputs' and inputs' data ids
    ``2 index + 1`` and ``2 index + 2``, unique in the system. ``max_late_steps``: the late SRT steps in a
    row it tolerates (:data:`MAX_LATE_STEPS`)."""
    description = read_slave_description(data, label)
    if index >= MAX_SLAVE_ID:
        raise MasterError(
            "a system of DCP slaves has at most 255 components", file=label, component=component
        )
    return DcpSlave(
        component, description, index + 1, (2 * index + 1, 2 * index + 2), realtime, options, max_late_steps
    )


def _ipv4_address(host: str, element: str, description: SlaveDescription, component: str) -> str:
    """The IPv4 address of ``host`` (an address, or a DNS name resolved now, before the run), as the
    ``element`` of the description's UDP_IPv4 transport gives it; a MasterError naming the file, the
    component and the host if it names no IPv4 address."""
    try:
        return str(ipaddress.IPv4Address(host))
    except ipaddress.AddressValueError:
        pass
    try:
        found = socket.getaddrinfo(host, None, socket.AF_INET, socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError) as error:
        raise MasterError(
            f"the host {host!r} of UDP_IPv4/{element} does not resolve to an IPv4 address ({error})",
            file=description.file,
            component=component,
        ) from None
    return found[0][4][0]


def _common_divisor_allowed(ticks: int, outputs: list[DcpVariable]) -> int | None:
    """The largest divisor of ``ticks`` that the steps of every one of ``outputs`` allow (so that the
    outputs are sent at the end of each master step, if not more often); None if there is none."""
    for divisor in range(ticks, 0, -1):
        if ticks % divisor == 0 and all(output.steps.allows(divisor) for output in outputs):
            return divisor
    return None


def _start_values(description: SlaveDescription) -> dict[str, Any]:
    """The start values of the description's numeric and Boolean variables, by name, as values (those whose
    text does not parse are left out)."""
    values: dict[str, Any] = {}
    for variable in description.variables.values():
        if variable.start is not None and variable.type_name in ("Real", "Integer", "Boolean"):
            try:
                values[variable.name] = parse_value(variable.start, variable.type_name)
            except ValueError:
                pass
    return values


class DcpSlave:
    """A DCP slave, described by its slave description file, as a component of the system (a
    :class:`master.slave_interface.Slave`)."""

    fmi_version: ClassVar[str] = "DCP 1.0"
    can_serialize_state = False
    can_handle_variable_step = False

    def __init__(
        self,
        component: str,
        description: SlaveDescription,
        slave_id: int,
        data_ids: tuple[int, int],
        realtime: bool,
        options: LinkOptions | None = None,
        max_late_steps: int = MAX_LATE_STEPS,
    ) -> None:
        self.component = component
        self.description = description
        self.source_label = description.file
        self.slave_id = slave_id
        self.output_data_id, self.input_data_id = data_ids
        self.options = options or LinkOptions()
        self.max_late_steps = max_late_steps
        self.op_mode = OpMode.SRT if realtime else OpMode.NRT
        self.address = (
            _ipv4_address(description.control_host, "Control", description, component),
            description.control_port,
        )
        # where the inputs go: the DAT_input_output host, or the control host where it names none
        self._data_host = (
            self.address[0]
            if description.data_host is None
            else _ipv4_address(description.data_host, "DAT_input_output", description, component)
        )
        self.where = (
            f"DCP slave {description.name!r} at {description.control_host}:{description.control_port}"
        )
        self.direct_feedthrough: dict[str, list[str]] = {}
        self.variables: dict[str, VariableInfo] = {
            v.name: VariableInfo(v.name, v.value_reference, v.type_name, v.causality, v.variability, v.start)
            for v in description.variables.values()
        }
        self._refuse_the_mode()
        self._socket: socket.socket | None = None
        self._sequence = 0
        self._sending = threading.Lock()  # the next control sequence number and its send
        self._heartbeat: Heartbeat | None = None
        self.state: State | None = None
        self._buffers: list[ExchangeBuffer] = []
        self._values = _start_values(description)  # the last known value of each variable, by name
        self._inputs: list[str] = []  # the input data id's variables in position order
        self._outputs: list[str] = []
        self._input_struct: struct.Struct | None = None
        self._input_address = self.address
        self._time_resolution = (1, 1000)
        self._output_struct: struct.Struct | None = None
        self._wide_outputs: list[int] = []  # the positions of outputs whose values may not fit an int32
        self._input_sequence = 0
        # slave to slave (route_to): the outputs this slave sends to peers, the inputs peers send it, and
        # those inputs in the order the master sends them in initialisation (their own data id)
        self._routes_out: list[tuple[PeerRoute, tuple[str, int]]] = []  # and the peer's data address
        self._routes_in: list[PeerRoute] = []
        self._initial_inputs: list[str] = []
        self._initial_struct: struct.Struct | None = None
        self._initial_sequence = 0
        self.data_pdus_sent: collections.Counter[int] = collections.Counter()  # by data id
        self.data_pdus_received: collections.Counter[int] = collections.Counter()
        self._outputs_due = False  # NRT: the slave computed a step whose outputs the master has not asked for
        self._fresh_outputs = False
        self._newest_output_at = 0.0
        self._kernel_timestamps = False
        self._arrived_at = 0.0
        self._round_due = True
        self._steps = 1  # ticks of the time resolution in one master step
        self._output_steps = 1  # ticks between two sendings of the outputs (CFG_steps)
        self._steps_done = 0
        self.link = LinkStatistics()
        self.log_entries: collections.deque[LogEntry] = collections.deque(maxlen=MAX_LOG_ENTRIES)
        self.notes: list[str] = []  # what the master let pass (a refused CFG_logging), for summary.json
        self._phase = "loaded"
        self._leaving = False  # set by free(): deregistering

    # ---------------------------------------------------------------------------------------------------
    def _refuse_the_mode(self) -> None:
        wanted = "SRT (soft real-time)" if self.op_mode is OpMode.SRT else "NRT (non-real-time)"
        if self.op_mode not in self.description.op_modes:
            offered = ", ".join(mode.name for mode in sorted(self.description.op_modes))
            why = (
                "--realtime runs DCP slaves in SRT"
                if self.op_mode is OpMode.SRT
                else ("without --realtime the master steps DCP slaves in NRT, one STC_do_step per step")
            )
            raise MasterError(
                f"the slave offers {offered} only, and the run needs {wanted}: {why}",
                file=self.source_label,
                component=self.component,
            )
        if (self.description.major_version, self.description.minor_version) != (MAJOR_VERSION, MINOR_VERSION):
            raise MasterError(
                f"DCP {self.description.major_version}.{self.description.minor_version} is not supported "
                "(the master speaks DCP 1.0)",
                file=self.source_label,
                component=self.component,
            )

    def variable(self, name: str, file: str | None = None) -> VariableInfo:
        return find_variable(self, name, "slave description", file)

    def refuse_unsupported_type(self, variable: VariableInfo, use: str) -> None:
        """A MasterError for a variable the master neither exchanges nor sets: an array (Dimensions), or
        DCP binary."""
        if self.description.variables[variable.name].dimensions:
            problem = (
                f"DCP array variables ({variable.type_name}, declared with Dimensions) are not supported: "
                "the master exchanges scalars"
            )
        elif variable.type_name not in ("Real", "Integer", "Boolean", "String"):
            problem = (
                f"DCP {variable.type_name} variables are not supported (the master exchanges every numeric "
                "scalar type, uint8 as Boolean, and sets string parameters)"
            )
        else:
            return
        raise MasterError(
            f"{use}: {problem}", file=self.source_label, component=self.component, variable=variable.name
        )

    def buffer(self, names: list[str], type_name: str) -> ExchangeBuffer:
        buffer = ExchangeBuffer(
            type_name, names, [self.variables[n].value_reference for n in names], _C_TYPES[type_name]
        )
        buffer.skips_unchanged = False
        self._buffers.append(buffer)
        return buffer

    def route_to(self, peer: Slave, pairs: list[tuple[str, str]]) -> bool:
        """Send the outputs of ``pairs`` (this slave's output, the peer's input) straight to ``peer``, another
        DCP slave, in the run: one data id of their own, targeted at the peer's data port, which the peer
        holds for its next step (scope Run_NonRealTime); the master still receives the outputs on its own
        data id and sends the peer those inputs in initialisation. False (the master relays them) where the
        peer is no DCP slave or takes none of the outputs' DCP types as they are."""
        if not isinstance(peer, DcpSlave) or peer is self or self.op_mode is not peer.op_mode:
            return False
        data_id = _route_data_id(self.slave_id, peer.slave_id)
        outputs, inputs = [output for output, _ in pairs], [input_name for _, input_name in pairs]
        source_types = [self.description.variables[name].data_type for name in outputs]
        if data_id is None or not peer.takes_types(inputs, source_types):
            return False
        route = PeerRoute(data_id, outputs, inputs, self.component, peer.component, source_types)
        self._routes_out.append((route, peer.take_route(route)))
        return True

    def takes_types(self, inputs: list[str], source_types: list[DataType]) -> bool:
        """Whether each of ``inputs`` takes values of the DCP type at its position in ``source_types``."""
        return all(
            source in WIDENING_SOURCES[self.description.variables[name].data_type]
            for name, source in zip(inputs, source_types, strict=True)
        )

    def take_route(self, route: PeerRoute) -> tuple[str, int]:
        """Take the inputs of ``route`` from its sender from the run on (the master sends them in
        initialisation); the address (host, port) the sender sends them to."""
        self._routes_in.append(route)
        for name in route.inputs:
            if name not in self._initial_inputs:
                self._initial_inputs.append(name)
        return (self._data_host, self.description.input_port())

    # ---------------------------------------------------------------------------------------------------
    # the link
    def _fail(self, message: str) -> DcpLinkError:
        return DcpLinkError(self.component, f"{self.where}: {message}")

    def _send(self, datagram: bytes) -> None:
        try:
            self._socket.send(datagram)
        except OSError as error:
            raise self._fail(f"cannot send to it ({error})") from error

    def _receive(self, timeout: float, until_outputs: bool = False) -> Pdu | None:
        """The next valid PDU within ``timeout`` [s], or None; a DAT output is taken in on the way (and with
        ``until_outputs`` ends the wait, returning None)."""
        deadline = time.perf_counter() + timeout
        while True:
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                return None
            readable, _, _ = select.select([self._socket], [], [], remaining)
            if not readable:
                return None
            pdu = self._read_one()
            if pdu is not None or (until_outputs and self._fresh_outputs):
                return pdu

    def _read_one(self) -> Pdu | None:
        """One datagram from the socket, decoded; None if it was invalid or a DAT output (taken in)."""
        try:
            if self._kernel_timestamps:
                datagram, ancillary, _, _ = self._socket.recvmsg(65535, _TIMESTAMP_SPACE)
                self._arrived_at = _arrival(ancillary)
            else:
                datagram = self._socket.recv(65535)
                self._arrived_at = time.perf_counter()
        except ConnectionRefusedError as error:
            raise self._fail("nothing listens there any more (ICMP port unreachable)") from error
        except OSError as error:
            raise self._fail(f"cannot receive from it ({error})") from error
        try:
            pdu = decode(datagram)
        except PduError:
            self.link.invalid += 1
            return None
        if pdu.type is PduType.DAT_input_output:
            self._take_outputs(pdu)
            return None
        if pdu.type in (PduType.NTF_log, PduType.RSP_log_ack):
            self._take_log(pdu)
            return None
        if pdu.type is PduType.NTF_state_changed:
            if pdu.sender != self.slave_id:
                self.link.invalid += 1
                return None
            try:
                self.state = State(pdu.state)
            except ValueError:
                self.link.invalid += 1
                return None
        elif pdu.type not in (
            PduType.RSP_ack,
            PduType.RSP_nack,
            PduType.RSP_state_ack,
            PduType.RSP_error_ack,
        ):
            self.link.invalid += 1  # a PDU a slave does not send to its master
            return None
        return pdu

    def _take_outputs(self, pdu: Pdu) -> None:
        if pdu.data_id != self.output_data_id or self._output_struct is None:
            self.link.invalid += 1
            return
        if len(pdu.tail) != self._output_struct.size:
            self.link.invalid += 1
            return
        self.data_pdus_received[pdu.data_id] += 1
        if not self.link.outputs.accept(pdu.seq):
            return
        values = self._output_struct.unpack(pdu.tail)
        for index in self._wide_outputs:  # an int64, uint32 or uint64 output held in an int32
            if not INT32_MIN <= values[index] <= INT32_MAX:
                raise self._fail(
                    f"its output {self._outputs[index]} = {values[index]} does not fit the master's Integer "
                    "(int32)"
                )
        for name, value in zip(self._outputs, values, strict=True):
            self._values[name] = value
        self._fresh_outputs = True
        self._newest_output_at = self._arrived_at

    def _take_log(self, pdu: Pdu) -> None:
        """Keep and show the entries of an NTF_log or RSP_log_ack; count it invalid if they do not fit the
        templates of the slave description."""
        if pdu.sender != self.slave_id:
            self.link.invalid += 1
            return
        templates = self.description.log_templates
        try:
            if pdu.type is PduType.NTF_log:
                entries = [entries_of_notification(templates, pdu.time, pdu.template_id, pdu.tail)]
            else:
                entries = entries_of_log_ack(templates, pdu.tail)
        except LogDataError:
            self.link.invalid += 1
            return
        for entry in entries:
            print(
                f"{self.component} ({self.where}): [{entry.level}] {entry.text}", file=sys.stderr, flush=True
            )
        self.log_entries.extend(entries)

    def _request(self, kind: PduType, timeout: float, **fields: Any) -> None:
        """Send a control PDU with the next sequence number and wait for its RSP_ack."""
        self._raise_heartbeat_failure()
        if kind in STATE_CHANGES:
            fields.setdefault("state", int(self.state))
        try:
            sequence = self._send_request(kind, **fields)
        except OSError as error:
            raise self._fail(f"cannot send to it ({error})") from error
        deadline = time.perf_counter() + timeout
        while True:
            pdu = self._receive(deadline - time.perf_counter())
            if pdu is None:
                raise self._fail(f"no answer to {kind.name} within {timeout:g} s")
            if pdu.type is PduType.NTF_state_changed:
                self._check_error_state()
                continue
            if pdu.seq != sequence:
                continue  # an answer to an earlier request, duplicated or late
            if pdu.type is PduType.RSP_nack:
                try:
                    code = ErrorCode(pdu.error_code).name
                except ValueError:
                    code = f"0x{pdu.error_code:04x}"
                raise DcpRefusal(
                    self.component,
                    f"{self.where}: {kind.name} refused with RSP_nack {code}{self._nack_hint(kind, fields)}",
                )
            if pdu.type is PduType.RSP_ack:
                return

    def _send_request(self, kind: PduType, **fields: Any) -> int:
        """Send a control PDU with the next sequence number (which it returns); the heartbeat thread sends
        too, so taking the number and sending are one step: the slave sees the numbers in order."""
        with self._sending:
            sequence = self._sequence
            self._sequence = (self._sequence + 1) % 65536
            self._socket.send(encode(kind, seq=sequence, receiver=self.slave_id, **fields))
        return sequence

    def _start_heartbeats(self) -> None:
        """INF_state to a slave that monitors heartbeats, twice in each interval it allows, from now on."""
        interval = self.description.heartbeat_interval_s
        if interval is not None:
            self._heartbeat = Heartbeat(
                interval / HEARTBEATS_PER_INTERVAL,
                lambda: self._send_request(PduType.INF_state),
                self.component,
            )
            self._heartbeat.start()

    def _stop_heartbeats(self) -> None:
        if self._heartbeat is not None:
            self._heartbeat.stop()
            self._heartbeat = None

    def _raise_heartbeat_failure(self) -> None:
        if self._heartbeat is not None and self._heartbeat.failure is not None:
            raise self._fail(f"cannot send it heartbeats ({self._heartbeat.failure})")

    def _nack_hint(self, kind: PduType, fields: dict[str, Any]) -> str:
        if kind is PduType.CFG_parameter:
            name = next(
                (v.name for v in self.variables.values() if v.value_reference == fields["parameter_vr"]), "?"
            )
            return f" (parameter {name})"
        if kind is PduType.CFG_time_res:
            return f" (time resolution {fields['numerator']}/{fields['denominator']} s)"
        if kind in (PduType.CFG_steps, PduType.STC_do_step):
            return f" ({fields['steps']} steps of the time resolution)"
        return ""

    def _check_error_state(self) -> None:
        if self.state in _ERROR_STATES and not self._leaving:
            logged = [f"[{e.level}] {e.text}" for e in self.log_entries if e.level in ("FATAL", "ERROR")]
            why = f"its log: {'; '.join(logged[-3:])}" if logged else "its own log says why"
            raise self._fail(f"the slave reports {self.state.name}: it failed ({why})")

    def _wait_for_state(self, wanted: State, timeout: float, doing: str) -> None:
        deadline = time.perf_counter() + timeout
        while self.state is not wanted:
            self._check_error_state()
            pdu = self._receive(deadline - time.perf_counter())
            if pdu is None and time.perf_counter() >= deadline:
                state = "no state" if self.state is None else self.state.name
                raise self._fail(f"not {wanted.name} within {timeout:g} s of {doing} (it is {state})")
        self._check_error_state()

    def _transition(self, kind: PduType, wanted: State, timeout: float, **fields: Any) -> None:
        self._request(kind, timeout, **fields)
        self._wait_for_state(wanted, timeout, kind.name)

    # ---------------------------------------------------------------------------------------------------
    # the FMU interface
    def instantiate(self) -> None:
        """Open the master's socket toward the slave and register (ALIVE -> CONFIGURATION)."""
        try:
            self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._socket.connect(self.address)
            self._kernel_timestamps = _ask_for_timestamps(self._socket)
        except OSError as error:
            if self._socket is not None:
                self._socket.close()
                self._socket = None
            raise MasterError(
                f"cannot reach {self.where} ({error})", file=self.source_label, component=self.component
            ) from error
        self.state = State.ALIVE
        try:
            self._transition(
                PduType.STC_register,
                State.CONFIGURATION,
                self.options.setup_timeout_s,
                slave_uuid=self.description.uuid.bytes,
                op_mode=int(self.op_mode),
                major_version=MAJOR_VERSION,
                minor_version=MINOR_VERSION,
            )
        except DcpLinkError as error:
            raise MasterError(str(error), file=self.source_label, component=self.component) from error
        self._phase = "registered"
        self._start_heartbeats()

    def set_string(self, name: str, value: str) -> None:
        self._set_parameter(name, value)

    def _set_parameter(self, name: str, value: Any) -> None:
        variable = self.description.variables[name]
        try:
            tail = encode_value(variable.data_type, value)
        except (struct.error, OverflowError):
            raise MasterError(
                f"{value} does not fit the parameter's DCP type {variable.data_type.name}",
                file=self.source_label,
                component=self.component,
                variable=name,
            ) from None
        self._request(
            PduType.CFG_parameter,
            self.options.setup_timeout_s,
            tail=tail,
            parameter_vr=variable.value_reference,
            source_data_type=int(variable.data_type),
        )
        self._values[name] = value

    def set_values(self, buffer: ExchangeBuffer) -> None:
        if self._phase == "registered":  # a start value before initialisation
            for name, value in zip(buffer.names, buffer.view.tolist(), strict=True):
                self._refuse_out_of_range(name, value)
                if self.variables[name].causality == "input":
                    self._values[name] = value
                    if name not in self._inputs:
                        self._inputs.append(name)
                else:
                    try:
                        self._set_parameter(name, value)
                    except DcpLinkError as error:
                        raise MasterError(
                            str(error), file=self.source_label, component=self.component, variable=name
                        ) from error
            return
        for name, value in zip(buffer.names, buffer.view.tolist(), strict=True):
            self._values[name] = value
        self._round_due = True

    def _refuse_out_of_range(self, name: str, value: float) -> None:
        """A MasterError, before anything reaches the slave, for a start value outside the range its
        description declares (min, max): the slave would refuse it with no more than an error state."""
        variable = self.description.variables[name]
        low, high = variable.minimum, variable.maximum
        if (low is not None and value < low) or (high is not None and value > high):
            allowed = f"[{'-inf' if low is None else f'{low:g}'}, {'inf' if high is None else f'{high:g}'}]"
            raise MasterError(
                f"{value:g} is outside the range {allowed} the slave description declares",
                file=self.source_label,
                component=self.component,
                variable=name,
            )

    def get_values(self, buffer: ExchangeBuffer) -> None:
        if self._phase == "initialising" and self._round_due:
            self._initialisation_round()
        elif self._outputs_due:
            self._step_outputs()
        values = self._values
        target = buffer.values
        for index, name in enumerate(buffer.names):
            target[index] = values[name]

    def _send_inputs(self) -> None:
        """The inputs the master relays; in initialisation also those a peer sends in the run."""
        if self._input_struct is not None:
            self._input_sequence = self._send_data(
                self.input_data_id, self._input_struct, self._inputs, self._input_sequence
            )
        if self._initial_struct is not None and self._phase != "stepping":
            self._initial_sequence = self._send_data(
                _initial_inputs_data_id(self.slave_id),
                self._initial_struct,
                self._initial_inputs,
                self._initial_sequence,
            )

    def _send_data(self, data_id: int, layout: struct.Struct, names: list[str], sequence: int) -> int:
        """One DAT_input_output of ``names``' values to the slave's input port; the next sequence number."""
        values = [self._values[name] for name in names]
        try:
            payload = layout.pack(*values)
        except (struct.error, OverflowError) as error:
            raise self._fail(f"an input does not fit its DCP type: {self._misfit(names, values)}") from error
        datagram = encode(PduType.DAT_input_output, payload, seq=sequence, data_id=data_id)
        if self._input_address == self.address:
            self._send(datagram)
        else:
            try:
                self._socket.sendto(datagram, self._input_address)
            except OSError as error:
                raise self._fail(
                    f"cannot send its inputs to port {self._input_address[1]} ({error})"
                ) from error
        self.data_pdus_sent[data_id] += 1
        return (sequence + 1) % 65536

    def _misfit(self, names: list[str], values: list[Any]) -> str:
        """``name = value (type)`` of the first of ``values`` that its variable's DCP type cannot hold."""
        for name, value in zip(names, values, strict=True):
            data_type = self.description.variables[name].data_type
            try:
                encode_value(data_type, value)
            except (struct.error, OverflowError):
                return f"{name} = {value} ({data_type.name})"
        return "?"

    def enter_initialization_mode(self, start_time: float, stop_time: float | None) -> None:
        """Configure the slave's inputs, outputs, time resolution and network, then prepare and configure it
        (CONFIGURATION -> PREPARED -> CONFIGURED). The slave's time starts at 0 (DCP has no start time)."""
        try:
            self._configure(start_time)
        except DcpLinkError as error:
            raise MasterError(str(error), file=self.source_label, component=self.component) from error

    def _configure(self, start_time: float) -> None:
        if start_time != 0.0:
            raise MasterError(
                f"the run starts at t = {start_time!r} s, and a DCP slave's time starts at 0 (DCP has no "
                "start time)",
                file=self.source_label,
                component=self.component,
            )
        for buffer in self._buffers:
            for name in buffer.names:
                causality = self.variables[name].causality
                if causality == "input" and name not in self._inputs:
                    self._inputs.append(name)
                elif causality == "output" and name not in self._outputs:
                    self._outputs.append(name)
        self._inputs = [name for name in self._inputs if name not in self._initial_inputs]  # peer-fed
        timeout = self.options.setup_timeout_s
        numerator, denominator = self._time_resolution
        self._request(PduType.CFG_time_res, timeout, numerator=numerator, denominator=denominator)
        self._configure_logging(timeout)
        local_host, local_port = self._socket.getsockname()
        for route, address in self._routes_out:  # the peers' first: a peer has its data before the master
            self._configure_output_id(route.data_id, route.outputs, Scope.Run_NonRealTime, address, timeout)
        if self._outputs:
            types = [self.description.variables[n].data_type for n in self._outputs]
            self._output_struct = payload_struct(types)
            self._wide_outputs = [i for i, t in enumerate(types) if t in WIDER_THAN_INT32]
            self._configure_output_id(
                self.output_data_id,
                self._outputs,
                Scope.Initialization_Run_NonRealTime,
                (local_host, local_port),
                timeout,
            )
        input_port = self.description.input_port()
        self._input_address = (self._data_host, input_port)
        if self._inputs:
            self._input_struct = self._configure_input_id(
                self.input_data_id, self._inputs, None, Scope.Initialization_Run_NonRealTime, timeout
            )
        for route in self._routes_in:
            self._configure_input_id(
                route.data_id, route.inputs, route.source_types, Scope.Run_NonRealTime, timeout
            )
        if self._initial_inputs:
            self._initial_struct = self._configure_input_id(
                _initial_inputs_data_id(self.slave_id),
                self._initial_inputs,
                None,
                Scope.Initialization,
                timeout,
            )
        self._transition(PduType.STC_prepare, State.PREPARED, timeout)
        self._transition(PduType.STC_configure, State.CONFIGURED, timeout)
        self._phase = "initialising"
        self._round_due = True

    def _configure_output_id(
        self, data_id: int, names: list[str], scope: Scope, target: tuple[str, int], timeout: float
    ) -> None:
        """CFG_scope, CFG_output for each of ``names``, CFG_steps and CFG_target_network_information of an
        output data id sent to ``target`` (host, port)."""
        self._request(PduType.CFG_scope, timeout, data_id=data_id, scope=scope)
        for position, name in enumerate(names):
            self._request(
                PduType.CFG_output,
                timeout,
                data_id=data_id,
                pos=position,
                source_vr=self.variables[name].value_reference,
            )
        self._request(PduType.CFG_steps, timeout, steps=self._output_steps, data_id=data_id)
        self._request(
            PduType.CFG_target_network_information,
            timeout,
            data_id=data_id,
            transport_protocol=TransportProtocol.UDP_IPv4,
            port=target[1],
            ip=ip_field(target[0]),
        )

    def _configure_input_id(
        self,
        data_id: int,
        names: list[str],
        source_types: list[DataType] | None,
        scope: Scope,
        timeout: float,
    ) -> struct.Struct:
        """CFG_scope, CFG_input for each of ``names`` (its values in ``source_types``, else in the input's
        own type) and CFG_source_network_information (the slave's input port) of an input data id; the
        struct of its payload."""
        types = source_types or [self.description.variables[n].data_type for n in names]
        self._request(PduType.CFG_scope, timeout, data_id=data_id, scope=scope)
        for position, (name, source_type) in enumerate(zip(names, types, strict=True)):
            self._request(
                PduType.CFG_input,
                timeout,
                data_id=data_id,
                pos=position,
                target_vr=self.description.variables[name].value_reference,
                source_data_type=int(source_type),
            )
        host, port = self._input_address
        self._request(
            PduType.CFG_source_network_information,
            timeout,
            data_id=data_id,
            transport_protocol=TransportProtocol.UDP_IPv4,
            port=port,
            ip=ip_field(host),
        )
        return payload_struct(types)

    def _configure_logging(self, timeout: float) -> None:
        """CFG_logging for each log category of a slave that can notify: its entries of
        :data:`master.dcp.log.REQUESTED_LEVEL` and worse, each sent at once (NTF_log)."""
        if self.description.capabilities["canProvideLogOnNotification"]:
            for category in self.description.log_categories:
                try:
                    self._request(
                        PduType.CFG_logging,
                        timeout,
                        log_category=category,
                        log_level=REQUESTED_LEVEL,
                        log_mode=LogMode.LOG_ON_NOTIFICATION,
                    )
                except DcpRefusal as refusal:  # the log is optional: DCPLib's slaves built without
                    # logging refuse it (INVALID_LOG_MODE) although their description offers it
                    note = f"{refusal}; the run goes on without the slave's log entries"
                    print(f"warning: {self.component}: {note}", file=sys.stderr, flush=True)
                    self.notes.append(note)
                    return

    def use_step_size(self, step_size: float) -> None:
        """Pick the slave's time resolution, the ticks of it in the master's step ``step_size`` [s] (one
        STC_do_step in NRT) and the ticks between two sendings of its outputs (CFG_steps): the first of its
        resolutions, with the fewest ticks, that its NonRealTime steps (NRT) and every output the run reads
        allow; a MasterError before the run, naming the slave, its file and why, if none does."""
        outputs = self._configured_outputs()
        reasons = []
        for resolution in self.description.resolutions:
            choices = resolution.ticks_for(step_size)
            if not choices:
                reasons.append(f"{resolution.describe()} does not divide it")
            for numerator, ticks in choices:
                tick = f"{numerator}/{resolution.denominator} s"
                if self.op_mode is OpMode.NRT and not self.description.nrt_steps.allows(ticks):
                    reasons.append(
                        f"{ticks} ticks of {tick}, and its NonRealTime steps are "
                        f"{self.description.nrt_steps.describe()}"
                    )
                    continue
                output_steps = _common_divisor_allowed(
                    ticks, [self.description.variables[n] for n in outputs]
                )
                if output_steps is None:
                    reasons.append(
                        f"{ticks} ticks of {tick}, and no divisor of {ticks} suits the steps of all its "
                        "outputs ("
                        + ", ".join(f"{n}: {self.description.variables[n].steps.describe()}" for n in outputs)
                        + ")"
                    )
                    continue
                self._time_resolution = (numerator, resolution.denominator)
                self._steps, self._output_steps = ticks, output_steps
                return
        raise MasterError(
            f"DCP slave {self.description.name!r} cannot take the master's step of {step_size!r} s: "
            + "; ".join(reasons or ["its description offers no time resolution"]),
            file=self.source_label,
            component=self.component,
        )

    def _configured_outputs(self) -> list[str]:
        """The outputs the run reads (connected or recorded), in the order of their buffers."""
        names = [
            name
            for buffer in self._buffers
            for name in buffer.names
            if self.variables[name].causality == "output"
        ]
        return list(dict.fromkeys(names))

    def _initialisation_round(self) -> None:
        """Send the inputs, let the slave initialise with them and send its outputs."""
        timeout = self.options.setup_timeout_s
        self._send_inputs()
        self._fresh_outputs = False
        self._transition(PduType.STC_initialize, State.INITIALIZED, timeout)
        self._transition(PduType.STC_send_outputs, State.CONFIGURED, timeout)
        self._await_outputs(timeout, "STC_send_outputs in INITIALIZED")
        self._round_due = False

    def _await_outputs(self, timeout: float, after: str) -> None:
        if not self._outputs:
            return
        deadline = time.perf_counter() + timeout
        while not self._fresh_outputs:
            pdu = self._receive(deadline - time.perf_counter(), until_outputs=True)
            if pdu is None and time.perf_counter() >= deadline:
                raise self._fail(f"its outputs did not arrive within {timeout:g} s of {after}")
            if pdu is not None and pdu.type is PduType.NTF_state_changed:
                self._check_error_state()

    def exit_initialization_mode(self) -> None:
        """The last inputs; STC_run (CONFIGURED -> SYNCHRONIZED), the outputs after initialisation where the
        slave announces them; in NRT STC_run again (-> RUNNING)."""
        timeout = self.options.setup_timeout_s
        self._send_inputs()
        self._fresh_outputs = False
        self._transition(PduType.STC_run, State.SYNCHRONIZED, timeout, start_time=0)
        if self.description.outputs_at_synchronizing:
            self._await_outputs(timeout, "STC_run")
        if self.op_mode is OpMode.NRT:
            self._transition(PduType.STC_run, State.RUNNING, timeout, start_time=0)
        self._phase = "stepping"

    def start_clock(self, unix_time: int, instant: float) -> None:
        """SRT: STC_run with ``unix_time`` [s] as the start of the slave's clock (SYNCHRONIZED -> RUNNING),
        which is ``instant`` on :func:`time.perf_counter`: the ages of its outputs count from there."""
        self._transition(PduType.STC_run, State.RUNNING, self.options.setup_timeout_s, start_time=unix_time)
        self._fresh_outputs = False
        self._running_outputs = False  # whether an output of the running clock arrived yet
        self._newest_output_at = instant

    def await_first_outputs(self) -> None:
        """SRT: wait (up to the setup timeout) for the first outputs of the slave's running clock: its first
        step may load what it needs and take longer than a step; the master catches up after it."""
        self._await_outputs(self.options.setup_timeout_s, "the start of its clock")

    def do_step(self, time_s: float, step_size: float) -> int:
        if self.op_mode is OpMode.NRT:
            if self._outputs_due:  # the outputs of the step before, which nothing read
                self._step_outputs()
            self._send_inputs()
            self._transition(PduType.STC_do_step, State.COMPUTED, self._step_timeout(), steps=self._steps)
            self._outputs_due = True
        else:
            self._send_inputs()
            self._poll()
            now = time.perf_counter()
            self.link.step(self._fresh_outputs, now - self._newest_output_at, step_size)
            self._running_outputs = self._running_outputs or self._fresh_outputs
            self._fresh_outputs = False
            if not self._running_outputs:  # the slave's first step may load what it needs: a setup's time
                if now - self._newest_output_at > self.options.setup_timeout_s:
                    raise self._fail(
                        f"no outputs within {self.options.setup_timeout_s:g} s of its clock's start"
                    )
            elif (
                self.link.late_run > self.max_late_steps
                and now - self._newest_output_at > self.max_late_steps * step_size
            ):
                raise self._fail(
                    f"no new outputs for {self.link.late_run} steps in a row (more than the "
                    f"{self.max_late_steps} tolerated, --dcp-max-late-steps; the last arrived "
                    f"{1e3 * (now - self._newest_output_at):.1f} ms ago)"
                )
        self._steps_done += 1
        return 0

    def _step_timeout(self) -> float:
        """How long the master waits for the answers of an NRT step: a setup's time for the first."""
        return self.options.setup_timeout_s if self._steps_done == 0 else self.options.response_timeout_s

    def _step_outputs(self) -> None:
        """NRT: STC_send_outputs (COMPUTED -> RUNNING) and the outputs of the step computed. Asked for when
        the outputs are read, not at the step: in a Jacobi step every slave computes before any sends
        its outputs, so that a peer that takes them straight from this slave steps with the step before's."""
        timeout = self.options.setup_timeout_s if self._steps_done <= 1 else self.options.response_timeout_s
        self._outputs_due = False
        self._fresh_outputs = False
        self._transition(PduType.STC_send_outputs, State.RUNNING, timeout)
        self._await_outputs(timeout, "STC_send_outputs in COMPUTED")

    def _poll(self) -> None:
        """Take in whatever arrived, without waiting."""
        while True:
            readable, _, _ = select.select([self._socket], [], [], 0.0)
            if not readable:
                return
            pdu = self._read_one()
            if pdu is not None and pdu.type is PduType.NTF_state_changed:
                self._check_error_state()

    @property
    def runs_on_own_clock(self) -> bool:
        """In SRT the slave steps on its own clock, which :meth:`start_clock` starts."""
        return self.op_mode is OpMode.SRT

    def summary_entries(self) -> dict[str, Any]:
        """``dcp_links``: the SRT link's figures (none in NRT); ``dcp_log``: the log entries the slave sent
        (none if it sent none); ``dcp_routes``: its outputs sent straight to peers (:meth:`route_to`);
        ``dcp_data_pdus``: the DAT_input_output PDUs the master sent it and received from it, by data id."""
        entries: dict[str, Any] = {}
        if self.op_mode is OpMode.SRT:
            report = self.link.report()
            report["address"] = f"{self.address[0]}:{self.address[1]}"
            entries["dcp_links"] = report
        if self.log_entries:
            entries["dcp_log"] = [entry.as_dict() for entry in self.log_entries]
        if self.notes:
            entries["dcp_notes"] = list(self.notes)
        if self._routes_out:
            entries["dcp_routes"] = [route.as_dict() for route, _ in self._routes_out]
        entries["dcp_data_pdus"] = {
            "sent": {str(data_id): count for data_id, count in sorted(self.data_pdus_sent.items())},
            "received": {str(data_id): count for data_id, count in sorted(self.data_pdus_received.items())},
        }
        return entries

    def serialized_state(self) -> bytes:
        raise MasterError(
            "DCP has no way to save a slave's state", file=self.source_label, component=self.component
        )

    def restore_serialized_state(self, data: bytes) -> None:
        raise MasterError(
            "DCP has no way to set a slave's state", file=self.source_label, component=self.component
        )

    def terminate(self) -> None:
        """STC_stop (-> STOPPED) from any state that allows it."""
        if (
            self._socket is not None
            and self.state is not None
            and State.PREPARING <= self.state <= State.SENDING_D
        ):
            self._transition(PduType.STC_stop, State.STOPPED, self.options.response_timeout_s)

    def free(self) -> None:
        """Deregister (back to ALIVE, for the next master) and close the socket; safe to call twice."""
        if self._socket is None:
            return
        try:
            self._leaving = True  # an error state is what is being left, not a new failure
            if self.state is State.ERROR_HANDLING:  # a failed slave resolves its error by itself
                self._wait_for_state(State.ERROR_RESOLVED, self.options.response_timeout_s, "its failure")
            if self.state in (State.CONFIGURATION, State.STOPPED, State.ERROR_RESOLVED):
                self._stop_heartbeats()  # none after the request to leave
                self._transition(PduType.STC_deregister, State.ALIVE, self.options.response_timeout_s)
        finally:
            self._stop_heartbeats()
            self._socket.close()
            self._socket = None

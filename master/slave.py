"""One FMI 2.0 co-simulation FMU instance, hosted by fmpy, with preallocated exchange buffers.

fmpy loads the shared library and binds the FMI functions (``fmpy.fmi2.FMU2Slave``). For the per-step calls
(``fmi2SetReal``, ``fmi2DoStep``, ``fmi2GetReal`` and their Integer and Boolean twins) this class calls the
C functions directly with ctypes arrays allocated once, so the step loop allocates nothing; fmpy's
convenience methods build new arrays and lists on every call. Those per-step functions are taken from the
library without ``argtypes`` and called with arguments that already are ctypes objects of the prototype's
C types (the instance pointer, the sizes, the two times of doStep): ctypes then converts nothing, which
saves about 0.6 us a call (a fifth of a pythonfmu get or set).

The FMU's log messages are kept (the last 200 per instance) so that an error can quote them.
"""

from __future__ import annotations

import collections
import ctypes
import difflib
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2StepFinishedTYPE,
)
from fmpy.fmi2 import fmi2True as FMI2_TRUE
from lxml import etree

from master.errors import MasterError

STATUS_NAMES = ["fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending"]
FMI_TYPES = ("Real", "Integer", "Boolean")
_CTYPES = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}
_NUMPY = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}

_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


class FmuCallError(Exception):
    """An FMI function returned fmi2Discard, fmi2Error or fmi2Fatal."""

    def __init__(self, component: str, function: str, status: int, messages: list[str]) -> None:
        self.component = component
        self.function = function
        self.status = status
        self.messages = messages
        log = "; ".join(messages[-5:]) if messages else "the FMU logged no message"
        super().__init__(f"{function} returned {STATUS_NAMES[status]} ({log})")


@dataclass(frozen=True)
class VariableInfo:
    """What the master needs to know of one model variable."""

    name: str
    value_reference: int
    type_name: str  # Real, Integer, Boolean, String or Enumeration
    causality: str
    variability: str
    start: object


class ExchangeBuffer:
    """A set of value references of one type and a value array, allocated once, with a numpy view."""

    def __init__(self, type_name: str, names: list[str], value_references: list[int]) -> None:
        self.type_name = type_name
        self.names = list(names)
        self.size = len(value_references)
        self.value_references = (ctypes.c_uint * max(self.size, 1))(*value_references)
        self.values = (_CTYPES[type_name] * max(self.size, 1))()
        self.view = np.frombuffer(self.values, dtype=_NUMPY[type_name])[: self.size]
        self.setter = None  # fmi2Set<type> and fmi2Get<type> of the FMU, set by FmuSlave.buffer
        self.getter = None
        self.count = ctypes.c_size_t(self.size)  # the size_t argument, converted once
        # Integer and Boolean inputs seldom change: their set is skipped while the values equal the ones
        # last set (an FMU input keeps its value until it is set again); None forces the next set
        self.skips_unchanged = type_name != "Real"
        self.last_set: bytes | None = None


class FmuSlave:
    """An instantiated FMU: set start values, initialise, exchange through buffers, step, free."""

    def __init__(self, component: str, unpacked: Path, source_label: str, echo_log: bool = False) -> None:
        self.component = component
        self.source_label = source_label
        self.messages: collections.deque[str] = collections.deque(maxlen=200)
        self.echo_log = echo_log
        try:
            self.model_description = read_model_description(str(unpacked), validate=True)
        except Exception as error:
            raise MasterError(
                f"its modelDescription.xml cannot be read: {error}",
                file=source_label,
                component=component,
                variable=_variable_named_by(error, unpacked / "modelDescription.xml"),
            ) from error
        md = self.model_description
        if md.coSimulation is None:
            raise MasterError(
                "the FMU does not support co-simulation", file=source_label, component=component
            )
        if md.fmiVersion != "2.0":
            raise MasterError(
                f"FMI version {md.fmiVersion} is not supported (only 2.0)",
                file=source_label,
                component=component,
            )
        self.variables: dict[str, VariableInfo] = {
            v.name: VariableInfo(v.name, v.valueReference, v.type, v.causality, v.variability, v.start)
            for v in md.modelVariables
        }
        # output -> the inputs it depends on directly, for the outputs whose ModelStructure entry has a
        # dependencies attribute (see System.feedthrough_loops)
        inputs = {v.name for v in md.modelVariables if v.causality == "input"}
        self.direct_feedthrough: dict[str, list[str]] = {
            unknown.variable.name: [v.name for v in unknown.dependencies if v.name in inputs]
            for unknown in md.outputs
            if unknown.dependencies is not None
        }
        self._callbacks = self._make_callbacks()
        try:
            self._fmu = FMU2Slave(
                guid=md.guid,
                unzipDirectory=str(unpacked),
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=component,
            )
        except Exception as error:
            raise MasterError(
                f"the FMU's binary cannot be loaded: {error}", file=source_label, component=component
            ) from error
        self._functions = self._fmu._functions
        self._do_step = _unconverted(self._fmu, "fmi2DoStep")
        self._step_arguments = (ctypes.c_double(), ctypes.c_double(), ctypes.c_int(FMI2_TRUE))
        self._handle = None
        self._instance = ctypes.c_void_p()  # the fmi2Component, as the per-step calls pass it
        self._state = "loaded"
        self.can_handle_variable_step = bool(md.coSimulation.canHandleVariableCommunicationStepSize)

    # --------------------------------------------------------------------------------------------------------
    def variable(self, name: str, file: str | None = None) -> VariableInfo:
        """The variable called ``name``, or a MasterError naming the file that asked for it (``file``, by
        default the FMU), the FMU, the component and the variable, with the closest names the FMU has."""
        try:
            return self.variables[name]
        except KeyError:
            fmu = "the FMU's" if file in (None, self.source_label) else f"{self.source_label}'s"
            close = difflib.get_close_matches(name, list(self.variables), n=3)
            hint = f"; did you mean {' or '.join(close)}?" if close else ""
            raise MasterError(
                f"no such variable in {fmu} modelDescription.xml{hint}",
                file=file or self.source_label,
                component=self.component,
                variable=name,
            ) from None

    def buffer(self, names: list[str], type_name: str) -> ExchangeBuffer:
        buffer = ExchangeBuffer(type_name, names, [self.variables[n].value_reference for n in names])
        # the bound C functions, looked up once: the step loop then calls them directly
        buffer.setter = _unconverted(self._fmu, f"fmi2Set{type_name}")
        buffer.getter = _unconverted(self._fmu, f"fmi2Get{type_name}")
        return buffer

    # --------------------------------------------------------------------------------------------------------
    def _make_callbacks(self) -> fmi2CallbackFunctions:
        def logger(environment, instance_name, status, category, message):
            text = message.decode("utf-8", "replace") if message else ""
            label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
            self.messages.append(f"[{label}] {text}")
            if self.echo_log and status >= 1:
                print(f"{self.component}: [{label}] {text}", flush=True)

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        callbacks.stepFinished = fmi2StepFinishedTYPE()
        return callbacks

    def _check(self, function: str, status: int) -> None:
        if status > 1:
            if status == 4:
                self._state = "fatal"
            raise FmuCallError(self.component, function, status, list(self.messages))

    def _call(self, function: str, *arguments: object) -> None:
        self._check(function, self._functions[function](self._handle, *arguments))

    # --------------------------------------------------------------------------------------------------------
    def instantiate(self) -> None:
        md = self.model_description
        resources = (Path(self._fmu.unzipDirectory) / "resources").as_uri().encode("utf-8")
        self._handle = self._functions["fmi2Instantiate"](
            self.component.encode("utf-8"),
            1,
            md.guid.encode("utf-8"),
            resources,
            ctypes.byref(self._callbacks),
            0,
            1,
        )
        if not self._handle:
            log = "; ".join(list(self.messages)[-5:]) or "the FMU logged no message"
            raise MasterError(
                f"fmi2Instantiate failed ({log})", file=self.source_label, component=self.component
            )
        self._fmu.component = self._handle
        self._instance.value = self._handle
        self._state = "instantiated"

    def setup_experiment(self, start_time: float, stop_time: float) -> None:
        self._call("fmi2SetupExperiment", 0, 0.0, start_time, 1, stop_time)

    def enter_initialization_mode(self) -> None:
        self._call("fmi2EnterInitializationMode")

    def exit_initialization_mode(self) -> None:
        self._call("fmi2ExitInitializationMode")
        self._state = "stepping"

    def set_values(self, buffer: ExchangeBuffer) -> None:
        if buffer.size:
            if buffer.skips_unchanged:
                values = bytes(buffer.values)
                if values == buffer.last_set:
                    return
                buffer.last_set = None  # unknown until the set succeeded
            status = buffer.setter(self._instance, buffer.value_references, buffer.count, buffer.values)
            if status > 1:
                self._check(f"fmi2Set{buffer.type_name}", status)
            if buffer.skips_unchanged:
                buffer.last_set = values

    def get_values(self, buffer: ExchangeBuffer) -> None:
        if buffer.size:
            status = buffer.getter(self._instance, buffer.value_references, buffer.count, buffer.values)
            if status > 1:
                self._check(f"fmi2Get{buffer.type_name}", status)

    def set_string(self, name: str, value: str) -> None:
        references = (ctypes.c_uint * 1)(self.variables[name].value_reference)
        values = (ctypes.c_char_p * 1)(value.encode("utf-8"))
        self._call("fmi2SetString", references, 1, values)

    def do_step(self, time: float, step_size: float) -> None:
        current, step, no_rollback = self._step_arguments
        current.value = time
        step.value = step_size
        status = self._do_step(self._instance, current, step, no_rollback)
        if status > 1:
            self._check("fmi2DoStep", status)

    @property
    def can_serialize_state(self) -> bool:
        """Whether the FMU declares canSerializeFMUstate (its state can be saved to bytes and set again)."""
        return bool(self.model_description.coSimulation.canSerializeFMUstate)

    def serialized_state(self) -> bytes:
        """The FMU's state as bytes (fmi2GetFMUstate, fmi2SerializeFMUstate, fmi2FreeFMUstate)."""
        state = self._state_call("fmi2GetFMUstate", self._fmu.getFMUstate)
        try:
            return bytes(self._state_call("fmi2SerializeFMUstate", self._fmu.serializeFMUstate, state))
        finally:
            self._state_call("fmi2FreeFMUstate", self._fmu.freeFMUstate, state)

    def restore_serialized_state(self, data: bytes) -> None:
        """Set the state ``data`` from :meth:`serialized_state` (fmi2DeSerializeFMUstate, fmi2SetFMUstate)."""
        state = self._state_call("fmi2DeSerializeFMUstate", self._fmu.deSerializeFMUstate, data)
        try:
            self._state_call("fmi2SetFMUstate", self._fmu.setFMUstate, state)
        finally:
            self._state_call("fmi2FreeFMUstate", self._fmu.freeFMUstate, state)

    def _state_call(self, function: str, call, *arguments: object):
        """Call fmpy's binding of an FMU state function; an FmuCallError if it reports a failure."""
        try:
            return call(*arguments)
        except Exception as error:  # fmpy raises FMICallException with the status
            status = getattr(error, "status", 3)
            status = status if isinstance(status, int) and 2 <= status <= 4 else 3
            raise FmuCallError(self.component, function, status, list(self.messages)) from error

    def terminate(self) -> None:
        if self._state == "stepping":
            self._state = "terminated"
            self._call("fmi2Terminate")

    def free(self) -> None:
        """Free the instance and unload the library; safe to call twice. After fmi2Fatal nothing is called."""
        if self._handle is not None and self._state != "fatal":
            self._functions["fmi2FreeInstance"](self._handle)
        self._handle = None
        self._instance.value = None
        if self._state != "freed":
            self._state = "freed"
            try:
                self._fmu.freeLibrary()
            except Exception:
                pass


def _unconverted(fmu: FMU2Slave, function: str) -> ctypes._CFuncPtr:
    """The FMI function ``function`` of the loaded library with no ``argtypes`` (each call must pass ctypes
    objects of the C prototype's types) and an int result (fmi2Status)."""
    pointer = fmu.dll[function]  # a new function object: fmpy's bound one keeps its argtypes
    pointer.restype = ctypes.c_int
    return pointer


def _variable_named_by(error: Exception, model_description: Path) -> str | None:
    """The variable whose ``ScalarVariable`` element holds the first line an fmpy problem report names.

    fmpy reports schema and consistency problems by line ("ERROR (line 25, column 0): ...", "(line 30)"); the
    user wants the variable. None if the report names no line inside a variable (or the file is no XML).
    """
    found = re.search(r"\(line (\d+)", str(error))
    if found is None:
        return None
    line = int(found.group(1))
    try:
        root = etree.parse(str(model_description)).getroot()
    except (etree.XMLSyntaxError, OSError):
        return None
    for variable in root.iterfind("ModelVariables/ScalarVariable"):
        if any(element.sourceline == line for element in variable.iter()):
            return variable.get("name")
    return None

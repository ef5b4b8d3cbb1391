"""The FMI 3.0 edition of the crane FMUs' boundary: pythonfmu3's variable types and FMI 3.0 names.

An FMI 3.0 crane FMU class is ``class CraneX(Model, Fmi3Edition, Fmi3Slave)``: the model class (a
:class:`~fmu_support.CraneFmu`) first, then this edition, then pythonfmu3's slave class (pythonfmu3 0.3.4
finds the class by a line ``class Name(... Fmi3Slave ...):`` in the slave script). The build writes that
class (crane_build/fmu.py); the model, its checks, its refusals and its FMU state are the same in both
editions (fmu_support.py). What FMI 3.0 adds or names differently:

* Real is Float64 and Integer is Int32 (the same float64 and 32-bit values); Boolean and String keep their
  names.
* A variable of causality ``independent`` is required: ``time`` [s], value reference 0, the end of the
  last accepted step (FMI 3.0 section 2.4.7). So the other value references are one higher than in the
  FMI 2.0 edition; the names, units, ranges and descriptions are the same.
* The capability flags are ``canGetAndSetFMUState`` and ``canSerializeFMUState``. pythonfmu3 0.3.4 writes
  ``canHandleVariableCommunicationStepSize`` from the wrong option, so it is set here.
* ``instantiationToken`` takes the place of FMI 2.0's guid (the build derives it from the content).
* As with pythonfmu 0.7, a Python exception would come back as fmi3Fatal: the boundary never raises, it
  logs with fmi3Error severity and refuses the step (``do_step`` returns False: fmi3Discard).

This file lives once in ``fmus/common`` and is linked into each FMU package beside ``fmu_support.py``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

from pythonfmu3 import Boolean, Float64, Fmi3Causality, Fmi3Initial, Fmi3Variability, Int32, String
from pythonfmu3.enums import Fmi3Status

from .fmu_support import CraneFmu, exact_text

__all__ = ["Fmi3Edition"]

_CAUSALITY = {
    "parameter": Fmi3Causality.parameter,
    "input": Fmi3Causality.input,
    "output": Fmi3Causality.output,
    "independent": Fmi3Causality.independent,
}
_VARIABILITY = {
    "fixed": Fmi3Variability.fixed,
    "tunable": Fmi3Variability.tunable,
    "continuous": Fmi3Variability.continuous,
    "discrete": Fmi3Variability.discrete,
}


def _set_range(node: Element, minimum: float | None, maximum: float | None, text: Any) -> None:
    for key, value in (("min", minimum), ("max", maximum)):
        if value is not None and math.isfinite(value):
            node.set(key, text(value))


class _RangedFloat64(Float64):
    """A pythonfmu3 Float64 with ``min`` and ``max``, and ``start`` written so that it reads back exactly
    (pythonfmu3 writes 16 significant digits: pi / 2 would come back one unit in the last place off)."""

    def __init__(self, name: str, minimum: float | None, maximum: float | None, **kwargs: Any):
        super().__init__(name, **kwargs)
        self.range = (minimum, maximum)

    def to_xml(self) -> Element:
        node = super().to_xml()
        if self.start is not None:
            node.set("start", exact_text(float(self.start)))
        _set_range(node, *self.range, lambda value: exact_text(float(value)))
        return node


class _RangedInt32(Int32):
    """A pythonfmu3 Int32 with ``min`` and ``max``."""

    def __init__(self, name: str, minimum: float | None, maximum: float | None, **kwargs: Any):
        super().__init__(name, **kwargs)
        self.range = (minimum, maximum)

    def to_xml(self) -> Element:
        node = super().to_xml()
        _set_range(node, *self.range, lambda value: str(int(value)))
        return node


class Fmi3Edition(CraneFmu):
    """FMI 3.0: Float64, Int32, Boolean and String variables, the independent ``time``, fmi3 statuses."""

    TYPE_NAMES: ClassVar[dict[type, str]] = {float: "Float64", int: "Int32", bool: "Boolean", str: "String"}
    FMI: ClassVar[str] = "fmi3"
    ERROR: ClassVar[Any] = Fmi3Status.error
    WARNING: ClassVar[Any] = Fmi3Status.warning

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._declare("time", 0.0, "independent", "continuous", "s", "simulation time", None, None)

    def _new_variable(
        self,
        name: str,
        start: Any,
        causality: str,
        variability: str,
        unit: str,
        description: str,
        minimum: float | None,
        maximum: float | None,
    ) -> Any:
        keywords: dict[str, Any] = {
            "causality": _CAUSALITY[causality],
            "variability": _VARIABILITY[variability],
        }
        if description:
            keywords["description"] = description
        if causality == "output":
            keywords["initial"] = Fmi3Initial.exact
        if causality in ("input", "parameter", "output"):
            keywords["start"] = start
        if isinstance(start, bool):
            return Boolean(name, **keywords)
        if isinstance(start, int):
            return _RangedInt32(name, minimum, maximum, **keywords)
        if isinstance(start, float):
            return _RangedFloat64(name, minimum, maximum, unit=unit or None, **keywords)
        return String(name, **keywords)

    def do_step(self, current_time: float, step_size: float) -> bool:
        accepted = super().do_step(current_time, step_size)
        if accepted:
            self.time = current_time + step_size
        return accepted

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu3's model description with our capability flags and units, without a build timestamp."""
        flags = {
            "canGetAndSetFMUState": True,
            "canSerializeFMUState": True,
            "canHandleVariableCommunicationStepSize": self.can_handle_variable_step,
            **(model_options or {}),
        }
        root = super().to_xml(flags)
        root.attrib.pop("generationDateAndTime", None)
        co_simulation = root.find("CoSimulation")
        for name, value in flags.items():
            co_simulation.set(name, str(value).lower())
        if self._units:
            definitions = Element("UnitDefinitions")
            for unit in sorted(self._units):
                SubElement(definitions, "Unit", {"name": unit})
            root.insert(list(root).index(co_simulation) + 1, definitions)
        return root

    def get_float64(self, vrs: list[int]) -> list[float]:
        return self._get("Float64", vrs)

    def get_int32(self, vrs: list[int]) -> list[int]:
        return self._get("Int32", vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return [bool(value) for value in self._get("Boolean", vrs)]

    def get_string(self, vrs: list[int]) -> list[str]:
        return [str(value) for value in self._get("String", vrs)]

    def set_float64(self, vrs: list[int], values: list[float]) -> None:
        self._set("Float64", vrs, values)

    def set_int32(self, vrs: list[int], values: list[int]) -> None:
        self._set("Int32", vrs, values)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set("Boolean", vrs, [bool(value) for value in values])

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._set("String", vrs, [str(value) for value in values])

"""The FMI 2.0 edition of the crane FMUs' boundary: pythonfmu's variable types and FMI 2.0 names.

An FMI 2.0 crane FMU class is ``class CraneX(Model, Fmi2Edition, Fmi2Slave)``: the model class (a
:class:`~fmu_support.CraneFmu`) first, then this edition, then pythonfmu's slave class. The build writes
that class (crane_build/fmu.py); the model and its checks are the same in both editions (fmu_support.py).

This file lives once in ``fmus/common`` and is linked into each FMU package beside ``fmu_support.py``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from .fmu_support import CraneFmu, exact_text

__all__ = ["Fmi2Edition"]

_CAUSALITY = {
    "parameter": Fmi2Causality.parameter,
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
}
_VARIABILITY = {
    "fixed": Fmi2Variability.fixed,
    "tunable": Fmi2Variability.tunable,
    "continuous": Fmi2Variability.continuous,
    "discrete": Fmi2Variability.discrete,
}


class _AttributedInteger(Integer):
    """A pythonfmu Integer that also writes ``min`` and ``max`` into modelDescription.xml."""

    def __init__(self, name: str, minimum: float | None, maximum: float | None, **kwargs: Any):
        super().__init__(name, **kwargs)
        self.extra_attributes = {"min": minimum, "max": maximum}

    def to_xml(self) -> Element:
        node = super().to_xml()
        integer = node.find("Integer")
        for key, value in self.extra_attributes.items():
            if value is not None and math.isfinite(value):
                integer.set(key, str(int(value)))
        return node


class _AttributedReal(Real):
    """A pythonfmu Real that also writes ``unit``, ``min`` and ``max`` into modelDescription.xml, and a
    ``start`` that reads back as the same float64 (pythonfmu writes 16 significant digits: 3.3850000000000002,
    a geometry default, would read back as 3.385)."""

    def __init__(self, name: str, unit: str, minimum: float | None, maximum: float | None, **kwargs: Any):
        super().__init__(name, **kwargs)
        self.extra_attributes = {"unit": unit or None, "min": minimum, "max": maximum}

    def to_xml(self) -> Element:
        node = super().to_xml()
        real = node.find("Real")
        if self.start is not None:
            real.set("start", exact_text(float(self.start)))
        for key, value in self.extra_attributes.items():
            if value is None or (isinstance(value, float) and not math.isfinite(value)):
                continue
            real.set(key, value if isinstance(value, str) else exact_text(float(value)))
        return node


class Fmi2Edition(CraneFmu):
    """FMI 2.0: Real, Integer, Boolean and String variables, fmi2 statuses, pythonfmu's get and set names."""

    TYPE_NAMES: ClassVar[dict[type, str]] = {float: "Real", int: "Integer", bool: "Boolean", str: "String"}
    FMI: ClassVar[str] = "fmi2"
    ERROR: ClassVar[Any] = Fmi2Status.error
    WARNING: ClassVar[Any] = Fmi2Status.warning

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
            keywords["initial"] = Fmi2Initial.exact
        if causality in ("input", "parameter"):
            keywords["start"] = start
        if isinstance(start, bool):
            return Boolean(name, **keywords)
        if isinstance(start, int):
            return _AttributedInteger(name, minimum, maximum, **keywords)
        if isinstance(start, float):
            return _AttributedReal(name, unit, minimum, maximum, **keywords)
        return String(name, **keywords)

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's model description plus the UnitDefinitions our units need, without a build timestamp.

        The timestamp is optional in FMI 2.0 and would make two builds of the same sources differ.
        """
        options = {
            "canGetAndSetFMUstate": True,
            "canSerializeFMUstate": True,
            "canHandleVariableCommunicationStepSize": self.can_handle_variable_step,
            **(model_options or {}),
        }
        root = super().to_xml(options)
        root.attrib.pop("generationDateAndTime", None)
        if self._units:
            definitions = Element("UnitDefinitions")
            for unit in sorted(self._units):
                SubElement(definitions, "Unit", {"name": unit})
            position = list(root).index(root.find("CoSimulation")) + 1
            root.insert(position, definitions)
        return root

    def get_real(self, vrs: list[int]) -> list[float]:
        return self._get("Real", vrs)

    def get_integer(self, vrs: list[int]) -> list[int]:
        return self._get("Integer", vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return [bool(value) for value in self._get("Boolean", vrs)]

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._set("Real", vrs, values)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._set("Integer", vrs, values)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set("Boolean", vrs, [bool(value) for value in values])

    def get_string(self, vrs: list[int]) -> list[str]:
        return [str(value) for value in self._get("String", vrs)]

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._set("String", vrs, [str(value) for value in values])

"""A small FMI 2.0 co-simulation host for tests: one FMU instance through fmpy's binding, by variable name.

Tests use it to drive an FMU directly (without the master) and to see the raw status of each ``doStep``
(fmpy's own wrapper raises on fmi2Discard, which hides the code a test wants to check).
"""

from __future__ import annotations

from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

FMI_OK, FMI_WARNING, FMI_DISCARD, FMI_ERROR, FMI_FATAL = 0, 1, 2, 3, 4


class FmuInstance:
    """An instantiated FMU: ``start(**values)``, ``step(time, **inputs)``, ``get(*names)``, ``close()``."""

    def __init__(self, fmu: Path, name: str = "instance", unzipped: str | Path | None = None) -> None:
        self.description = read_model_description(str(fmu))
        self.variables = {v.name: v for v in self.description.modelVariables}
        directory = str(unzipped) if unzipped is not None else extract(str(fmu))
        self.fmu = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=directory,
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)
        self._closed = False

    def set(self, **values: float | int | bool | str) -> None:
        """Set variables by name, each with the FMI function of its type."""
        for name, value in values.items():
            variable = self.variables[name]
            getattr(self.fmu, f"set{variable.type}")([variable.valueReference], [value])

    def get(self, *names: str) -> list:
        """Values of variables by name."""
        return [
            getattr(self.fmu, f"get{self.variables[name].type}")([self.variables[name].valueReference])[0]
            for name in names
        ]

    def start(self, **values: float | int | bool | str) -> None:
        """Enter initialisation mode, set start values, exit initialisation mode."""
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()

    def step(self, time: float, step_size: float = 1e-3, **inputs: float | int | bool) -> int:
        """Set inputs, take one step, return the raw fmi2Status code."""
        self.set(**inputs)
        return self.fmu._functions["fmi2DoStep"](self.fmu.component, time, step_size, 1)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.fmu.terminate()
            self.fmu.freeInstance()

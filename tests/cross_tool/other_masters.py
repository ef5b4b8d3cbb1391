"""Run an SSP system in another co-simulation master and write every output as an FMI cross-check CSV.

    python other_masters.py libcosim SYSTEM.ssp STOP_TIME STEP_SIZE OUT.csv
    python other_masters.py ecos     SYSTEM.ssp STOP_TIME STEP_SIZE OUT.csv

libcosim (Open Simulation Platform, through libcosimpy) and ecos (through ecospy) read the same .ssp file as
our master and step it with Jacobi coupling. The CSV has our master's layout: a quoted header with ``time``
and ``component.variable`` columns, one row per communication point after the first step (t = h, 2h, ...;
neither tool exposes the initial point the same way). Each run is its own process: both tools host the
pythonfmu FMUs in-process, and the process ends with ``os._exit`` like our master.
"""

from __future__ import annotations

import os
import sys
import zipfile
from pathlib import Path

from fmpy import read_model_description
from lxml import etree

SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
# the exchanged types, by their FMI 2.0 name (FMI 3.0's Float64 and Int32 are the same values)
TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "Float64": "Real", "Int32": "Integer"}
PROXY = "proxyfmu://localhost?file="


def outputs_of(system: Path) -> list[tuple[str, str, str, int]]:
    """(component, variable, type, value reference) of every output, from the SSP's own FMUs."""
    outputs = []
    with zipfile.ZipFile(system) as archive:
        root = etree.fromstring(archive.read("SystemStructure.ssd"))
        for component in root.iter(f"{SSD}Component"):
            source = component.get("source")
            if source.startswith(PROXY):  # ecos runs this component out of process, from the same file
                source = source[len(PROXY) :]
            with archive.open(source) as fmu:
                description = read_model_description(fmu)
            for variable in description.modelVariables:
                if variable.causality == "output" and variable.type in TYPES:
                    outputs.append(
                        (component.get("name"), variable.name, TYPES[variable.type], variable.valueReference)
                    )
    return outputs


def run_libcosim(system: Path, stop_time: float, step_size: float) -> list[list[float]]:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    nanoseconds = round(step_size * 1e9)
    try:
        execution = CosimExecution.from_ssp_file(ssp_path=str(system), step_size=nanoseconds)
    except AssertionError as error:  # libcosimpy's message does not say why; libcosim's last error does
        from libcosimpy._internal import get_last_error_message

        raise RuntimeError(f"libcosim cannot load {system}: {get_last_error_message()}") from error
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    outputs = outputs_of(system)
    readers = {
        "Real": observer.last_real_values,
        "Integer": observer.last_integer_values,
        "Boolean": observer.last_boolean_values,
    }
    rows = []
    for k in range(1, round(stop_time / step_size) + 1):
        execution.step()
        row = [k * step_size]
        for component, _, type_name, reference in outputs:
            row.append(float(readers[type_name](index[component], [reference])[0]))
        rows.append(row)
    return rows


def run_ecos(system: Path, stop_time: float, step_size: float) -> list[list[float]]:
    from ecospy import EcosSimulation

    simulation = EcosSimulation(ssp_path=str(system), step_size=step_size)
    simulation.init(parameter_set="initial")  # the name build.py gives every inline parameter set
    outputs = outputs_of(system)
    readers = {"Real": simulation.get_real, "Integer": simulation.get_integer, "Boolean": simulation.get_bool}
    rows = []
    for k in range(1, round(stop_time / step_size) + 1):
        simulation.step()  # a fixed number of single steps: step_until stops one step short
        row = [k * step_size]
        for component, variable, type_name, _ in outputs:
            row.append(float(readers[type_name](f"{component}::{variable}")))
        rows.append(row)
    simulation.terminate()
    simulation.free()
    return rows


def main() -> int:
    tool, system, stop_time, step_size, out = sys.argv[1:6]
    system = Path(system)
    rows = {"libcosim": run_libcosim, "ecos": run_ecos}[tool](system, float(stop_time), float(step_size))
    header = ["time", *(f"{c}.{v}" for c, v, _, _ in outputs_of(system))]
    lines = [",".join(f'"{name}"' for name in header), *(",".join(map(repr, row)) for row in rows)]
    Path(out).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)

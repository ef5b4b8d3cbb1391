"""Build the FMUs and the crane system file.

    python build.py              # every FMU under fmus/, the examples, build/crane.ssp, build/cross-check/
    python build.py --only mechanics
    python build.py --cross-check  # only the FMI cross-check files, from the FMUs already in build/

* Each ``fmus/<name>/crane_<name>_fmu.py`` is built with pythonfmu, together with its package
  ``fmus/<name>/crane_<name>/``, into ``build/fmus/<ModelName>.fmu``.
* The example FMUs of ``examples/oscillator`` (plain pythonfmu FMUs, used by the README's first run and by
  the tests) go to ``build/examples/`` with their system ``build/examples/oscillator.ssp``.
* Once the three crane FMUs exist, ``build/crane.ssp`` holds them with every connection of the interface
  contract (docs/interfaces.md).

* Then, in a process of its own (a process that has loaded Python FMUs cannot build FMUs any more: pythonfmu
  then comes from an FMU's resources), ``build/cross-check/<ModelName>/`` gets the FMI cross-check files of
  each FMU listed in ``CROSS_CHECK``, recorded from a co-simulation of the ``benchmark`` scenario:
  ``_in.csv`` (the inputs the FMU got), ``_ref.csv`` (its outputs), ``_ref.opt`` and ``_start.ssv`` (the start
  values the system file and the scenario bind). See docs/cross-tool.md.

Every FMU is rewritten after pythonfmu so that the same sources give the same bytes: entries sorted, fixed
timestamps and permissions, no generation date, and a GUID derived from the content. The rewrite also binds
the FMU to the Python environment that builds it, for hosts that are not Python programs (a C or C++ host
embeds a bare interpreter): its Linux binary gets libpython as a dependency, and its resources record the
environment (``<slave module>_environment.json``) and hold a small module, imported first by the slave
script, that sets such an interpreter up from that record. The same sources built in the same environment
still give the same bytes; another environment gives another FMU (docs/cross-tool.md).
Every FMU is checked with ``fmpy.validation.validate_fmu``; a problem fails the build.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import importlib.metadata
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import NamedTuple
from xml.sax.saxutils import quoteattr

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))

from master.ssp_writer import FIXED_ZIP_TIME, connectors_of_fmu, system_structure_xml, write_ssp  # noqa: E402

BUILD = ROOT / "build"
CRANE_COMPONENTS = {
    "controller": "CraneController",
    "hydraulics": "CraneHydraulics",
    "mechanics": "CraneMechanics",
}

# The interface contract (docs/interfaces.md): every connection of the crane system, output -> input.
CRANE_CONNECTIONS = [
    ("controller.motor_speed_reference", "hydraulics.motor_speed_reference"),
    ("controller.pocv_open", "hydraulics.pocv_open"),
    ("mechanics.cylinder_position", "hydraulics.cylinder_position"),
    ("mechanics.cylinder_velocity", "hydraulics.cylinder_velocity"),
    ("hydraulics.cylinder_force", "mechanics.cylinder_force"),
    ("mechanics.boom_angle", "controller.boom_angle"),
    ("hydraulics.pressure_A", "controller.pressure_A"),
    ("hydraulics.pressure_B", "controller.pressure_B"),
    ("hydraulics.pressure_pump_A", "controller.pressure_pump_A"),
    ("hydraulics.pressure_accumulator", "controller.pressure_accumulator"),
    ("hydraulics.motor_speed", "controller.motor_speed"),
]

START_BOOM_ANGLE = -0.3  # rad: theta10, where every thesis test starts (the linearisation point, ch. 6.4)

OSCILLATOR_CONNECTIONS = [
    ("plant.position", "controller.position"),
    ("plant.velocity", "controller.velocity"),
    ("controller.force", "plant.force"),
]


class CrossCheck(NamedTuple):
    """The FMI cross-check files of one FMU: recorded in ``component``'s place in the crane system."""

    component: str  # the component of crane.ssp the FMU plays (another FMU than the system's replaces it)
    stop_time: float  # s, from 0: every CSV must stay under CROSS_CHECK_CSV_LIMIT
    outputs: tuple[str, ...]  # the reference outputs (the rules recommend at most about 10)


# The FMUs that get cross-check files, by model name. An FMU that implements a component of the crane system
# differently (the same interface) gets its own entry with that component; its inputs are then recorded in a
# run where it replaces the system's FMU. Each span runs from 0 through the benchmark's first mode change (the
# static hold at 8.783 s: the controller commands the POCVs closed) and beyond it as far as fits in the
# cross-check rules' 1 MB per CSV at 1 ms steps and full precision: about 110 kB/s for the controller's 7
# inputs (8.9 s), 62 kB/s for the hydraulics' 4, 26 kB/s (and 38 kB/s of reference) for the mechanics' one,
# whose 20 s cover the whole hold, the reopening at 15.9 s and the move after it.
CROSS_CHECK = {
    "CraneController": CrossCheck(
        "controller",
        8.9,
        (
            "motor_speed_reference",
            "pocv_open",
            "mode",
            "boom_angle_reference",
            "cylinder_position_reference",
            "pressure_reference",
            "speed_from_position_controller",
            "speed_from_velocity_feedforward",
            "speed_from_pressure_feedback",
            "speed_from_pressure_feedforward",
        ),
    ),
    "CraneHydraulics": CrossCheck(
        "hydraulics",
        12.0,
        (
            "cylinder_force",
            "pressure_A",
            "pressure_B",
            "pressure_pump_A",
            "pressure_pump_B",
            "pressure_accumulator",
            "motor_speed",
            "motor_shaft_power",
            "pressure_pilot",
            "spool_position",
        ),
    ),
    "CraneMechanics": CrossCheck(
        "mechanics",
        20.0,
        (
            "cylinder_position",
            "cylinder_velocity",
            "boom_angle",
            "boom_angular_velocity",
            "spring_angle",
            "spring_angular_velocity",
            "cylinder_lever_arm",
            "kinetic_energy",
            "potential_energy",
            "friction_torque",
            # right from t = 0: the hydraulics publishes its rest state's force during initialisation too
            "cylinder_torque",
        ),
    ),
}
CROSS_CHECK_SCENARIO = "benchmark"  # scenarios/benchmark.toml: its parameters, step size and coupling
CROSS_CHECK_OUTPUT_INTERVAL = 0.005  # s between the rows of _ref.csv (OutputIntervalLength in _ref.opt)
CROSS_CHECK_RELATIVE_TOLERANCE = 1e-6  # RelTol in _ref.opt; these fixed-step FMUs do not use it
CROSS_CHECK_CSV_LIMIT = 1_000_000  # bytes: the cross-check rules' limit for every CSV file


def crane_fmu_sources() -> dict[str, tuple[Path, list[Path]]]:
    """Each crane FMU folder with its slave script and the project files bundled with it."""
    sources = {}
    for folder in sorted((ROOT / "fmus").iterdir()):
        script = folder / f"crane_{folder.name}_fmu.py"
        if script.is_file():
            sources[folder.name] = (script, [folder / f"crane_{folder.name}"])
    return sources


def build_fmu(script: Path, project_files: list[Path], destination: Path) -> Path:
    """Build one FMU with pythonfmu into ``destination`` and make it reproducible; return its path."""
    from pythonfmu.builder import FmuBuilder

    destination.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="crane-build-") as scratch:
        built = FmuBuilder.build_FMU(script, dest=scratch, project_files=project_files)
        target = destination / Path(built).name
        make_reproducible(Path(built), target)
    return target


def make_reproducible(source: Path, target: Path) -> None:
    """Rewrite an FMU with sorted entries, fixed times and modes, no date, and a content-derived GUID."""
    with zipfile.ZipFile(source) as archive:
        entries = {name: archive.read(name) for name in archive.namelist() if not name.endswith("/")}
    if not any(name.startswith("binaries/linux64/") for name in entries):
        raise RuntimeError(
            f"{source.name} has no binaries/linux64: pythonfmu was imported from an FMU's resources folder "
            "(a process that has loaded Python FMUs shares their modules); build in a fresh process"
        )
    bind_to_python_environment(entries)
    description = entries.pop("modelDescription.xml").decode("utf-8")
    description = re.sub(r'\s+generationDateAndTime="[^"]*"', "", description)
    description = re.sub(r'guid="[^"]*"', 'guid="{GUID}"', description, count=1)
    digest = hashlib.sha256(description.encode("utf-8"))
    for name in sorted(entries):
        digest.update(name.encode("utf-8"))
        digest.update(entries[name])
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_OID, digest.hexdigest())) + "}"
    entries["modelDescription.xml"] = description.replace('guid="{GUID}"', f'guid="{guid}"').encode("utf-8")
    temporary = target.with_name(f".{target.name}.tmp")
    with zipfile.ZipFile(temporary, "w") as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=FIXED_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            archive.writestr(info, entries[name])
    temporary.replace(target)


# ----------------------------------------------------------------------------------------------------------
# The Python environment of an FMU, for hosts that are not Python programs
# ----------------------------------------------------------------------------------------------------------
# pythonfmu's Linux library calls the Python C API but does not link libpython: inside a Python host the
# symbols come from the host's interpreter; a C or C++ host (the ecos and cosim command lines, OMSimulator,
# Simulink, Dymola) fails to load it. build.py adds libpython to the library's dependencies (with the
# building interpreter's library folder as its run path; the loader falls back to its usual search when that
# folder does not exist) and a module that the slave script imports first.

ENVIRONMENT_HOOK = '''"""Added by crane-cosim's build.py: where this FMU finds the Python it was built with.

A pythonfmu FMU holds Python source, not numpy, scipy or numba. A Python host (fmpy, libcosimpy, ecospy)
provides them from its own environment, and then this module does nothing. A C or C++ host embeds a bare
interpreter from libpython (which build.py made a dependency of this FMU's library): its symbols are then
local to that library, it finds only the packages of its own installation, and it may even take its
standard library from another Python (libpython guesses its home from the first python3 on the PATH). In
such a host this module makes libpython's symbols global and puts the building environment recorded in
{record} on sys.path, right after the FMU's resources: the standard library of its interpreter if this is
that interpreter and another standard library was found, and its site-packages if a package the FMU needs
is missing (as PYTHONPATH would). It raises an ImportError that says what is missing when neither the host
nor the recorded environment provides the packages the FMU needs.
"""

import importlib.util as _util
import json as _json
import os as _os
import sys as _sys


def _missing(names):
    return [name for name in names if _util.find_spec(name) is None]


def _embedded():
    # True in a host that is not a Python program (its executable is not the interpreter's)
    try:
        return _os.path.realpath("/proc/self/exe") != _os.path.realpath(_sys.executable or "")
    except OSError:
        return False


def _make_libpython_global():
    # libpython came in as a dependency of this FMU's library, its symbols local to it: Python's extension
    # modules (math, numpy's) then cannot find them. Loading it again with RTLD_GLOBAL makes them global.
    # ctypes is itself an extension module; the import machinery is not, and it loads a library with
    # sys.getdlopenflags() before it looks for the module's init function.
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as stream:
            mapped = {{line.split(None, 5)[-1].strip() for line in stream if "libpython" in line}}
    except OSError:
        return
    import importlib.machinery as _machinery

    flags = _sys.getdlopenflags()
    _sys.setdlopenflags(_os.RTLD_NOW | _os.RTLD_GLOBAL)
    try:
        for library in sorted(path for path in mapped if _os.path.basename(path).startswith("libpython")):
            name = "_crane_libpython_global"
            loader = _machinery.ExtensionFileLoader(name, library)
            try:
                _util.module_from_spec(_util.spec_from_file_location(name, library, loader=loader))
            except ImportError:
                pass  # expected: a library, not an extension module; it is global now
    finally:
        _sys.setdlopenflags(flags)


def _use_building_environment():
    here = _os.path.dirname(_os.path.abspath(__file__))
    with open(_os.path.join(here, "{record}"), encoding="utf-8") as stream:
        record = _json.load(stream)
    paths = []
    if _sys.platform.startswith("linux") and _embedded():
        _make_libpython_global()
        same_interpreter = _sys.version.split()[0] == record["python_version"]
        if same_interpreter and _os.path.dirname(_os.__file__) not in record["stdlib"]:
            paths += record["stdlib"]  # libpython took another Python's standard library
    if _missing(record["requires"]) and list(_sys.version_info[:2]) == record["python_version_info"][:2]:
        paths += record["site_packages"]
    paths = [path for path in paths if _os.path.isdir(path) and path not in _sys.path]
    position = _sys.path.index(here) + 1 if here in _sys.path else 0
    _sys.path[position:position] = paths
    missing = _missing(record["requires"])
    if missing:
        raise ImportError(
            f"this FMU needs the Python packages {{', '.join(missing)}}, which the host's Python "
            f"{{_sys.version.split()[0]}} (prefix {{_sys.prefix}}) cannot import; the environment that "
            f"built it (Python {{record['python_version']}}, site-packages "
            f"{{', '.join(record['site_packages'])}}) is not usable here: start the host with PYTHONPATH "
            "set to the site-packages of an environment that has them (see {record})"
        )


_use_building_environment()
'''


def python_environment_record(requires: list[str]) -> dict:
    """What an FMU built in this process expects of the Python that runs it (written to its resources)."""
    paths = sysconfig.get_paths()
    site_packages = list(dict.fromkeys([paths["purelib"], paths["platlib"]]))
    packages = {}
    for name in [*requires, "pythonfmu"]:
        try:
            packages[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            packages[name] = None
    library = shared_libpython()
    return {
        "about": "The Python environment that built this FMU (crane-cosim build.py; docs/cross-tool.md). "
        "A host that embeds Python loads libpython (linked, with the folder of 'libpython' as run "
        "path); when a module of 'requires' cannot be imported, the FMU puts 'stdlib' (if this "
        "interpreter found another standard library) and 'site_packages' on sys.path.",
        "implementation": sys.implementation.name,
        "python_version": platform.python_version(),
        "python_version_info": list(sys.version_info[:3]),
        "prefix": sys.prefix,
        "base_prefix": sys.base_prefix,
        "site_packages": site_packages,
        "stdlib": standard_library_paths(),
        "libpython": None if library is None else str(library),
        "requires": requires,
        "packages": packages,
        "platform": f"{sys.platform}-{platform.machine()}",
    }


def standard_library_paths() -> list[str]:
    """The folders of the building interpreter's standard library (pure Python and extension modules): the
    entries of ``sys.path`` inside its installation, site-packages excepted."""
    bases = tuple(dict.fromkeys([sys.base_prefix, sys.base_exec_prefix]))
    folders = []
    for entry in sys.path:
        inside = any(entry == base or entry.startswith(base + os.sep) for base in bases)
        if inside and "-packages" not in Path(entry).name and Path(entry).is_dir():
            folders.append(entry)
    return list(dict.fromkeys(folders))


def shared_libpython() -> Path | None:
    """The building interpreter's shared libpython, or None for an interpreter built without one."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    library = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("INSTSONAME") or "")
    return library if library.is_file() else None


def required_modules(entries: dict[str, bytes]) -> list[str]:
    """The top-level modules the FMU's Python sources import that neither it nor the standard library has."""
    bundled = {Path(name).parts[1].removesuffix(".py") for name in entries if name.startswith("resources/")}
    modules = set()
    for name, data in entries.items():
        if not (name.startswith("resources/") and name.endswith(".py")) or name.startswith(
            "resources/pythonfmu/"
        ):
            continue
        for node in ast.walk(ast.parse(data, filename=name)):
            if isinstance(node, ast.Import):
                modules.update(alias.name.partition(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules.add(node.module.partition(".")[0])
    return sorted(modules - bundled - set(sys.stdlib_module_names) - {"__future__"})


def bind_to_python_environment(entries: dict[str, bytes]) -> None:
    """Link libpython into the FMU's Linux library and add the environment record and its import hook."""
    module = entries["resources/slavemodule.txt"].decode("utf-8").strip()
    hook = f"{module}_environment"
    requires = required_modules(entries)
    record = python_environment_record(requires)
    entries[f"resources/{hook}.json"] = (json.dumps(record, indent=2, sort_keys=True) + "\n").encode("utf-8")
    entries[f"resources/{hook}.py"] = ENVIRONMENT_HOOK.format(record=f"{hook}.json").encode("utf-8")
    script = f"resources/{module}.py"
    entries[script] = import_first(entries[script].decode("utf-8"), hook).encode("utf-8")
    library = shared_libpython()
    if library is not None:
        for name in [n for n in entries if n.startswith("binaries/linux64/") and n.endswith(".so")]:
            entries[name] = link_libpython(entries[name], library)


def import_first(source: str, module: str) -> str:
    """``source`` with ``import module`` as its first statement after the docstring and __future__ imports.

    The import goes on the line of the statement it follows (after a ``;``), so that every line of the script
    keeps its number in tracebacks.
    """
    body = ast.parse(source).body
    anchor = None
    for statement in body:
        is_docstring = (
            statement is body[0]
            and isinstance(statement, ast.Expr)
            and isinstance(statement.value, ast.Constant)
            and isinstance(statement.value.value, str)
        )
        if is_docstring or (isinstance(statement, ast.ImportFrom) and statement.module == "__future__"):
            anchor = statement
        else:
            break
    lines = source.splitlines(keepends=True)
    if anchor is None:
        return f"import {module}; " + source
    row = anchor.end_lineno - 1
    line = lines[row].encode("utf-8")  # ast's offsets count UTF-8 bytes
    column = anchor.end_col_offset
    lines[row] = (line[:column] + f"; import {module}".encode() + line[column:]).decode("utf-8")
    return "".join(lines)


def link_libpython(library: bytes, libpython: Path) -> bytes:
    """``library`` (an ELF shared object) needing ``libpython``, with the folder of that as its run path."""
    patchelf = shutil.which(
        "patchelf", path=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"
    )
    if patchelf is None:
        raise RuntimeError("patchelf is needed to link libpython into the FMUs: pip install patchelf")
    with tempfile.TemporaryDirectory(prefix="crane-patchelf-") as scratch:
        path = Path(scratch) / "library.so"
        path.write_bytes(library)
        subprocess.run(
            [patchelf, "--add-needed", libpython.name, "--set-rpath", str(libpython.parent), str(path)],
            check=True,
            capture_output=True,
        )
        return path.read_bytes()


def validate(fmu: Path) -> list[str]:
    """The problems ``fmpy validate`` reports for ``fmu`` (empty when it is valid)."""
    from fmpy.validation import validate_fmu

    return list(validate_fmu(str(fmu)))


def build_examples(destination: Path) -> list[Path]:
    folder = ROOT / "examples" / "oscillator"
    plant = build_fmu(folder / "oscillator_plant.py", [], destination)
    controller = build_fmu(folder / "pd_controller.py", [], destination)
    ssd = system_structure_xml(
        "oscillator",
        {"controller": f"resources/{controller.name}", "plant": f"resources/{plant.name}"},
        OSCILLATOR_CONNECTIONS,
        parameters={"controller": {"position_reference": 0.05}},
        stop_time=5.0,
        connectors={"controller": connectors_of_fmu(controller), "plant": connectors_of_fmu(plant)},
    )
    ssp = write_ssp(
        destination / "oscillator.ssp",
        ssd,
        {f"resources/{plant.name}": plant, f"resources/{controller.name}": controller},
    )
    return [plant, controller, ssp]


def crane_start_values(boom_angle: float = START_BOOM_ANGLE) -> dict[str, dict[str, float | int]]:
    """Parameter values that start the crane at rest in equilibrium at ``boom_angle`` [rad].

    The hydraulics start at rest with the cylinder force that holds the boom there (mechanics' static
    balance, friction free at rest: 23.37 kN, 70.8 bar on the piston at -0.3 rad), the mechanics at rest with
    the spring at its static deflection. Computed here from the mechanics package at build time, so that the
    system file itself starts in equilibrium in any master.
    """
    sys.path.insert(0, str(ROOT / "fmus" / "mechanics"))
    from crane_mechanics import BoomParameters, static_cylinder_force

    return {
        "hydraulics": {
            "initialization_mode": 1,
            "initial_cylinder_force": static_cylinder_force(boom_angle, BoomParameters()),
        },
        "mechanics": {"initial_boom_angle": boom_angle},
        # The operator's active-holding request (the thesis' AHI) is an input nothing in the system feeds.
        "controller": {"active_holding": True},
    }


def build_crane_ssp(
    fmu_folder: Path, destination: Path, parameters: dict[str, bool | int | float | str] | None = None
) -> Path | None:
    """``build/crane.ssp`` from the three crane FMUs in ``fmu_folder`` (None if one is missing).

    ``parameters`` ("component.variable" -> value) are bound in the SSD beside the start values, so that
    other tools run the same configuration (the cross-tool tests bind a scenario's parameters this way).
    """
    fmus = {name: fmu_folder / f"{model}.fmu" for name, model in CRANE_COMPONENTS.items()}
    if not all(path.is_file() for path in fmus.values()):
        return None
    bindings = crane_start_values()
    for key, value in (parameters or {}).items():
        component, _, variable = key.partition(".")
        bindings.setdefault(component, {})[variable] = value
    ssd = system_structure_xml(
        "crane",
        {name: f"resources/{path.name}" for name, path in fmus.items()},
        CRANE_CONNECTIONS,
        parameters=bindings,
        connectors={name: connectors_of_fmu(path) for name, path in fmus.items()},
    )
    return write_ssp(destination, ssd, {f"resources/{path.name}": path for path in fmus.values()})


# ----------------------------------------------------------------------------------------------------------
# FMI cross-check files (https://github.com/modelica/fmi-cross-check): recorded in a process of their own
# ----------------------------------------------------------------------------------------------------------
def write_cross_check_files(out: Path) -> list[Path]:
    """Record the cross-check files of every FMU of ``CROSS_CHECK`` found in ``out/fmus``.

    One co-simulation of ``out/crane.ssp`` with the scenario's parameters, step and coupling (one more for
    each FMU that replaces a component) records, at every step, the values each FMU's inputs had during that
    step (read back from the FMU) and its reference outputs. This loads Python FMUs: call it in a process
    that builds none afterwards (``python build.py --cross-check``).
    """
    from fmpy import read_model_description

    from crane_scenarios.scenario import load_scenario
    from master import load_system_structure, simulate

    scenario = load_scenario(CROSS_CHECK_SCENARIO)
    system = out / "crane.ssp"
    structure = load_system_structure(system)
    runs: dict[tuple[tuple[str, str], ...], list[str]] = {}
    for model, spec in CROSS_CHECK.items():
        fmu = out / "fmus" / f"{model}.fmu"
        if fmu.is_file():
            own = CRANE_COMPONENTS.get(spec.component) == model
            runs.setdefault(() if own else ((spec.component, str(fmu)),), []).append(model)
    written = []
    for replacement, models in runs.items():
        descriptions = {m: read_model_description(str(out / "fmus" / f"{m}.fmu")) for m in models}
        inputs = {m: [v for v in descriptions[m].modelVariables if v.causality == "input"] for m in models}
        record = []
        for model in models:
            component = CROSS_CHECK[model].component
            record += [f"{component}.{v.name}" for v in inputs[model]]
            record += [f"{component}.{name}" for name in CROSS_CHECK[model].outputs]
        step = scenario.step_size
        span = max(CROSS_CHECK[m].stop_time for m in models)
        result = simulate(
            system,
            stop_time=span + step,  # one step more: the inputs at the stop time are those of the next step
            step_size=step,
            coupling=scenario.coupling,
            fmu=dict(replacement),
            parameters=scenario.parameters,
            record=list(dict.fromkeys(record)),
            progress=False,
        )
        if result.status != "completed":
            raise RuntimeError(f"the cross-check recording run failed: {result.summary['error']}")
        for model in models:
            spec = CROSS_CHECK[model]
            variables = {v.name: v for v in descriptions[model].modelVariables}
            start_values = {
                name: value.value
                for name, value in structure.component(spec.component).parameters.items()
                if variables.get(name) is not None and variables[name].causality == "parameter"
            }
            for key, value in scenario.parameters.items():
                component, _, name = key.partition(".")
                if (
                    component == spec.component
                    and name in variables
                    and variables[name].causality == "parameter"
                ):
                    start_values[name] = value
            written += write_cross_check_model(
                out / "cross-check" / model,
                model,
                spec,
                result,
                inputs[model],
                [variables[name] for name in spec.outputs],
                start_values,
                descriptions[model].guid,
                scenario,
            )
    return written


def write_cross_check_model(folder, model, spec, result, inputs, outputs, start_values, guid, scenario):
    """``<model>_in.csv``, ``_ref.csv``, ``_ref.opt``, ``_start.ssv`` and ``README.md`` in ``folder``."""
    step = scenario.step_size
    steps = round(spec.stop_time / step)
    every = round(CROSS_CHECK_OUTPUT_INTERVAL / step)
    if steps % every or abs(steps * step - spec.stop_time) > 1e-9 * spec.stop_time:
        raise ValueError(
            f"{model}: the stop time {spec.stop_time} s is not a whole number of output intervals"
        )
    time = result.column("time")

    def text(variable, value: float) -> str:
        return repr(float(value)) if variable.type == "Real" else str(int(value))

    def csv_lines(header: list[str], rows) -> str:
        return "\n".join([",".join(f'"{name}"' for name in header), *rows]) + "\n"

    # Inputs: the value an input had during the step from t_k is what the FMU returned for it after that
    # step (row k + 1). A discrete input that changes at t_k gets two rows at t_k, before and after.
    columns = [result.column(f"{spec.component}.{v.name}") for v in inputs]
    discrete = [i for i, v in enumerate(inputs) if v.type != "Real"]
    rows = []
    for k in range(steps + 1):
        values = [text(v, column[k + 1]) for v, column in zip(inputs, columns, strict=True)]
        if k and any(columns[i][k + 1] != columns[i][k] for i in discrete):
            before = list(values)
            for i in discrete:
                before[i] = text(inputs[i], columns[i][k])
            rows.append(",".join([repr(float(time[k])), *before]))
        rows.append(",".join([repr(float(time[k])), *values]))
    files = {}
    if inputs:
        files[f"{model}_in.csv"] = csv_lines(["time", *(v.name for v in inputs)], rows)
    references = [result.column(f"{spec.component}.{v.name}") for v in outputs]
    files[f"{model}_ref.csv"] = csv_lines(
        ["time", *(v.name for v in outputs)],
        (
            ",".join(
                [repr(float(time[k])), *(text(v, c[k]) for v, c in zip(outputs, references, strict=True))]
            )
            for k in range(0, steps + 1, every)
        ),
    )
    files[f"{model}_ref.opt"] = "".join(
        f"{key}, {value!r}\n"
        for key, value in [
            ("StartTime", 0.0),
            ("StopTime", float(spec.stop_time)),
            ("StepSize", float(step)),
            ("RelTol", CROSS_CHECK_RELATIVE_TOLERANCE),
            ("OutputIntervalLength", CROSS_CHECK_OUTPUT_INTERVAL),
        ]
    )
    files[f"{model}_start.ssv"] = parameter_values_xml(f"{model} start values", start_values)
    files["README.md"] = cross_check_readme(model, spec, scenario, start_values, guid, inputs)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, content in files.items():
        data = content.encode("utf-8")
        if name.endswith(".csv") and len(data) > CROSS_CHECK_CSV_LIMIT:
            raise ValueError(
                f"{folder / name} would hold {len(data)} bytes, more than the cross-check rules' "
                f"{CROSS_CHECK_CSV_LIMIT}: shorten CROSS_CHECK[{model!r}].stop_time in build.py"
            )
        (folder / name).write_bytes(data)
        written.append(folder / name)
    return written


def parameter_values_xml(name: str, values: dict[str, bool | int | float | str]) -> str:
    """An SSP 1.0 parameter values file (``.ssv``) with ``values``."""
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
        f'version="1.0" name={quoteattr(name)}>',
        "  <ssv:Parameters>",
    ]
    for variable, value in values.items():
        if isinstance(value, bool):
            typed = f'<ssv:Boolean value="{"true" if value else "false"}"/>'
        elif isinstance(value, int):
            typed = f'<ssv:Integer value="{value}"/>'
        elif isinstance(value, float):
            typed = f'<ssv:Real value="{value!r}"/>'
        else:
            typed = f"<ssv:String value={quoteattr(str(value))}/>"
        lines.append(f"    <ssv:Parameter name={quoteattr(variable)}>{typed}</ssv:Parameter>")
    lines += ["  </ssv:Parameters>", "</ssv:ParameterSet>"]
    return "\n".join(lines) + "\n"


def cross_check_readme(model, spec, scenario, start_values, guid, inputs) -> str:
    values = "\n".join(f"| `{name}` | `{value!r}` |" for name, value in start_values.items())
    twice = (
        " A discrete input that changes has two rows at that time, before and after."
        if any(v.type != "Real" for v in inputs)
        else ""
    )
    return f"""# {model}: FMI cross-check files

Made by crane-cosim's `build.py` for `build/fmus/{model}.fmu` (GUID `{guid}`), an FMI 2.0
co-simulation FMU built with pythonfmu 0.7. It runs in a Python 3.11 with numpy, scipy and numba; see
docs/cross-tool.md for hosts that are not Python programs.

- `{model}_in.csv`: the value each input had during each communication step of a co-simulation of
  `build/crane.ssp` with the `{scenario.name}` scenario ({scenario.coupling}, steps of {scenario.step_size} s,
  0 to {spec.stop_time} s), read back from the FMU in the place of the `{spec.component}` component. The
  inputs are held over each step: an importer that steps at StepSize gets exactly these values.{twice}
- `{model}_ref.csv`: the FMU's outputs in that co-simulation, every {CROSS_CHECK_OUTPUT_INTERVAL} s.
- `{model}_ref.opt`: the experiment; RelTol is not used by this fixed-step FMU.
- `{model}_start.ssv`: the start values that the system file and the scenario bind (SSP 1.0 parameter
  values). **Set them before initialisation**: with the FMU's defaults it computes something else.

| parameter | value |
|---|---|
{values}

`tests/cross_tool/test_cross_check.py` replays the FMU alone with `fmpy.simulate_fmu`, these inputs and
start values, and checks the result against `{model}_ref.csv` with `fmpy.util.validate_result` and value
by value.
"""


def record_cross_check_files(out: Path) -> int:
    """Run ``build.py --cross-check`` in a new process (this one has built FMUs and must not load them)."""
    process = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--cross-check", "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    sys.stdout.write(process.stdout)
    sys.stderr.write(process.stderr)
    return process.returncode


def cross_check_main(out: Path) -> int:
    """``build.py --cross-check``: write the files, then end the process without Python's exit cleanup
    (pythonfmu can abort it after FMUs were loaded, docs/master.md)."""
    code = 0
    try:
        for path in write_cross_check_files(out):
            print(f"built {path.relative_to(out.parent) if out.parent in path.parents else path}")
    except Exception as error:
        print(f"error: the FMI cross-check files were not written: {error}", file=sys.stderr)
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", action="append", help="build only this FMU folder (repeatable)")
    parser.add_argument("--out", default=str(BUILD), help="output folder (default build/)")
    parser.add_argument(
        "--cross-check",
        action="store_true",
        help="only write OUT/cross-check/ from the FMUs and crane.ssp already in OUT (loads the FMUs)",
    )
    arguments = parser.parse_args(argv)
    out = Path(arguments.out)
    if arguments.cross_check:
        return cross_check_main(out)
    sources = crane_fmu_sources()
    unknown = sorted(set(arguments.only or []) - set(sources))
    if unknown:
        print(
            f"error: no FMU folder fmus/{unknown[0]} with crane_{unknown[0]}_fmu.py "
            f"(known: {', '.join(sources) or 'none'})",
            file=sys.stderr,
        )
        return 2
    built = []
    for name, (script, project_files) in sources.items():
        if arguments.only and name not in arguments.only:
            continue
        built.append(build_fmu(script, project_files, out / "fmus"))
    if not arguments.only:
        built += build_examples(out / "examples")
        crane = build_crane_ssp(out / "fmus", out / "crane.ssp")
        if crane is not None:
            built.append(crane)
    failed = False
    for path in built:
        problems = validate(path) if path.suffix == ".fmu" else []
        print(
            f"built {path.relative_to(out.parent) if out.parent in path.parents else path}"
            + ("" if not problems else "  INVALID: " + "; ".join(problems))
        )
        failed = failed or bool(problems)
    if any(p.name == "crane.ssp" for p in built) and not failed:
        failed = record_cross_check_files(out) != 0
    if not any(p.name == "crane.ssp" for p in built) and not arguments.only:
        missing = [n for n in CRANE_COMPONENTS if n not in sources]
        print(f"build/crane.ssp not written yet: the crane FMUs {', '.join(missing)} do not exist yet")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

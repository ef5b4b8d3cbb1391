"""Binding an FMU to the Python environment that builds it, for hosts that are not Python programs.

pythonfmu's Linux library calls the Python C API but does not link libpython: inside a Python host the
symbols come from the host's interpreter; a C or C++ host (the ecos and cosim command lines, OMSimulator,
Simulink, Dymola) fails to load it. Each FMU therefore gets libpython as a dependency of its library (with the
building interpreter's library folder as its run path; the loader falls back to its usual search when that
folder does not exist), a record of the building environment in its resources
(``<slave module>_environment.json``) and a module that the slave script imports first
(``<slave module>_environment.py``, a copy of ``fmu_environment_hook.py``), which sets such an interpreter up
from that record (docs/cross-tool.md).
"""

from __future__ import annotations

import ast
import importlib.metadata
import json
import os
import platform
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

# The loader module copied into each FMU, with ``{record}`` replaced by the name of the FMU's environment
# record (the module runs inside the FMU, never in the build).
ENVIRONMENT_HOOK_FILE = Path(__file__).resolve().with_name("fmu_environment_hook.py")
RECORD_PLACEHOLDER = "{record}"


def environment_hook(record: str) -> str:
    """The source of the loader module for an FMU whose environment record is ``resources/<record>``."""
    return ENVIRONMENT_HOOK_FILE.read_bytes().decode("utf-8").replace(RECORD_PLACEHOLDER, record)


# The slave packages: each FMU bundles its own (resources/pythonfmu/ or resources/pythonfmu3/). A crane FMU
# also holds the other edition's boundary module (fmu_fmi2.py, fmu_fmi3.py: one package content serves both
# editions in one process), which imports the other slave package but is never imported by this FMU.
SLAVE_PACKAGES = ("pythonfmu", "pythonfmu3")
LINUX_BINARIES = ("binaries/linux64/", "binaries/x86_64-linux/")  # the Linux library's folder: FMI 2.0, 3.0


def python_environment_record(requires: list[str], slave_package: str = "pythonfmu") -> dict:
    """What an FMU built in this process expects of the Python that runs it (written to its resources)."""
    paths = sysconfig.get_paths()
    site_packages = list(dict.fromkeys([paths["purelib"], paths["platlib"]]))
    packages = {}
    for name in [*requires, slave_package]:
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
        python_source = name.startswith("resources/") and name.endswith(".py")
        if not python_source or Path(name).parts[1] in SLAVE_PACKAGES:
            continue
        for node in ast.walk(ast.parse(data, filename=name)):
            if isinstance(node, ast.Import):
                modules.update(alias.name.partition(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules.add(node.module.partition(".")[0])
    return sorted(modules - bundled - set(sys.stdlib_module_names) - {"__future__", *SLAVE_PACKAGES})


def bind_to_python_environment(entries: dict[str, bytes]) -> None:
    """Link libpython into the FMU's Linux library and add the environment record and its import hook."""
    module = entries["resources/slavemodule.txt"].decode("utf-8").strip()
    hook = f"{module}_environment"
    requires = required_modules(entries)
    fmi3 = any(name.startswith("resources/pythonfmu3/") for name in entries)
    slave_package = "pythonfmu3" if fmi3 else "pythonfmu"
    record = python_environment_record(requires, slave_package)
    entries[f"resources/{hook}.json"] = (json.dumps(record, indent=2, sort_keys=True) + "\n").encode("utf-8")
    entries[f"resources/{hook}.py"] = environment_hook(f"{hook}.json").encode("utf-8")
    script = f"resources/{module}.py"
    entries[script] = import_first(entries[script].decode("utf-8"), hook).encode("utf-8")
    library = shared_libpython()
    if library is not None:
        for name in [n for n in entries if n.startswith(LINUX_BINARIES) and n.endswith(".so")]:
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

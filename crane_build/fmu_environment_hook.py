"""Added by crane-cosim's build.py: where this FMU finds the Python it was built with.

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
            mapped = {line.split(None, 5)[-1].strip() for line in stream if "libpython" in line}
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
            f"this FMU needs the Python packages {', '.join(missing)}, which the host's Python "
            f"{_sys.version.split()[0]} (prefix {_sys.prefix}) cannot import; the environment that "
            f"built it (Python {record['python_version']}, site-packages "
            f"{', '.join(record['site_packages'])}) is not usable here: start the host with PYTHONPATH "
            "set to the site-packages of an environment that has them (see {record})"
        )


_use_building_environment()

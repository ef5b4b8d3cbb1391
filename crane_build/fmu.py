"""Building one FMU with pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0), reproducibly, and checking it with fmpy.

A crane FMU's class (``fmus/<name>/crane_<name>_fmu.py``) knows no FMI version (``fmu_support.CraneFmu``):
for each edition the build writes a slave script of a few lines beside it, ``crane_<name>_fmi2.py`` or
``crane_<name>_fmi3.py``, whose class puts the model, the edition and the slave class together (for
example ``class CraneHydraulics(Model, Fmi3Edition, Fmi3Slave)``), and bundles the model script with the
FMU. A plain pythonfmu or pythonfmu3 script (the oscillator example, the test FMUs) is built as it is.

pythonfmu writes the archive with the build's timestamps, a generation date and a random GUID. Every FMU is
rewritten here so that the same sources give the same bytes: entries sorted, fixed timestamps and
permissions, no generation date, and a GUID derived from the content. The rewrite also binds the FMU to the
Python environment that builds it (``crane_build.python_environment``): the same sources built in the same
environment still give the same bytes; another environment gives another FMU (docs/cross-tool.md).
"""

from __future__ import annotations

import ast
import hashlib
import re
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path

from crane_build import ROOT
from crane_build.python_environment import LINUX_BINARIES, bind_to_python_environment
from master.ssp_writer import FIXED_ZIP_TIME


def crane_fmu_sources() -> dict[str, tuple[Path, list[Path]]]:
    """Each crane FMU folder with its slave script and the project files bundled with it."""
    sources = {}
    for folder in sorted((ROOT / "fmus").iterdir()):
        script = folder / f"crane_{folder.name}_fmu.py"
        if script.is_file():
            sources[folder.name] = (script, [folder / f"crane_{folder.name}"])
    return sources


FMI_VERSIONS = ("2.0", "3.0")
# per FMI version: the edition's tag (file names), its boundary class, the slave's package and class
_EDITIONS = {
    "2.0": ("fmi2", "Fmi2Edition", "pythonfmu", "Fmi2Slave"),
    "3.0": ("fmi3", "Fmi3Edition", "pythonfmu3", "Fmi3Slave"),
}


def build_fmu(script: Path, project_files: list[Path], destination: Path, fmi_version: str = "2.0") -> Path:
    """Build one FMU into ``destination`` and make it reproducible; return its path.

    ``script`` is a crane FMU's model script (a ``CraneFmu`` class: built as the ``fmi_version`` edition)
    or a plain pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) slave script (built as it is).
    """
    if fmi_version not in _EDITIONS:
        raise ValueError(f"fmi_version = {fmi_version!r}; allowed: {', '.join(FMI_VERSIONS)}")
    destination.mkdir(parents=True, exist_ok=True)
    tree = ast.parse(script.read_text(encoding="utf-8"))
    with tempfile.TemporaryDirectory(prefix="crane-build-") as scratch:
        model = _crane_model(tree, script)
        if model is None:
            slave_script, files = script, list(project_files)
            fmi_version = "3.0" if _EDITIONS["3.0"][3] in _base_names(tree) else "2.0"
        else:
            slave_script = Path(scratch) / "script" / edition_script_name(script, fmi_version)
            slave_script.parent.mkdir()
            slave_script.write_text(edition_script(script, *model, fmi_version), encoding="utf-8")
            files = [*project_files, script]
            if str(script.parent) not in sys.path:  # the slave script imports the model script and package
                sys.path.insert(0, str(script.parent))
        built = _builder(fmi_version).build_FMU(slave_script, dest=Path(scratch) / "fmu", project_files=files)
        target = destination / Path(built).name
        make_reproducible(Path(built), target)
    return target


def _builder(fmi_version: str):
    if fmi_version == "3.0":
        from pythonfmu3.builder import FmuBuilder
    else:
        from pythonfmu.builder import FmuBuilder
    return FmuBuilder


def _base_names(tree: ast.Module) -> set[str]:
    """The names of the base classes of the classes a script (parsed: ``tree``) defines."""
    return {
        base.id
        for node in tree.body
        if isinstance(node, ast.ClassDef)
        for base in node.bases
        if isinstance(base, ast.Name)
    }


def _crane_model(tree: ast.Module, script: Path) -> tuple[str, str] | None:
    """The model class and the package of ``fmu_support`` of a crane model script (parsed: ``tree``), or
    None for a slave script (one whose classes do not derive from ``CraneFmu`` directly)."""
    package = next(
        (
            node.module.rpartition(".")[0]
            for node in tree.body
            if isinstance(node, ast.ImportFrom) and node.module and node.module.endswith(".fmu_support")
        ),
        None,
    )
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and any(
            isinstance(base, ast.Name) and base.id == "CraneFmu" for base in node.bases
        ):
            if package is None:
                raise ValueError(f"{script}: {node.name} derives from CraneFmu but no package's fmu_support")
            return node.name, package
    return None


# pythonfmu 0.7's loader runs the slave script again at each instantiation and then releases one reference
# to the module's namespace that it never took: a script whose classes define no function (a function holds
# a reference to its module's namespace) loses its namespace at the second instantiation ("module has no
# attribute ..."). The edition's class therefore defines its __init__ in the script.
_LOADER_NOTE = "# defined here, not inherited: see crane_build/fmu.py (_LOADER_NOTE)"


def edition_script_name(model_script: Path, fmi_version: str) -> str:
    """``crane_hydraulics_fmu.py`` -> ``crane_hydraulics_fmi2.py`` or ``crane_hydraulics_fmi3.py``."""
    return f"{model_script.stem.removesuffix('_fmu')}_{_EDITIONS[fmi_version][0]}.py"


def edition_script(model_script: Path, model: str, package: str, fmi_version: str) -> str:
    """The slave script of one edition of the crane FMU class ``model`` (in ``model_script``)."""
    tag, edition, slave_package, slave = _EDITIONS[fmi_version]
    return (
        f'"""{model}, FMI {fmi_version} edition: the class of {model_script.name} on {slave_package}\'s '
        f"{slave}.\n\n"
        f"Written by crane-cosim's build (crane_build/fmu.py). The model is {model_script.name},\n"
        f"the boundary {package}/fmu_support.py and {package}/fmu_{tag}.py.\n"
        '"""\n\n'
        f"from {slave_package} import {slave}\n\n"
        f"from {package}.fmu_{tag} import {edition}\n"
        f"from {model_script.stem} import {model} as Model\n\n\n"
        f"class {model}(Model, {edition}, {slave}):\n"
        f'    """{model} as an FMI {fmi_version} co-simulation FMU."""\n\n'
        "    def __init__(self, **kwargs):\n"
        f"        {_LOADER_NOTE}\n"
        "        super().__init__(**kwargs)\n"
    )


def make_reproducible(source: Path, target: Path) -> None:
    """Rewrite an FMU with sorted entries, fixed times and modes, no date, and a content-derived GUID."""
    with zipfile.ZipFile(source) as archive:
        entries = {name: archive.read(name) for name in archive.namelist() if not name.endswith("/")}
    if not any(name.startswith(LINUX_BINARIES) for name in entries):
        raise RuntimeError(
            f"{source.name} has no Linux binary: pythonfmu was imported from an FMU's resources folder "
            "(a process that has loaded Python FMUs shares their modules); build in a fresh process"
        )
    bind_to_python_environment(entries)
    description = entries.pop("modelDescription.xml").decode("utf-8")
    description = re.sub(r'\s+generationDateAndTime="[^"]*"', "", description)
    # FMI 2.0's guid, FMI 3.0's instantiationToken
    token = "instantiationToken" if 'fmiVersion="3.0"' in description else "guid"
    description = re.sub(rf'{token}="[^"]*"', f'{token}="{{GUID}}"', description, count=1)
    digest = hashlib.sha256(description.encode("utf-8"))
    for name in sorted(entries):
        digest.update(name.encode("utf-8"))
        digest.update(entries[name])
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_OID, digest.hexdigest())) + "}"
    description = description.replace(f'{token}="{{GUID}}"', f'{token}="{guid}"')
    entries["modelDescription.xml"] = description.encode("utf-8")
    temporary = target.with_name(f".{target.name}.tmp")
    with zipfile.ZipFile(temporary, "w") as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=FIXED_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            archive.writestr(info, entries[name])
    temporary.replace(target)


def validate(fmu: Path) -> list[str]:
    """The problems ``fmpy validate`` reports for ``fmu`` (empty when it is valid)."""
    from fmpy.validation import validate_fmu

    return list(validate_fmu(str(fmu)))

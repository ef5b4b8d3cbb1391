"""Building one FMU with pythonfmu, reproducibly, and checking it with fmpy.

pythonfmu writes the archive with the build's timestamps, a generation date and a random GUID. Every FMU is
rewritten here so that the same sources give the same bytes: entries sorted, fixed timestamps and
permissions, no generation date, and a GUID derived from the content. The rewrite also binds the FMU to the
Python environment that builds it (``crane_build.python_environment``): the same sources built in the same
environment still give the same bytes; another environment gives another FMU (docs/cross-tool.md).
"""

from __future__ import annotations

import hashlib
import re
import tempfile
import uuid
import zipfile
from pathlib import Path

from crane_build import ROOT
from crane_build.python_environment import bind_to_python_environment
from master.ssp_writer import FIXED_ZIP_TIME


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


def validate(fmu: Path) -> list[str]:
    """The problems ``fmpy validate`` reports for ``fmu`` (empty when it is valid)."""
    from fmpy.validation import validate_fmu

    return list(validate_fmu(str(fmu)))

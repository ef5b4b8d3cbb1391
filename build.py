"""Build the FMUs and the crane system file.

    python build.py            # every FMU under fmus/, the examples, and build/crane.ssp
    python build.py --only mechanics

* Each ``fmus/<name>/crane_<name>_fmu.py`` is built with pythonfmu, together with its package
  ``fmus/<name>/crane_<name>/``, into ``build/fmus/<ModelName>.fmu``.
* The example FMUs of ``examples/oscillator`` (plain pythonfmu FMUs, used by the README's first run and by
  the tests) go to ``build/examples/`` with their system ``build/examples/oscillator.ssp``.
* Once the three crane FMUs exist, ``build/crane.ssp`` holds them with every connection of the interface
  contract (docs/interfaces.md).

Every FMU is rewritten after pythonfmu so that the same sources give the same bytes: entries sorted, fixed
timestamps and permissions, no generation date, and a GUID derived from the content. Every FMU is checked
with ``fmpy.validation.validate_fmu``; a problem fails the build.
"""

from __future__ import annotations

import argparse
import hashlib
import re
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path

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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", action="append", help="build only this FMU folder (repeatable)")
    parser.add_argument("--out", default=str(BUILD), help="output folder (default build/)")
    arguments = parser.parse_args(argv)
    out = Path(arguments.out)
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
    if not any(p.name == "crane.ssp" for p in built) and not arguments.only:
        missing = [n for n in CRANE_COMPONENTS if n not in sources]
        print(f"build/crane.ssp not written yet: the crane FMUs {', '.join(missing)} do not exist yet")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

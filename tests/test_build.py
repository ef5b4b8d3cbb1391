"""build.py: every FMU it makes passes fmpy's validation, rebuilds byte for byte, and bundles modules whose
names no other FMU uses (all Python FMUs in one process share one ``sys.modules``)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu


@pytest.fixture(scope="module")
def built(build_script, tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("build")
    assert build_script.main(["--out", str(folder)]) == 0
    return {path.name: path for path in sorted(folder.rglob("*")) if path.suffix in (".fmu", ".ssp")}


def test_every_fmu_passes_fmpy_validate(built):
    fmus = [path for name, path in built.items() if name.endswith(".fmu")]
    assert {"OscillatorPlant.fmu", "PdController.fmu"} <= {p.name for p in fmus}
    for path in fmus:
        assert validate_fmu(str(path)) == [], path.name


def test_rebuilding_gives_identical_bytes(build_script, built, tmp_path):
    assert build_script.main(["--out", str(tmp_path)]) == 0
    again = {path.name: path for path in tmp_path.rglob("*") if path.suffix in (".fmu", ".ssp")}
    assert sorted(again) == sorted(built)
    for name, path in built.items():
        assert path.read_bytes() == again[name].read_bytes(), name


def test_bundled_module_names_are_unique_across_fmus(built):
    owners: dict[str, str] = {}
    for name, path in built.items():
        if not name.endswith(".fmu"):
            continue
        with zipfile.ZipFile(path) as archive:
            top_level = {Path(n).parts[1] for n in archive.namelist() if n.startswith("resources/")}
        # pythonfmu bundles its own package, the same version, into every FMU it builds.
        for module in top_level - {"pythonfmu", "slavemodule.txt"}:
            assert module not in owners, f"{module} is bundled by both {owners.get(module)} and {name}"
            owners[module] = name


def test_crane_system_has_every_contract_connection_when_the_fmus_exist(build_script, built):
    if "crane.ssp" not in built:
        missing = [c for c, model in build_script.CRANE_COMPONENTS.items() if f"{model}.fmu" not in built]
        assert missing, "all three crane FMUs were built but crane.ssp was not"
        pytest.skip(f"crane.ssp is written once all three crane FMUs exist; missing: {', '.join(missing)}")
    from master import load_system_structure

    structure = load_system_structure(built["crane.ssp"])
    assert [c.name for c in structure.components] == ["controller", "hydraulics", "mechanics"]
    pairs = {
        (f"{c.start_component}.{c.start_variable}", f"{c.end_component}.{c.end_variable}")
        for c in structure.connections
    }
    assert pairs == set(build_script.CRANE_CONNECTIONS)

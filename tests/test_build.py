"""build.py: every FMU it makes passes fmpy's validation, rebuilds byte for byte, and bundles modules whose
names no other FMU uses (all Python FMUs in one process share one ``sys.modules``); each FMU holds the
package's loader module (crane_build/fmu_environment_hook.py) as it is, and the command line builds the same
bytes as the package's functions."""

from __future__ import annotations

import ast
import zipfile
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

from tests.shared_run import run_build_script


def built_files(folder: Path) -> dict[str, Path]:
    """The FMUs and system files of a build.py output folder, by file name."""
    return {path.name: path for path in sorted(folder.rglob("*")) if path.suffix in (".fmu", ".ssp")}


@pytest.fixture(scope="module")
def built(project_build) -> dict[str, Path]:
    """What ``python build.py --out FOLDER`` made (tests/conftest.py's project_build)."""
    return built_files(project_build)


def test_every_fmu_passes_fmpy_validate(built):
    fmus = [path for name, path in built.items() if name.endswith(".fmu")]
    assert {"OscillatorPlant.fmu", "PdController.fmu"} <= {p.name for p in fmus}
    for path in fmus:
        assert validate_fmu(str(path)) == [], path.name


def test_rebuilding_gives_identical_bytes(built, tmp_path):
    run_build_script(tmp_path)
    again = built_files(tmp_path)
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


def test_each_fmu_holds_the_package_loader_module_imported_first(built):
    from crane_build.python_environment import ENVIRONMENT_HOOK_FILE, RECORD_PLACEHOLDER

    hook = ENVIRONMENT_HOOK_FILE.read_bytes().decode("utf-8")
    assert RECORD_PLACEHOLDER in hook
    compile(hook, str(ENVIRONMENT_HOOK_FILE), "exec")
    fmus = [path for name, path in built.items() if name.endswith(".fmu")]
    for path in fmus:
        with zipfile.ZipFile(path) as archive:
            module = archive.read("resources/slavemodule.txt").decode("utf-8").strip()
            loader = archive.read(f"resources/{module}_environment.py")
            script = archive.read(f"resources/{module}.py").decode("utf-8")
            assert f"resources/{module}_environment.json" in archive.namelist(), path.name
        # the file, byte for byte, with only the name of the FMU's environment record filled in
        expected = hook.replace(RECORD_PLACEHOLDER, f"{module}_environment.json").encode("utf-8")
        assert loader == expected, path.name
        body = ast.parse(script).body
        first = next(
            statement
            for statement in body
            if not (isinstance(statement, ast.ImportFrom) and statement.module == "__future__")
            and not (statement is body[0] and isinstance(statement, ast.Expr))
        )
        assert isinstance(first, ast.Import), path.name
        assert [alias.name for alias in first.names] == [f"{module}_environment"], path.name


def test_the_command_line_builds_what_the_package_builds(built, tmp_path):
    from crane_build.crane_system import build_crane_ssp
    from crane_build.examples import build_examples
    from crane_build.fmu import build_fmu, crane_fmu_sources

    made = [build_fmu(script, files, tmp_path / "fmus") for script, files in crane_fmu_sources().values()]
    made += build_examples(tmp_path / "examples")
    crane = build_crane_ssp(tmp_path / "fmus", tmp_path / "crane.ssp")
    made += [] if crane is None else [crane]
    assert sorted(path.name for path in made) == sorted(built)
    for path in made:
        assert path.read_bytes() == built[path.name].read_bytes(), path.name

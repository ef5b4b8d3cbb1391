"""The master refuses bad input with a clear message and exit code 2: never a traceback, never a hang.

The master's half of docs/reliability.md. Each damaged system file, FMU or option here is made from a real,
working one (the oscillator example of build.py, or the small test FMU in tests/robustness/fmus) by one
change, and must give a ``MasterError`` (exit code 2 on the command line) whose message names the file and,
where they exist, the component and the variable. Cases that tests/master already checks (a missing system
file, a bare .ssd that is malformed or fails the schema, an FMU given with --fmu that is no zip, connections
to a missing component or variable, of mismatched types, from an input or into an output, an input fed twice,
bad --set and --record) are not repeated here; docs/reliability.md lists them with their tests.

Algebraic loops: the master never iterates within a step, so a loop of direct feedthrough (declared in the
FMUs' ModelStructure) cannot make it hang or fail. Jacobi delays every connection by one step and has no
algebraic loop; Gauss-Seidel breaks the loop with a one-step delay where the order puts it, which changes
the results with the order, so it warns and names the loop and the delayed connection.
"""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path

import pytest
from lxml import etree

from master import MasterError, simulate
from master.cli import EXIT_BAD_INPUT, EXIT_OK
from master.ssp_writer import FIXED_ZIP_TIME, system_structure_xml
from tests.robustness.fresh_build import build_in_fresh_process

ROOT = Path(__file__).resolve().parent.parent.parent
TEST_FMUS = Path(__file__).resolve().parent / "fmus"
PLANT_MEMBER = "resources/OscillatorPlant.fmu"
CONTROLLER_MEMBER = "resources/PdController.fmu"


def declare_dependencies(fmu: Path, dependencies: dict[str, list[str]]) -> None:
    """Write ``dependencies`` (output -> the inputs it depends on directly) into the FMU's ModelStructure.

    pythonfmu 0.7 writes ``<Unknown index="..."/>`` without dependencies; this adds them to the Outputs and
    declares the outputs without a start value (``initial="calculated"``) as InitialUnknowns, as FMI 2.0
    asks.
    """
    with zipfile.ZipFile(fmu) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    root = etree.fromstring(entries["modelDescription.xml"])
    variables = root.findall("ModelVariables/ScalarVariable")
    index = {variable.get("name"): str(i + 1) for i, variable in enumerate(variables)}
    name_of = {value: key for key, value in index.items()}
    structure = root.find("ModelStructure")
    initial_unknowns = etree.SubElement(structure, "InitialUnknowns")
    for unknown in structure.findall("Outputs/Unknown"):
        output = name_of[unknown.get("index")]
        unknown.set("dependencies", " ".join(index[name] for name in dependencies[output]))
        if variables[int(unknown.get("index")) - 1].get("initial") == "calculated":
            etree.SubElement(initial_unknowns, "Unknown", index=unknown.get("index")).set(
                "dependencies", unknown.get("dependencies")
            )
    entries["modelDescription.xml"] = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    write_zip(fmu, entries)


def write_zip(path: Path, entries: dict[str, bytes], stored: tuple[str, ...] = ()) -> Path:
    """A zip archive of ``entries`` (deflated, except the names in ``stored``)."""
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in entries.items():
            info = zipfile.ZipInfo(name, date_time=FIXED_ZIP_TIME)
            info.compress_type = zipfile.ZIP_STORED if name in stored else zipfile.ZIP_DEFLATED
            archive.writestr(info, data)
    return path


def damage_member(archive_path: Path, member: str, how: str) -> None:
    """Damage the stored bytes of one member of a zip archive, in place.

    ``how``: ``deflate`` makes its compressed stream begin with a reserved block type (reading raises
    zlib.error); ``crc`` flips a byte in the middle of its data (reading raises BadZipFile, bad CRC-32).
    """
    with zipfile.ZipFile(archive_path) as archive:
        info = archive.getinfo(member)
    data = bytearray(archive_path.read_bytes())
    name_length = int.from_bytes(data[info.header_offset + 26 : info.header_offset + 28], "little")
    extra_length = int.from_bytes(data[info.header_offset + 28 : info.header_offset + 30], "little")
    start = info.header_offset + 30 + name_length + extra_length
    if how == "deflate":
        assert info.compress_type == zipfile.ZIP_DEFLATED
        data[start] = 0xFF  # BFINAL = 1, BTYPE = 11: "invalid block type"
    else:
        data[start + info.compress_size // 2] ^= 0xFF
    archive_path.write_bytes(bytes(data))


@pytest.fixture(scope="module")
def master_oscillator_parts(example_fmus: dict[str, Path]) -> dict[str, object]:
    """The oscillator example's SSD text and its two FMUs as bytes, to make damaged copies from."""
    with zipfile.ZipFile(example_fmus["ssp"]) as archive:
        return {
            "ssd": archive.read("SystemStructure.ssd").decode("utf-8"),
            PLANT_MEMBER: archive.read(PLANT_MEMBER),
            CONTROLLER_MEMBER: archive.read(CONTROLLER_MEMBER),
        }


@pytest.fixture(scope="module")
def master_feedthrough_fmu(example_fmus: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """MasterFeedthrough.fmu with its ModelStructure declaring y = f(u) and z independent of u.

    (It asks for ``example_fmus`` so that the suite's in-process build of the examples comes first, before
    any test of this module loads an FMU into the test process.)
    """
    (fmu,) = build_in_fresh_process(
        [TEST_FMUS / "master_feedthrough.py"], tmp_path_factory.mktemp("master-feedthrough")
    )
    declare_dependencies(fmu, {"y": ["u"], "z": []})
    return fmu


def oscillator_archive(folder: Path, parts: dict[str, object], **changes: str | bytes | None) -> Path:
    """An .ssp like the oscillator's, with members replaced (``ssd=text``, ``plant=bytes``) or left out."""
    entries = {"SystemStructure.ssd": parts["ssd"].encode("utf-8")}
    entries[PLANT_MEMBER] = parts[PLANT_MEMBER]
    entries[CONTROLLER_MEMBER] = parts[CONTROLLER_MEMBER]
    if "ssd" in changes:
        entries["SystemStructure.ssd"] = changes["ssd"].encode("utf-8")
    if "plant" in changes:
        if changes["plant"] is None:
            del entries[PLANT_MEMBER]
        else:
            entries[PLANT_MEMBER] = changes["plant"]
    return write_zip(folder / "oscillator.ssp", entries, stored=(PLANT_MEMBER,))


def with_model_description(fmu_bytes: bytes, change: Callable[[str], str | None]) -> bytes:
    """The FMU with its modelDescription.xml changed by ``change`` (None: removed)."""
    with zipfile.ZipFile(io.BytesIO(fmu_bytes)) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    text = change(entries.pop("modelDescription.xml").decode("utf-8"))
    if text is not None:
        entries["modelDescription.xml"] = text.encode("utf-8")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            archive.writestr(zipfile.ZipInfo(name, date_time=FIXED_ZIP_TIME), data)
    return buffer.getvalue()


FORCE_DECLARATION = 'name="force" valueReference="4" description="force [N]" causality="input">'


def make_damaged_system(kind: str, folder: Path, parts: dict[str, object]) -> Path:
    """The oscillator system with one defect of the given kind; see DAMAGED_SYSTEMS."""
    ssd = parts["ssd"]
    plant = parts[PLANT_MEMBER]
    if kind == "empty file":
        (folder / "oscillator.ssp").write_bytes(b"")
        return folder / "oscillator.ssp"
    if kind == "truncated archive":
        whole = oscillator_archive(folder, parts).read_bytes()
        (folder / "oscillator.ssp").write_bytes(whole[: len(whole) // 2])
        return folder / "oscillator.ssp"
    if kind == "zip without SystemStructure.ssd":
        return write_zip(folder / "oscillator.ssp", {PLANT_MEMBER: plant})
    if kind == "malformed SSD XML":
        return oscillator_archive(folder, parts, ssd=ssd[: ssd.index("<ssd:Connections>") + 30])
    if kind == "SSD failing the schema":
        return oscillator_archive(
            folder, parts, ssd=ssd.replace("<ssd:Connections>", "<ssd:Connectionz/><ssd:Connections>", 1)
        )
    if kind == "SSD stored damaged":
        path = oscillator_archive(folder, parts)
        damage_member(path, "SystemStructure.ssd", "deflate")
        return path
    if kind == "duplicate component names":
        return oscillator_archive(folder, parts, ssd=ssd.replace('name="controller"', 'name="plant"', 1))
    if kind == "connection to the system's own connector":
        return oscillator_archive(folder, parts, ssd=ssd.replace('startElement="plant" ', "", 1))
    if kind == "FMU missing from the archive":
        return oscillator_archive(folder, parts, plant=None)
    if kind == "FMU stored damaged in the archive":
        path = oscillator_archive(folder, parts)
        damage_member(path, PLANT_MEMBER, "crc")
        return path
    if kind == "FMU that is not a zip":
        return oscillator_archive(folder, parts, plant=b"MZ this is not an FMU")
    if kind == "FMU with a damaged member":
        damaged = folder / "damaged.fmu"
        damaged.write_bytes(plant)
        damage_member(damaged, "binaries/linux64/OscillatorPlant.so", "deflate")
        return oscillator_archive(folder, parts, plant=damaged.read_bytes())
    if kind == "FMU without modelDescription.xml":
        return oscillator_archive(folder, parts, plant=with_model_description(plant, lambda text: None))
    if kind == "malformed modelDescription.xml":
        return oscillator_archive(folder, parts, plant=with_model_description(plant, lambda text: text[:900]))
    if kind == "unknown variable type":
        change = lambda text: text.replace(  # noqa: E731
            FORCE_DECLARATION + '\n\t\t\t<Real start="0"/>',
            FORCE_DECLARATION + '\n\t\t\t<Complex start="0"/>',
        )
        return oscillator_archive(folder, parts, plant=with_model_description(plant, change))
    if kind == "unknown causality":
        change = lambda text: text.replace(FORCE_DECLARATION, FORCE_DECLARATION.replace("input", "sideways"))  # noqa: E731
        return oscillator_archive(folder, parts, plant=with_model_description(plant, change))
    if kind == "two variables with one name":
        change = lambda text: text.replace('name="velocity"', 'name="position"')  # noqa: E731
        return oscillator_archive(folder, parts, plant=with_model_description(plant, change))
    raise AssertionError(kind)


ARCHIVE = "oscillator.ssp"
IN_ARCHIVE = "oscillator.ssp!SystemStructure.ssd"
PLANT_FILE = f"oscillator.ssp!{PLANT_MEMBER}"
# kind -> the texts the message must hold: the file, the component and variable where there is one, the fault
DAMAGED_SYSTEMS = {
    "empty file": [ARCHIVE, "not a readable SSP archive"],
    "truncated archive": [ARCHIVE, "not a readable SSP archive"],
    "zip without SystemStructure.ssd": [ARCHIVE, "no SystemStructure.ssd"],
    "malformed SSD XML": [IN_ARCHIVE, "not well-formed XML", "line"],
    "SSD failing the schema": [IN_ARCHIVE, "SSP 1.0 schema", "line", "Connectionz"],
    "SSD stored damaged": [ARCHIVE, "SystemStructure.ssd cannot be read from the archive"],
    "duplicate component names": [IN_ARCHIVE, ": plant: two components have this name"],
    "connection to the system's own connector": [IN_ARCHIVE, "system's own connectors", "not supported"],
    "FMU missing from the archive": [IN_ARCHIVE, ": plant: ", PLANT_MEMBER, "not in the archive"],
    "FMU stored damaged in the archive": [ARCHIVE, ": plant: ", PLANT_MEMBER, "cannot be read", "CRC"],
    "FMU that is not a zip": [PLANT_FILE, ": plant: ", "not a zip archive"],
    "FMU with a damaged member": [PLANT_FILE, ": plant: ", "damaged zip archive"],
    "FMU without modelDescription.xml": [PLANT_FILE, ": plant: ", "no modelDescription.xml"],
    "malformed modelDescription.xml": [
        PLANT_FILE,
        ": plant: ",
        "modelDescription.xml cannot be read",
        "line",
    ],
    "unknown variable type": [PLANT_FILE, ": plant.force: ", "Complex"],
    "unknown causality": [PLANT_FILE, ": plant.force: ", "sideways"],
    "two variables with one name": [PLANT_FILE, ": plant.position: ", "not unique"],
}
# "SSD stored damaged", "FMU stored damaged in the archive" and "FMU with a damaged member" must not end in a
# traceback (exit code 3), and the message about a bad modelDescription.xml names the variable.


@pytest.mark.parametrize("kind", list(DAMAGED_SYSTEMS))
def test_damaged_system_or_fmu_is_refused_naming_file_component_and_variable(
    kind: str, master_oscillator_parts: dict[str, object], tmp_path: Path
) -> None:
    system = make_damaged_system(kind, tmp_path, master_oscillator_parts)
    with pytest.raises(MasterError) as raised:
        simulate(system, stop_time=0.01, out_dir=tmp_path / "out", progress=False)
    message = str(raised.value)
    for text in DAMAGED_SYSTEMS[kind]:
        assert text in message, message
    assert message.startswith(str(tmp_path)), message  # the file comes first, as a full path
    assert not (tmp_path / "out").exists()  # nothing ran, nothing was written


@pytest.mark.parametrize("kind", list(DAMAGED_SYSTEMS))
def test_damaged_system_or_fmu_gives_exit_code_2_on_the_command_line(
    kind: str, master_oscillator_parts: dict[str, object], run_cli, tmp_path: Path
) -> None:
    system = make_damaged_system(kind, tmp_path, master_oscillator_parts)
    process = run_cli("simulate", system, "--stop-time", "0.01", "--out", tmp_path / "out")
    assert process.returncode == EXIT_BAD_INPUT, process.stderr
    assert process.stderr.startswith("error: ") and "Traceback" not in process.stderr
    for text in DAMAGED_SYSTEMS[kind]:
        assert text in process.stderr


def test_the_undamaged_copy_runs(master_oscillator_parts: dict[str, object], tmp_path: Path) -> None:
    """The damaged systems above differ from a working one only by their defect."""
    system = oscillator_archive(tmp_path, master_oscillator_parts)
    result = simulate(system, stop_time=0.01, progress=False)
    assert result.status == "completed" and result.summary["steps"] == 10


# ---------------------------------------------------------------------------------------------------------
# Options that used to end in a traceback (exit code 3), or in a run that failed only at its end


@pytest.mark.parametrize(
    ("arguments", "expected"),
    [
        (["--start-time=nan"], ["start time must be a finite number"]),
        (["--start-time=-inf"], ["start time must be a finite number"]),
        (["--stop-time", "1e9"], ["recording 1e+12 steps of 3 columns needs", "GB", "--record fewer"]),
        (["--step-size", "1e-300"], ["recording", "GB"]),
        (["--out", "{file}"], ["{file}", "the output folder is a file"]),
        (["--out", "{file}/results"], ["{file}/results", "is a file, not a folder"]),
        (["--set", "controller.gain_p=nan"], ["controller.gain_p", "not a number (NaN)"]),
        (["--dcp-max-late-steps", "-1"], ["--dcp-max-late-steps must be a whole number of steps, at least"]),
    ],
)
def test_bad_options_are_refused_before_the_run(
    example_fmus: dict[str, Path], run_cli, tmp_path: Path, arguments: list[str], expected: list[str]
) -> None:
    blocking_file = tmp_path / "a-file"
    blocking_file.write_text("not a folder")
    arguments = [a.replace("{file}", str(blocking_file)) for a in arguments]
    if "--stop-time" not in arguments:
        arguments += ["--stop-time", "0.01"]
    if "--out" not in arguments:
        arguments += ["--out", str(tmp_path / "out")]
    process = run_cli("simulate", example_fmus["ssp"], *arguments)
    assert process.returncode == EXIT_BAD_INPUT, process.stderr
    assert process.stderr.startswith("error: ") and "Traceback" not in process.stderr
    assert "simulating" not in process.stderr  # refused before the first step
    for text in expected:
        assert text.replace("{file}", str(blocking_file)) in process.stderr


def test_a_variable_recorded_twice_is_one_column(example_fmus: dict[str, Path], tmp_path: Path) -> None:
    result = simulate(
        example_fmus["ssp"],
        stop_time=0.01,
        record=["plant.position", "plant.velocity", "plant.position"],
        out_dir=tmp_path,
        progress=False,
    )
    assert [column.label for column in result.columns] == ["plant.position", "plant.velocity"]
    assert (tmp_path / "results.csv").read_text().splitlines()[
        0
    ] == '"time","plant.position","plant.velocity"'


# ---------------------------------------------------------------------------------------------------------
# Algebraic loops


def feedthrough_system(
    folder: Path, fmu: Path, connections: list[tuple[str, str]], components: str = "ab"
) -> Path:
    """A bare .ssd of MasterFeedthrough components (``a`` and ``b`` by default), with the FMU beside it."""
    folder.mkdir(exist_ok=True)
    shutil.copy(fmu, folder / fmu.name)
    path = folder / "loop.ssd"
    path.write_text(system_structure_xml("loop", dict.fromkeys(components, fmu.name), connections))
    return path


LOOP = [("a.y", "b.u"), ("b.y", "a.u")]  # y depends on u directly in both: a.u -> a.y -> b.u -> b.y -> a.u
NO_LOOP = [("a.z", "b.u"), ("b.y", "a.u")]  # z does not depend on u: the cycle of connections is no loop


def loop_warnings(warnings: list[str]) -> list[str]:
    return [warning for warning in warnings if "algebraic loop" in warning]


@pytest.mark.parametrize(
    ("order", "delayed"), [(None, "b.y -> a.u"), (["b", "a"], "a.y -> b.u")], ids=["order a,b", "order b,a"]
)
def test_gauss_seidel_warns_of_a_feedthrough_loop_and_where_it_is_delayed(
    master_feedthrough_fmu: Path, tmp_path: Path, order: list[str] | None, delayed: str
) -> None:
    system = feedthrough_system(tmp_path / "system", master_feedthrough_fmu, LOOP)
    result = simulate(system, stop_time=0.01, coupling="gauss-seidel", order=order, progress=False)
    assert result.status == "completed" and result.summary["steps"] == 10
    (warning,) = loop_warnings(result.warnings)
    assert str(system) in warning
    start = "b" if order else "a"
    other = "a" if order else "b"
    cycle = f"{start}.u -> {start}.y -> {other}.u -> {other}.y -> {start}.u"
    assert cycle in warning, warning
    assert f"one-step delay at {delayed}," in warning, warning
    assert warning in result.summary["warnings"]


def test_each_loop_is_reported_once_with_its_delays(master_feedthrough_fmu: Path, tmp_path: Path) -> None:
    """A ring of three components, and a component fed by its own output: two loops, two warnings."""
    ring = [("a.y", "b.u"), ("b.y", "c.u"), ("c.y", "a.u")]
    system = feedthrough_system(tmp_path / "system", master_feedthrough_fmu, [*ring, ("d.y", "d.u")], "abcd")
    result = simulate(system, stop_time=0.01, order=["c", "d", "a", "b"], progress=False)
    warnings = loop_warnings(result.warnings)
    assert len(warnings) == 2, warnings
    ring_warning, self_warning = sorted(warnings, key=lambda warning: "d.u -> d.y" in warning)
    assert "c.u -> c.y -> a.u -> a.y -> b.u -> b.y -> c.u" in ring_warning, ring_warning
    assert "one-step delay at b.y -> c.u," in ring_warning, ring_warning
    assert "d.u -> d.y -> d.u" in self_warning and "one-step delay at d.y -> d.u," in self_warning


def test_jacobi_has_no_algebraic_loop(master_feedthrough_fmu: Path, tmp_path: Path) -> None:
    system = feedthrough_system(tmp_path / "system", master_feedthrough_fmu, LOOP)
    result = simulate(system, stop_time=0.01, coupling="jacobi", progress=False)
    assert result.status == "completed" and loop_warnings(result.warnings) == []


def test_a_cycle_without_declared_feedthrough_is_no_loop(
    master_feedthrough_fmu: Path, example_fmus: dict[str, Path], tmp_path: Path
) -> None:
    """z declares no dependency on u; the oscillator's pythonfmu FMUs declare no dependencies at all."""
    system = feedthrough_system(tmp_path / "system", master_feedthrough_fmu, NO_LOOP)
    result = simulate(system, stop_time=0.01, coupling="gauss-seidel", progress=False)
    assert result.status == "completed" and loop_warnings(result.warnings) == []
    result = simulate(example_fmus["ssp"], stop_time=0.01, coupling="gauss-seidel", progress=False)
    assert loop_warnings(result.warnings) == []


def test_the_loop_warning_on_the_command_line(master_feedthrough_fmu: Path, run_cli, tmp_path: Path) -> None:
    system = feedthrough_system(tmp_path / "system", master_feedthrough_fmu, LOOP)
    process = run_cli("simulate", system, "--stop-time", "0.01", "--out", tmp_path / "out")
    assert process.returncode == EXIT_OK, process.stderr
    assert "warning: " in process.stderr and "algebraic loop" in process.stderr
    assert "a.u -> a.y -> b.u -> b.y -> a.u" in process.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert len(loop_warnings(summary["warnings"])) == 1


def test_the_feedthrough_fmu_declares_what_the_loop_check_reads(master_feedthrough_fmu: Path) -> None:
    """The check reads the ModelStructure as fmpy does; the test FMU must declare y(u) and z()."""
    from fmpy import read_model_description

    outputs = {
        u.variable.name: u.dependencies for u in read_model_description(str(master_feedthrough_fmu)).outputs
    }
    assert [v.name for v in outputs["y"]] == ["u"] and outputs["z"] == []

"""The FMI cross-check files of build.py (``build/cross-check/<Model>/``): they follow the cross-check rules,
and each FMU replayed alone by fmpy with its ``_in.csv`` and ``_start.ssv`` reproduces its ``_ref.csv``.

The references are recorded from the co-simulation of the benchmark scenario; the replay is another host
(fmpy's ``simulate_fmu``, one FMU, inputs from the CSV). It passes fmpy's band test (a band of 10 % of each
signal's range, so loose that it cannot tell a wrong start value) wherever it differs from the reference, and
agrees value by value to 1e-9 relative to each signal's largest magnitude (measured: identical for the
controller, within 1e-12 for the others, whose integrators see the step size that fmpy computes as a
difference of two times). A perturbed reference fails both, the FMU's default start values fail the
value-by-value check, and the files rebuild byte for byte.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
from fmpy.util import read_csv, read_ref_opt_file, validate_result, validate_signal

from master.fmu_cache import unpack_fmu

from .conftest import CRANE_MODELS, CROSS_CHECK_MODELS, ROOT

SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
RELATIVE_TOLERANCE = 1e-9


def read_start_values(path: Path) -> dict[str, float | int | bool | str]:
    values = {}
    for parameter in ET.parse(path).getroot().iter(f"{SSV}Parameter"):
        (typed,) = list(parameter)
        kind, text = typed.tag.removeprefix(SSV), typed.get("value")
        values[parameter.get("name")] = {
            "Real": float,
            "Integer": int,
            "Boolean": lambda t: t == "true",
            "String": str,
        }[kind](text)
    return values


def files(build: Path, model: str) -> dict[str, Path]:
    folder = build / "cross-check" / model
    return {
        "fmu": build / "fmus" / f"{model}.fmu",
        "in": folder / f"{model}_in.csv",
        "ref": folder / f"{model}_ref.csv",
        "opt": folder / f"{model}_ref.opt",
        "start": folder / f"{model}_start.ssv",
    }


def replay(build: Path, model: str, start_values: dict | None = None, edition: str = "fmus") -> np.ndarray:
    """The FMU alone in fmpy, with the inputs of _in.csv and (by default) the start values of _start.ssv;
    ``edition="fmi3"``: its FMI 3.0 edition, with the files of the FMI 2.0 one."""
    paths = files(build, model)
    paths["fmu"] = build / edition / paths["fmu"].name
    options = read_ref_opt_file(paths["opt"])
    reference = read_csv(paths["ref"])
    unpacked = unpack_fmu(paths["fmu"].read_bytes(), str(paths["fmu"]))  # a fixed folder: numba's cache
    return simulate_fmu(
        str(unpacked),
        start_time=options["StartTime"],
        stop_time=options["StopTime"],
        output_interval=options["StepSize"],
        relative_tolerance=options["RelTol"],
        start_values=read_start_values(paths["start"]) if start_values is None else start_values,
        input=read_csv(paths["in"]),
        output=list(reference.dtype.names[1:]),
    )


def deviations(result: np.ndarray, reference: np.ndarray) -> dict[str, float]:
    """Largest |result - reference| at the reference's times, over the signal's largest |reference|."""
    rows = np.searchsorted(result["time"], reference["time"])
    assert np.array_equal(result["time"][rows], reference["time"]), "the replay missed reference times"
    worst = {}
    for name in reference.dtype.names[1:]:
        mine = result[name][rows].astype(float)
        scale = max(float(np.max(np.abs(reference[name]))), 1e-300)
        worst[name] = float(np.max(np.abs(mine - reference[name]))) / scale
    return worst


def outliers_that_differ(result: np.ndarray, reference: np.ndarray) -> dict[str, list[float]]:
    """The times at which fmpy's band test (validate_signal, the core of validate_result) finds an outlier
    and the result differs from the reference by more than RELATIVE_TOLERANCE of the signal's largest value;
    ``result`` sampled at the reference's times."""
    found = {}
    for name in reference.dtype.names[1:]:
        if name not in result.dtype.names:
            continue
        outliers = validate_signal(
            t=result["time"], y=result[name], t_ref=reference["time"], y_ref=reference[name]
        )[3]
        scale = max(float(np.max(np.abs(reference[name]))), 1e-300)
        differs = np.abs(result[name].astype(float) - reference[name]) > RELATIVE_TOLERANCE * scale
        if np.any(outliers & differs):
            found[name] = [float(t) for t in result["time"][outliers & differs][:5]]
    return found


@pytest.fixture(scope="module")
def replays(project_build):
    return {model: replay(project_build, model) for model in CROSS_CHECK_MODELS}


def test_files_pass_the_cross_check_repository_validation(project_build, tmp_path):
    """fmpy's validator of the cross-check repository (layout, _ref.opt, CSV names, 1 MB per CSV) finds
    nothing; a reference with a variable the FMU does not have is found."""
    for model in CROSS_CHECK_MODELS:
        paths = files(project_build, model)
        folder = tmp_path / "fmus" / "2.0" / "cs" / "linux64" / "PythonFMU" / "0.7.0" / model
        folder.mkdir(parents=True)
        for path in paths.values():
            shutil.copy(path, folder / path.name)
        assert validate_test_fmu(str(folder)) == [], model
        description = read_model_description(str(paths["fmu"]))
        readme = (paths["in"].parent / "README.md").read_text()
        assert f"GUID `{description.guid}`" in readme, (
            f"{model}: the files belong to another build of the FMU"
        )
        header = paths["in"].read_text().splitlines()[0]
        assert header.split(",") == ['"time"'] + [
            f'"{v.name}"' for v in description.modelVariables if v.causality == "input"
        ], f"{model}: _in.csv must hold exactly the FMU's inputs"
        options = read_ref_opt_file(paths["opt"])
        reference = read_csv(paths["ref"])
        assert reference["time"][0] == options["StartTime"] and reference["time"][-1] == options["StopTime"]
        inputs = read_csv(paths["in"])
        assert inputs["time"][0] == options["StartTime"] and inputs["time"][-1] == options["StopTime"]
        assert np.all(np.diff(inputs["time"]) >= 0.0)
    broken = tmp_path / "fmus" / "2.0" / "cs" / "linux64" / "PythonFMU" / "0.7.0" / "CraneController"
    reference = broken / "CraneController_ref.csv"
    reference.write_text(reference.read_text().replace('"mode"', '"no_such_output"', 1))
    assert validate_test_fmu(str(broken)) != []


@pytest.mark.parametrize("model", CROSS_CHECK_MODELS)
def test_the_fmu_alone_reproduces_its_reference(project_build, replays, model):
    reference = read_csv(files(project_build, model)["ref"])
    result = replays[model]
    # fmpy's band test at the reference's output interval (5 ms), as the cross-check rules compare a tool's
    # result: at 1 ms the replay shows the torsion mode (124 rad/s) that the benchmark's reopening excites
    # between the reference's samples, outside a band drawn through them. Even at the reference's own times
    # fmpy's band (drawn through time-shifted copies of the reference) can leave out the reference's own value
    # at a sharp peak of that mode (spring_angular_velocity at 15.92 s): an outlier counts only where the
    # replay differs from the reference there, beyond the 1e-9 of the value-by-value check below.
    at_reference_times = result[np.searchsorted(result["time"], reference["time"])]
    assert outliers_that_differ(at_reference_times, reference) == {}
    worst = deviations(result, reference)
    assert max(worst.values()) <= RELATIVE_TOLERANCE, worst


@pytest.fixture(scope="module")
def fmi3_replays(project_build):
    return {model: replay(project_build, model, edition="fmi3") for model in CRANE_MODELS}


@pytest.mark.parametrize("model", CRANE_MODELS)
def test_the_fmi3_edition_alone_reproduces_the_reference_bit_for_bit_as_its_twin(
    project_build, replays, fmi3_replays, model
):
    """The FMI 3.0 edition replayed with its FMI 2.0 twin's cross-check inputs and start values passes the
    same checks against the reference, and gives the twin's replay, every output at every step, exactly."""
    reference = read_csv(files(project_build, model)["ref"])
    result = fmi3_replays[model]
    at_reference_times = result[np.searchsorted(result["time"], reference["time"])]
    assert outliers_that_differ(at_reference_times, reference) == {}
    assert max(deviations(result, reference).values()) <= RELATIVE_TOLERANCE
    twin = replays[model]
    assert result.dtype.names == twin.dtype.names
    for name in result.dtype.names:
        assert np.array_equal(result[name], twin[name]), name


def test_the_spans_hold_the_first_mode_change(project_build):
    """The benchmark's static hold begins at 8.783 s: the controller switches to holding (mode 2) and commands
    the POCVs closed, the hydraulics' 3/2 valve closes them, and the mechanics' span goes on through the
    reopening (15.9 s)."""
    controller = read_csv(files(project_build, "CraneController")["ref"])
    assert set(controller["mode"]) >= {1.0, 2.0} and controller["pocv_open"][-1] == 0.0
    hydraulics_in = read_csv(files(project_build, "CraneHydraulics")["in"])
    hydraulics = read_csv(files(project_build, "CraneHydraulics")["ref"])
    assert set(hydraulics_in["pocv_open"]) == {0.0, 1.0}
    assert hydraulics["spool_position"][0] == 1.0 and hydraulics["spool_position"][-1] < 0.01
    mechanics = read_csv(files(project_build, "CraneMechanics")["ref"])
    assert mechanics["time"][-1] > 15.9 and np.ptp(mechanics["boom_angle"]) > 0.5


def test_a_perturbed_reference_fails(project_build, replays):
    """The checks can fail: half a range added to one signal over the second half of the run."""
    reference = read_csv(files(project_build, "CraneHydraulics")["ref"])
    perturbed = reference.copy()
    later = perturbed["time"] > 0.5 * perturbed["time"][-1]
    perturbed["pressure_A"][later] += 0.5 * np.ptp(reference["pressure_A"])
    assert validate_result(replays["CraneHydraulics"], perturbed) > 0.0
    result = replays["CraneHydraulics"]
    at_reference_times = result[np.searchsorted(result["time"], perturbed["time"])]
    assert list(outliers_that_differ(at_reference_times, perturbed)) == ["pressure_A"]
    assert deviations(replays["CraneHydraulics"], perturbed)["pressure_A"] > 0.1


def test_the_start_values_matter(project_build):
    """With the FMU's own defaults (initial_cylinder_force 24.06 kN instead of the 23.37 kN that holds the
    boom at -0.3 rad) the hydraulics computes something else: the value-by-value check sees it."""
    reference = read_csv(files(project_build, "CraneHydraulics")["ref"])
    result = replay(project_build, "CraneHydraulics", start_values={})
    assert max(deviations(result, reference).values()) > 1e-4


def test_the_files_rebuild_byte_for_byte(project_build, tmp_path):
    """``build.py --cross-check`` on the same FMUs and system file writes the same bytes."""
    shutil.copytree(project_build / "fmus", tmp_path / "fmus")
    shutil.copy(project_build / "crane.ssp", tmp_path / "crane.ssp")
    process = subprocess.run(
        [sys.executable, str(ROOT / "build.py"), "--cross-check", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert process.returncode == 0, process.stderr[-3000:]
    first = sorted(
        p.relative_to(project_build) for p in (project_build / "cross-check").rglob("*") if p.is_file()
    )
    again = sorted(p.relative_to(tmp_path) for p in (tmp_path / "cross-check").rglob("*") if p.is_file())
    assert first == again and len(first) == 5 * len(CROSS_CHECK_MODELS)
    for path in first:
        assert (project_build / path).read_bytes() == (tmp_path / path).read_bytes(), path

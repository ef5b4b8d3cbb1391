"""Two FMI checkers find no problem in any FMU that build.py makes, of either edition: ``fmpy validate`` (the
model description against the FMI 2.0 or 3.0 schema and fmpy's rules) and ``fmutool -input X.fmu -check``
(fmu-manipulation-toolbox 2.0: schema and semantic checks of both versions). Both run as a user runs them,
as command lines; both reject an FMU with a Boolean output of continuous variability (the pythonfmu default
that FMI 2.0 forbids, and FMI 3.0 as well)."""

from __future__ import annotations

import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent


def fmus_of(build: Path) -> list[Path]:
    return sorted(fmu for folder in ("fmus", "fmi3", "examples") for fmu in (build / folder).glob("*.fmu"))


def fmi_version(fmu: Path) -> str:
    return "3" if fmu.parent.name == "fmi3" else "2"


def fmpy_validate(fmu: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "fmpy", "validate", str(fmu)], capture_output=True, text=True, timeout=120
    )


def fmutool_check(fmu: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "fmutool"), "-input", str(fmu), "-check"], capture_output=True, text=True, timeout=120
    )


@pytest.fixture(scope="module", params=["fmus", "fmi3"])
def broken_fmu(project_build, tmp_path_factory, request) -> Path:
    """CraneController.fmu, of each edition, with its Boolean output pocv_open declared continuous."""
    source = project_build / request.param / "CraneController.fmu"
    target = tmp_path_factory.mktemp("broken") / request.param / source.name
    target.parent.mkdir()
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as copy:
        for item in original.infolist():
            data = original.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode("utf-8")
                text, count = re.subn(
                    r'(name="pocv_open"[^>]*causality="output"[^>]*variability=")discrete"',
                    r'\1continuous"',
                    text,
                )
                assert count == 1, "the test's pattern no longer matches the controller's declaration"
                data = text.encode("utf-8")
            copy.writestr(item, data)
    return target


def test_fmpy_validate_finds_no_problem(project_build, broken_fmu):
    fmus = fmus_of(project_build)
    assert {"CraneController.fmu", "CraneHydraulics.fmu", "CraneMechanics.fmu"} <= {f.name for f in fmus}
    assert sum(fmi_version(f) == "3" for f in fmus) == 5, "the FMI 3.0 edition is checked too"
    for fmu in fmus:
        process = fmpy_validate(fmu)
        assert process.returncode == 0 and "No problems found" in process.stdout, (fmu.name, process.stdout)
    rejected = fmpy_validate(broken_fmu)
    assert rejected.returncode != 0 or "No problems found" not in rejected.stdout


def test_fmutool_check_finds_no_problem(project_build, broken_fmu):
    for fmu in fmus_of(project_build):
        process = fmutool_check(fmu)
        log = process.stdout + process.stderr
        assert process.returncode == 0, (fmu.name, log)
        version = fmi_version(fmu)
        assert f"This FMU seems to be compliant with FMI-{version}.0" in log, (fmu.name, log)
        assert f"No semantic error against the FMI-{version} standard" in log, (fmu.name, log)
        assert not re.search(r"^(ERROR|WARNING)\b", log, re.MULTILINE), (fmu.name, log)
    rejected = fmutool_check(broken_fmu)
    assert rejected.returncode == 7, rejected.stdout + rejected.stderr  # fmutool's CHECK_FAILED

"""Fixtures for the master's tests: small pythonfmu FMUs built once per session, and system files."""

from __future__ import annotations

import shutil
import subprocess
import time
from pathlib import Path

import pytest

from master.ssp_writer import system_structure_xml

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
WAIT_S = 120.0  # [s] the longest a test waits for a process to write or end (a hang fails the test)


@pytest.fixture(scope="session")
def probe_fmus(build_script, tmp_path_factory) -> dict[str, Path]:
    """ProbeSource.fmu and ProbeSink.fmu (tests/master/fmus), built with the project's build function."""
    folder = tmp_path_factory.mktemp("probes")
    return {
        "source": build_script.build_fmu(HERE / "fmus" / "probe_source.py", [], folder),
        "sink": build_script.build_fmu(HERE / "fmus" / "probe_sink.py", [], folder),
    }


# The probes wired both ways, every type once: Real, Integer and Boolean forward, a Real back.
PROBE_CONNECTIONS = [
    ("source.signal", "sink.value"),
    ("source.count", "sink.number"),
    ("source.flag", "sink.switch"),
    ("sink.last_value", "source.feedback"),
]


@pytest.fixture
def probe_system(probe_fmus, write_system) -> Path:
    """A system of the two probe FMUs with every one of PROBE_CONNECTIONS."""
    return write_system({"source": probe_fmus["source"], "sink": probe_fmus["sink"]}, PROBE_CONNECTIONS)


@pytest.fixture
def write_system(tmp_path):
    """Write a bare .ssd in a fresh folder with the given FMUs copied beside it; return its path."""

    def write(components: dict[str, Path], connections, parameters=None, name="system.ssd") -> Path:
        folder = tmp_path / "system"
        folder.mkdir(exist_ok=True)
        sources = {}
        for component, fmu in components.items():
            shutil.copy(fmu, folder / fmu.name)
            sources[component] = fmu.name
        path = folder / name
        path.write_text(system_structure_xml("test", sources, connections, parameters))
        return path

    return write


def wait_for_rows(process: subprocess.Popen, results: Path, rows: int) -> None:
    """Wait until ``results`` holds at least ``rows`` complete rows (and summary.json exists)."""
    deadline = time.monotonic() + WAIT_S
    while True:
        if results.is_file() and (results.parent / "summary.json").is_file():
            if results.read_bytes().count(b"\n") > rows:  # the header line and the rows
                return
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "no rows appeared"
        time.sleep(0.01)

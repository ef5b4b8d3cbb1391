"""The master driving FMUs served as DCP slaves by ``python -m master serve`` in other processes, over
loopback: NRT runs give the in-process results byte for byte; SRT runs report their link; every fault of
a link (a slave that dies or is unplugged, lost, duplicated, reordered or corrupted PDUs, through
tests/dcp/relay.py) ends as docs/dcp.md says, with the results computed up to there."""

from __future__ import annotations

import hashlib
import json
import re
import threading
from pathlib import Path

import pytest

from master import simulate
from master.dcp.description import read_slave_description
from master.dcp.remote import LinkOptions
from master.errors import MasterError
from tests.dcp.relay import Faults, Relay

pytestmark = pytest.mark.duration(seconds=90)


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_nrt_oscillator_with_the_plant_served_gives_the_same_bytes(example_fmus, serve, tmp_path, coupling):
    served = serve(example_fmus["folder"] / "OscillatorPlant.fmu")
    local = simulate(example_fmus["ssp"], stop_time=2.0, coupling=coupling, out_dir=tmp_path / "local")
    remote = simulate(
        example_fmus["ssp"],
        stop_time=2.0,
        coupling=coupling,
        dcp={"plant": served.description},
        out_dir=tmp_path / "dcp",
    )
    assert local.status == remote.status == "completed"
    assert remote.summary["components"]["plant"] == str(served.description)
    assert digest(tmp_path / "local" / "results.csv") == digest(tmp_path / "dcp" / "results.csv")
    assert "dcp_links" not in remote.summary  # NRT: no link figures


def test_the_slave_serves_one_master_after_another(example_fmus, serve, tmp_path):
    served = serve(example_fmus["folder"] / "OscillatorPlant.fmu")
    runs = [
        simulate(
            example_fmus["ssp"], stop_time=0.5, dcp={"plant": served.description}, out_dir=tmp_path / str(i)
        )
        for i in range(3)
    ]
    assert [run.status for run in runs] == ["completed"] * 3
    assert len({digest(tmp_path / str(i) / "results.csv") for i in range(3)}) == 1
    assert served.log_text().count("deregistered") == 3


@pytest.mark.slow
def test_nrt_benchmark_with_the_controller_served_gives_the_same_bytes(
    crane_fmu, project_build, serve, run_cli, tmp_path
):
    served = serve(crane_fmu("controller"))
    system = project_build / "crane.ssp"
    local = run_cli(
        "run", "benchmark", "--system", system, "--out", tmp_path / "local", "--no-progress", timeout=600
    )
    remote = run_cli(
        "run",
        "benchmark",
        "--system",
        system,
        "--dcp",
        f"controller={served.description}",
        "--out",
        tmp_path / "dcp",
        "--no-progress",
        timeout=900,
    )
    assert local.returncode == remote.returncode == 0, local.stderr + remote.stderr
    assert digest(tmp_path / "local" / "results.csv") == digest(tmp_path / "dcp" / "results.csv")
    assert "demands                     met" in remote.stdout.replace("hard demands", "demands")


def _srt_run(
    example_fmus, description: Path, out: Path, stop_time: float = 2.0, max_late_steps: int = 1000, **options
):
    """An SRT run; the tests tolerate 1000 late steps in a row (1 s) but where they test that limit: another
    test file may load the machine meanwhile (the counts are what they test)."""
    return simulate(
        example_fmus["ssp"],
        stop_time=stop_time,
        dcp={"plant": description},
        realtime=True,
        out_dir=out,
        dcp_max_late_steps=max_late_steps,
        link_options=LinkOptions(**options),
    )


def test_srt_oscillator_reports_its_link(example_fmus, serve, tmp_path):
    served = serve(example_fmus["folder"] / "OscillatorPlant.fmu")
    result = _srt_run(example_fmus, served.description, tmp_path / "srt")
    assert result.status == "completed", result.error
    link = json.loads((tmp_path / "srt" / "summary.json").read_text())["dcp_links"]["plant"]
    assert link["steps"] == 2000
    assert link["pdus_received"] >= 1800  # the slave's own clock: one output a millisecond
    assert 0.0 <= link["output_age_p50_s"] <= 1e-3 < link["output_age_max_s"] + 1e-3
    assert (
        link["output_age_p50_s"]
        <= link["output_age_p99_s"]
        <= link["output_age_p999_s"]
        <= link["output_age_max_s"]
    )
    # the oscillator still settles where its PD loop puts it: x -> kp r / (k + kp) = 50 * 0.05 / 150 m
    positions = result.column("plant.position")
    assert abs(positions[-1] - 50 * 0.05 / 150) < 2e-3


def test_srt_link_faults_are_counted_and_held_over(example_fmus, serve, tmp_path):
    served = serve(example_fmus["folder"] / "OscillatorPlant.fmu")
    faults = Faults(drop_every=10, duplicate_every=7, reorder_every=9, corrupt_every=11)
    with Relay(_slave_address(served), faults) as relay:
        description = relay.description_through(served.description, tmp_path / "through-relay.xml")
        result = _srt_run(example_fmus, description, tmp_path / "srt")
    assert result.status == "completed", result.error
    link = result.summary["dcp_links"]["plant"]
    counts = faults.counts
    assert counts["dropped"] > 100 and counts["duplicated"] > 100 and counts["reordered"] > 100
    # the relay takes one fault per PDU, the first that applies (drop, corrupt, reorder, duplicate)
    assert abs(link["invalid_datagrams"] - counts["corrupted"]) <= 2
    assert abs(link["pdus_duplicated"] - counts["duplicated"]) <= 2
    # a held-back PDU released after a corrupted one arrives in order: out of order for most, not all
    assert 0.8 * counts["reordered"] <= link["pdus_out_of_order"] <= counts["reordered"]
    assert abs(link["pdus_lost"] - counts["dropped"] - counts["corrupted"]) <= 3
    assert link["late_steps"] >= counts["dropped"] // 2


def _slave_address(served) -> tuple[str, int]:
    from master.dcp.description import read_slave_description

    description = read_slave_description(served.description.read_bytes(), str(served.description))
    return (description.control_host, description.control_port)


def test_srt_unplugged_slave_fails_the_run_within_the_tolerated_steps(example_fmus, serve, tmp_path):
    served = serve(example_fmus["folder"] / "OscillatorPlant.fmu")
    with Relay(_slave_address(served), Faults(unplug_after=500)) as relay:
        address = relay.address
        description = relay.description_through(served.description, tmp_path / "through-relay.xml")
        result = _srt_run(example_fmus, description, tmp_path / "srt", stop_time=4.0, max_late_steps=1000)
    assert result.status == "failed"
    assert result.error.component == "plant"
    # the 1001st late step, or a later one where the master ran steps back to back after an overrun of its
    # own (those come faster than the slave's clock: the newest output is older than 1000 steps' time too)
    late_run = int(re.search(r"no new outputs for (\d+) steps in a row", str(result.error)).group(1))
    assert 1001 <= late_run <= 1001 + 50
    assert f"{address[0]}:{address[1]}" in str(result.error)
    failed_at = result.summary["failed_at_step"]
    # the 500th output PDU (the initialisation rounds' among them) is the last; noticed 1001 steps later (a
    # tolerance no stall of a loaded test machine reaches; the master catches up after its overruns)
    assert 490 + 1001 <= failed_at <= 500 + 1001 + 50
    assert result.row_count == failed_at + 1  # the rows up to the failure are kept


def test_nrt_unplugged_slave_fails_the_run_after_the_timeout(example_fmus, serve, tmp_path):
    served = serve(example_fmus["folder"] / "OscillatorPlant.fmu")
    with Relay(_slave_address(served), Faults(unplug_after=300)) as relay:
        description = relay.description_through(served.description, tmp_path / "through-relay.xml")
        result = simulate(
            example_fmus["ssp"],
            stop_time=2.0,
            dcp={"plant": description},
            out_dir=tmp_path / "nrt",
            link_options=LinkOptions(response_timeout_s=0.5, setup_timeout_s=30.0),
        )
    assert result.status == "failed"
    assert "within 0.5 s" in str(result.error) and "DCP slave 'OscillatorPlant'" in str(result.error)
    # 300 output PDUs: the initialisation rounds' and the steps' (one a step), then nothing
    assert 290 <= result.summary["failed_at_step"] <= 300
    assert result.row_count == result.summary["failed_at_step"] + 1


def test_nrt_slave_that_dies_fails_the_run_naming_it(example_fmus, serve, tmp_path):
    served = serve(example_fmus["folder"] / "OscillatorPlant.fmu")
    # killed once the steps began (a loaded machine may take longer than a second to get there)
    killer = threading.Timer(0.5, served.process.kill)
    try:
        result = simulate(
            example_fmus["ssp"],
            stop_time=60.0,
            dcp={"plant": served.description},
            out_dir=tmp_path / "nrt",
            link_options=LinkOptions(response_timeout_s=2.0, setup_timeout_s=30.0),
            on_start=lambda line: killer.start(),
        )
    finally:
        killer.cancel()
    assert result.status == "failed"
    assert result.error.component == "plant"
    assert "OscillatorPlant" in str(result.error)
    assert 0 < result.summary["failed_at_step"] < 60000
    assert result.row_count == result.summary["failed_at_step"] + 1


def test_bad_dcp_input_is_refused_before_the_run(example_fmus, serve, tmp_path):
    served = serve(example_fmus["folder"] / "OscillatorPlant.fmu")
    with pytest.raises(MasterError, match="does not exist"):
        simulate(example_fmus["ssp"], stop_time=1.0, dcp={"plant": tmp_path / "missing.xml"})
    not_one = tmp_path / "other.xml"
    not_one.write_text("<fmiModelDescription/>")
    with pytest.raises(MasterError, match="not a DCP slave description"):
        simulate(example_fmus["ssp"], stop_time=1.0, dcp={"plant": not_one})
    with pytest.raises(MasterError, match="no component named 'pump'"):
        simulate(example_fmus["ssp"], stop_time=1.0, dcp={"pump": served.description})
    text = served.description.read_text()
    coarse = tmp_path / "coarse.xml"
    coarse.write_text(text.replace('denominator="1000"', 'denominator="300"'))
    with pytest.raises(
        MasterError, match=r"cannot take the master's step of 0.001 s: 1/300 s does not divide"
    ):
        simulate(example_fmus["ssp"], stop_time=1.0, dcp={"plant": coarse})
    nrt_only = tmp_path / "nrt-only.xml"
    nrt_only.write_text(text.replace("<SoftRealTime/>", ""))
    with pytest.raises(MasterError, match=r"offers (HRT, )?NRT only, and the run needs SRT"):
        simulate(example_fmus["ssp"], stop_time=1.0, dcp={"plant": nrt_only}, realtime=True)
    renamed = tmp_path / "renamed.xml"
    renamed.write_text(text.replace('name="force"', 'name="force_in"'))
    with pytest.raises(MasterError, match=r"no such variable in .*slave description") as error:
        simulate(example_fmus["ssp"], stop_time=1.0, dcp={"plant": renamed})
    assert error.value.component == "plant" and error.value.variable == "force"
    # after all that, the slave still serves
    assert (
        simulate(example_fmus["ssp"], stop_time=0.2, dcp={"plant": served.description}).status == "completed"
    )


@pytest.mark.slow
def test_srt_benchmark_with_the_controller_served_meets_the_hard_demands(
    crane_fmu, project_build, serve, run_cli, tmp_path
):
    served = serve(crane_fmu("controller"))
    remote = run_cli(
        "run",
        "benchmark",
        "--system",
        project_build / "crane.ssp",
        "--dcp",
        f"controller={served.description}",
        "--realtime",
        "--dcp-max-late-steps",  # as _srt_run: a stall of a loaded test machine is not the link's
        "1000",
        "--require-demands",
        "--out",
        tmp_path / "srt",
        "--no-progress",
        timeout=900,
    )
    assert remote.returncode == 0, remote.stdout[-3000:] + remote.stderr[-3000:]
    summary = json.loads((tmp_path / "srt" / "summary.json").read_text())
    assert summary["cycle_completed"] is True
    link = summary["dcp_links"]["controller"]
    assert link["steps"] == 27000 and link["pdus_received"] >= 26000
    assert "DCP link controller" in remote.stdout


def test_a_start_value_outside_the_described_range_is_refused_before_it_reaches_the_slave(
    crane_fmu, project_build, serve, tmp_path
):
    """The served FMU's min and max are in its slave description, so the master refuses the value itself,
    naming the component, the variable and the range, instead of the slave's bare error state."""
    served = serve(crane_fmu("controller"))
    description = read_slave_description(served.description.read_bytes(), str(served.description))
    speed_limit = description.variables["speed_limit"]
    assert speed_limit.minimum is not None and speed_limit.minimum > -5.0
    options = LinkOptions(response_timeout_s=5.0, setup_timeout_s=60.0)
    with pytest.raises(MasterError) as refused:
        simulate(
            project_build / "crane.ssp",
            stop_time=0.01,
            dcp={"controller": served.description},
            parameters={"controller.speed_limit": -5.0},
            out_dir=tmp_path / "refused",
            link_options=options,
        )
    message = str(refused.value)
    assert "controller" in message and "speed_limit" in message
    assert f"-5 is outside the range [{speed_limit.minimum:g}, " in message
    assert "outside its allowed range" not in served.log_text()  # the value never reached the FMU
    following = simulate(
        project_build / "crane.ssp",
        stop_time=0.01,
        dcp={"controller": served.description},
        out_dir=tmp_path / "next",
        link_options=options,
    )
    assert following.status == "completed", following.error


def test_a_slave_that_failed_is_free_for_the_next_master_at_once(crane_fmu, project_build, serve, tmp_path):
    served = serve(crane_fmu("controller"))
    # a description without the ranges (as another tool may write it): the value reaches the FMU, which
    # refuses it, and the slave goes to its error state
    unbounded = tmp_path / "unbounded.xml"
    unbounded.write_text(re.sub(r' (min|max)="[^"]*"', "", served.description.read_text()))
    system = project_build / "crane.ssp"
    options = LinkOptions(response_timeout_s=5.0, setup_timeout_s=60.0)
    failed = simulate(
        system,
        stop_time=0.01,
        dcp={"controller": unbounded},
        parameters={"controller.speed_limit": -5.0},
        out_dir=tmp_path / "failed",
        link_options=options,
    )
    assert failed.status == "failed" and "ERROR_HANDLING" in str(failed.error)
    assert "speed_limit = -5.0 is outside its allowed range" in served.log_text()  # the FMU's own message
    # deregistered from its error state: the next master is served at once, not after --master-timeout
    following = simulate(
        system,
        stop_time=0.01,
        dcp={"controller": unbounded},
        out_dir=tmp_path / "next",
        link_options=options,
    )
    assert following.status == "completed", following.error
    assert served.log_text().count("deregistered") == 2

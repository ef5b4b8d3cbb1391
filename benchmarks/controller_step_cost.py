"""Wall time per 1 ms doStep of the CraneController FMU through fmpy, next to an empty pythonfmu FMU.

    python benchmarks/controller_step_cost.py [--steps 5000]

Builds the controller FMU from fmus/controller and an empty pythonfmu FMU (seven inputs, five outputs, a
do_step that does nothing), steps each through ``fmpy.fmi2.FMU2Slave`` the same way (set six reals and a
Boolean, doStep, get the five contract outputs), and prints the time per step. Also prints the controller
alone (``Supervisor.step`` in Python), which is what the controller adds to the FMI call path, and the
difference between the two FMUs. The measurements follow a moving boom, so the position controller, the VFF
and the HPPF all work. Nothing is asserted: the numbers depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

from fmu_timing import load_build_script, open_fmu

ROOT = Path(__file__).resolve().parent.parent
WORK = ROOT / "build" / "benchmarks"
STEP = 1e-3
INPUTS = ["boom_angle", "pressure_A", "pressure_B", "pressure_pump_A", "pressure_accumulator", "motor_speed"]
OUTPUTS = ["motor_speed_reference", "boom_angle_reference", "cylinder_position_reference"]

EMPTY_SLAVE = '''
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real

INPUTS = ["boom_angle", "pressure_A", "pressure_B", "pressure_pump_A", "pressure_accumulator", "motor_speed"]


class ControllerBenchmarkEmpty(Fmi2Slave):
    """An FMU with the controller's contract that does nothing: the cost of the FMI call path alone."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in INPUTS:
            setattr(self, name, 0.0)
            variable = Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous)
            self.register_variable(variable)
        self.active_holding = True
        self.register_variable(
            Boolean("active_holding", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete)
        )
        for name in ("motor_speed_reference", "boom_angle_reference", "cylinder_position_reference"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.exact))
        self.pocv_open = True
        self.register_variable(Boolean("pocv_open", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                       variability=Fmi2Variability.discrete))
        self.mode = 1
        self.register_variable(Integer("mode", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                       variability=Fmi2Variability.discrete))

    def do_step(self, current_time, step_size):
        return True
'''


def measurements(steps: int):
    """A boom 1 mrad behind a slow sine, with a pressure wobble: every position-mode term is active."""
    rows = []
    for k in range(steps):
        angle = -0.3 + 0.05 * math.sin(0.5 * k * STEP) - 1e-3
        rows.append((angle, 75e5 + 3e5 * math.sin(7.0 * k * STEP), 3e5, 75e5, 3e5, 10.0, True))
    return rows


def time_steps(slave, references, rows) -> float:
    """Mean wall time [s] of one set-inputs, doStep, get-outputs cycle."""
    inputs = [references[name] for name in INPUTS]
    holding = [references["active_holding"]]
    reals = [references[name] for name in OUTPUTS]
    integers = [references["mode"]]
    booleans = [references["pocv_open"]]
    start = time.perf_counter()
    for index, row in enumerate(rows):
        slave.setReal(inputs, list(row[:6]))
        slave.setBoolean(holding, [row[6]])
        slave.doStep(currentCommunicationPoint=index * STEP, communicationStepSize=STEP)
        slave.getReal(reals)
        slave.getInteger(integers)
        slave.getBoolean(booleans)
    return (time.perf_counter() - start) / len(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=5000, help="steps timed per FMU (default 5000)")
    arguments = parser.parse_args(argv)

    sys.path.insert(0, str(ROOT / "fmus" / "controller"))
    from pythonfmu.builder import FmuBuilder

    from crane_controller.supervisor import ControllerSettings, Measurements, Supervisor

    build = load_build_script()
    WORK.mkdir(parents=True, exist_ok=True)
    controller_fmu = build.build_fmu(
        ROOT / "fmus" / "controller" / "crane_controller_fmu.py",
        [ROOT / "fmus" / "controller" / "crane_controller"],
        WORK,
    )
    with tempfile.TemporaryDirectory(prefix="controller-benchmark-") as scratch:
        script = Path(scratch) / "controller_benchmark_empty.py"
        script.write_text(EMPTY_SLAVE)
        empty_fmu = Path(FmuBuilder.build_FMU(script, dest=WORK))

    rows = measurements(arguments.steps)
    warm_up = rows[:200]
    results = {}
    controller, references = open_fmu(controller_fmu, WORK / "controller-unzipped", "controller")
    time_steps(controller, references, warm_up)
    results["CraneController FMU"] = time_steps(controller, references, rows)

    empty, empty_references = open_fmu(empty_fmu, WORK / "controller-empty-unzipped", "empty")
    time_steps(empty, empty_references, warm_up)
    results["empty pythonfmu FMU (same contract)"] = time_steps(empty, empty_references, rows)

    supervisor = Supervisor(ControllerSettings())
    samples = [Measurements(*row) for row in rows]
    for sample in samples[:200]:
        supervisor.step(sample)
    start = time.perf_counter()
    for sample in samples:
        supervisor.step(sample)
    results["controller alone (Supervisor.step)"] = (time.perf_counter() - start) / len(samples)

    print(f"wall time per {STEP * 1e3:g} ms step, {arguments.steps} steps, P 1758 + VFF + HPPF:")
    for label, seconds in results.items():
        print(f"  {label:<48s} {seconds * 1e6:8.1f} us")
    extra = results["CraneController FMU"] - results["empty pythonfmu FMU (same contract)"]
    print(f"  {'controller FMU minus empty FMU':<48s} {extra * 1e6:8.1f} us")
    print(f"  (load average now: {', '.join(f'{value:.2f}' for value in os.getloadavg())})")

    for slave in (controller, empty):
        slave.terminate()
        slave.freeInstance()
    # pythonfmu can crash in the interpreter's exit-time cleanup (toolchain notes): leave without it.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    main()

"""Wall time per 1 ms doStep of the CraneMechanics FMU through fmpy, next to an empty pythonfmu FMU.

    python benchmarks/mechanics_step_cost.py [--steps 5000]

Builds the mechanics FMU from fmus/mechanics and an empty pythonfmu FMU (one input, one output, a do_step
that does nothing), steps each through ``fmpy.fmi2.FMU2Slave`` the same way (set one real, doStep, get six
reals), and prints the time per step. Also prints the physics kernel alone (``BoomMechanics.advance``), which
is what the mechanics add over the empty FMU. The boom is driven by its holding force plus a 3 kN sine, so the
Newton iterations do real work. Nothing is asserted: the numbers depend on the machine and its load.

Building imports the slave script (pythonfmu's builder does), so the package from fmus/mechanics is already in
``sys.modules`` when the FMU loads, and the FMU runs that one (all Python FMUs in a process share
``sys.modules``): the same code as the bundled copy, with its numba cache warm. The FMUs are unpacked to fixed
folders under build/benchmarks/.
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

EMPTY_SLAVE = '''
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class MechanicsBenchmarkEmpty(Fmi2Slave):
    """An FMU that does nothing: the cost of the FMI call path alone."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        continuous = Fmi2Variability.continuous
        self.register_variable(Real("u", causality=Fmi2Causality.input, variability=continuous))
        for index in range(6):
            setattr(self, f"y{index}", 0.0)
            output = Real(f"y{index}", causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
            self.register_variable(output)

    def do_step(self, current_time, step_size):
        return True
'''


def time_steps(slave, input_reference: int, output_references: list[int], forces: list[float]) -> float:
    """Mean wall time [s] of one set-real, doStep, get-reals cycle."""
    start = time.perf_counter()
    for index, force in enumerate(forces):
        slave.setReal([input_reference], [force])
        slave.doStep(currentCommunicationPoint=index * STEP, communicationStepSize=STEP)
        slave.getReal(output_references)
    return (time.perf_counter() - start) / len(forces)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=5000, help="steps timed per FMU (default 5000)")
    arguments = parser.parse_args(argv)

    from pythonfmu.builder import FmuBuilder

    build = load_build_script()
    WORK.mkdir(parents=True, exist_ok=True)
    mechanics_fmu = build.build_fmu(
        ROOT / "fmus" / "mechanics" / "crane_mechanics_fmu.py",
        [ROOT / "fmus" / "mechanics" / "crane_mechanics"],
        WORK,
    )
    with tempfile.TemporaryDirectory(prefix="mechanics-benchmark-") as scratch:
        script = Path(scratch) / "mechanics_benchmark_empty.py"
        script.write_text(EMPTY_SLAVE)
        empty_fmu = Path(FmuBuilder.build_FMU(script, dest=WORK))

    results = {}
    mechanics, references = open_fmu(mechanics_fmu, WORK / "mechanics-unzipped", "mechanics")
    # The same crane_mechanics package that the FMU runs (see the module docstring).
    from crane_mechanics import BoomMechanics, BoomParameters, static_cylinder_force

    holding = static_cylinder_force(-0.3, BoomParameters())
    forces = [holding + 3000.0 * math.sin(2 * math.pi * 0.7 * k * STEP) for k in range(arguments.steps)]
    warm_up = forces[:200]
    contract = [
        references[name]
        for name in (
            "cylinder_position",
            "cylinder_velocity",
            "boom_angle",
            "boom_angular_velocity",
            "spring_angle",
            "spring_angular_velocity",
        )
    ]
    time_steps(mechanics, references["cylinder_force"], contract, warm_up)
    results["CraneMechanics FMU"] = time_steps(mechanics, references["cylinder_force"], contract, forces)

    empty, empty_references = open_fmu(empty_fmu, WORK / "empty-unzipped", "empty")
    outputs = [empty_references[f"y{index}"] for index in range(6)]
    time_steps(empty, empty_references["u"], outputs, warm_up)
    results["empty pythonfmu FMU"] = time_steps(empty, empty_references["u"], outputs, forces)

    boom = BoomMechanics(BoomParameters())
    boom.compile()
    boom.start(-0.3)
    start = time.perf_counter()
    for force in forces:
        boom.advance(force, STEP)
    results["physics kernel alone (BoomMechanics.advance)"] = (time.perf_counter() - start) / len(forces)

    print(
        f"wall time per {STEP * 1e3:g} ms step, {arguments.steps} steps, thesis inertia, 0.25 ms sub-steps:"
    )
    for label, seconds in results.items():
        print(f"  {label:<48s} {seconds * 1e6:8.1f} us")
    extra = results["CraneMechanics FMU"] - results["empty pythonfmu FMU"]
    print(f"  {'mechanics FMU minus empty FMU':<48s} {extra * 1e6:8.1f} us")
    print(f"  (load average now: {', '.join(f'{value:.2f}' for value in os.getloadavg())})")
    import crane_mechanics

    print(f"  (crane_mechanics loaded from {Path(crane_mechanics.__file__).parent})")

    for slave in (mechanics, empty):
        slave.terminate()
        slave.freeInstance()
    # pythonfmu can crash in the interpreter's exit-time cleanup (toolchain notes): leave without it.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    main()

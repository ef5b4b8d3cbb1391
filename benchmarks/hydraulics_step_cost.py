"""Wall time per 1 ms step of the motor-hydraulics model: compiled kernel, and the FMU through fmpy.

    python benchmarks/hydraulics_step_cost.py [--steps 3000] [--fmu build/fmus/CraneHydraulics.fmu]

Prints, in microseconds per 1 ms communication step:

* the physics package (``HydraulicsModel.step``: Python call plus the compiled kernel), on a moving
  scenario with speed steps and a POCV close/reopen;
* the FMU stepped by fmpy (set 4 inputs, doStep, get 7 outputs), if the FMU exists;
* the same FMI calls on an empty pythonfmu FMU with the same variables, built here, measured in the
  same run: the FMI overhead that no model can avoid.

No assertions: the numbers depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "fmus" / "hydraulics"))

RPM = 2.0 * math.pi / 60.0
INPUTS = ("motor_speed_reference", "pocv_open", "cylinder_position", "cylinder_velocity")
OUTPUTS = (
    "cylinder_force",
    "pressure_A",
    "pressure_B",
    "pressure_pump_A",
    "pressure_pump_B",
    "pressure_accumulator",
    "motor_speed",
)

EMPTY_SLAVE = '''
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class EmptyHydraulics(Fmi2Slave):
    """Same variables as the hydraulics contract, no model."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("motor_speed_reference", "cylinder_position", "cylinder_velocity"):
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input, start=0.0))
        self.pocv_open = True
        self.register_variable(Boolean("pocv_open", causality=Fmi2Causality.input,
                                       variability=Fmi2Variability.discrete, start=True))
        for name in OUTPUT_NAMES:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.exact))

    def do_step(self, current_time, step_size):
        return True
'''.replace("OUTPUT_NAMES", repr(OUTPUTS))


def scenario(k: int) -> tuple[float, bool, float, float]:
    """Inputs of step k: a 1000 rpm move, a hold with the POCVs closed, a 2800 rpm move back."""
    phase = k % 3000
    reference, open_ = 0.0, True
    if 100 <= phase < 1000:
        reference = 1000 * RPM
    elif 1200 <= phase < 1800:
        open_ = False
    elif 2000 <= phase < 2300:
        reference = -2800 * RPM
    velocity = 1.6e-6 * reference / 0.0033
    return reference, open_, 0.25, velocity


def time_package(steps: int) -> float:
    from crane_hydraulics import HydraulicsModel
    from crane_hydraulics.equilibrium import equilibrium_state
    from crane_hydraulics.parameters import parameter_array

    initial = equilibrium_state(parameter_array(), 75.1e5 * 0.0033 - 3e5 * 0.0024, 0.25, 3e5)
    HydraulicsModel(initial=initial).step(1e-3, 0.0, True, 0.25, 0.0)  # compile or load the cache
    model = HydraulicsModel(initial=initial)
    inputs = [scenario(k) for k in range(steps)]
    start = time.perf_counter()
    for reference, open_, position, velocity in inputs:
        model.step(1e-3, reference, open_, position, velocity)
    return (time.perf_counter() - start) / steps * 1e6


def time_fmu(fmu_path: Path, unzip_folder: Path, steps: int, start_values: dict | None = None) -> float:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    description = read_model_description(str(fmu_path))
    references = {v.name: v.valueReference for v in description.modelVariables}
    if not (unzip_folder / "modelDescription.xml").is_file():
        extract(str(fmu_path), unzipdir=str(unzip_folder))
    fmu = FMU2Slave(
        guid=description.guid,
        unzipDirectory=str(unzip_folder),
        modelIdentifier=description.coSimulation.modelIdentifier,
        instanceName="bench",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    real_inputs = [references[name] for name in INPUTS if name != "pocv_open"]
    boolean_input = [references["pocv_open"]]
    outputs = [references[name] for name in OUTPUTS]
    inputs = [scenario(k) for k in range(steps)]
    start = time.perf_counter()
    for k, (reference, open_, position, velocity) in enumerate(inputs):
        fmu.setReal(real_inputs, [reference, position, velocity])
        fmu.setBoolean(boolean_input, [open_])
        fmu.doStep(k * 1e-3, 1e-3)
        fmu.getReal(outputs)
    elapsed = (time.perf_counter() - start) / steps * 1e6
    fmu.terminate()
    fmu.freeInstance()
    return elapsed


def build_empty_fmu(folder: Path) -> Path:
    from pythonfmu.builder import FmuBuilder

    script = folder / "empty_hydraulics.py"
    script.write_text(EMPTY_SLAVE)
    return Path(FmuBuilder.build_FMU(script, dest=folder))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=3000, help="1 ms steps to time (default 3000)")
    parser.add_argument("--fmu", type=Path, default=ROOT / "build" / "fmus" / "CraneHydraulics.fmu")
    arguments = parser.parse_args()

    package = time_package(arguments.steps)
    print(f"physics package, HydraulicsModel.step:    {package:7.1f} us per 1 ms step")
    with tempfile.TemporaryDirectory(prefix="hydraulics-bench-") as scratch:
        empty = time_fmu(build_empty_fmu(Path(scratch)), Path(scratch) / "empty", arguments.steps)
        if arguments.fmu.is_file():
            # a fixed unzip folder keeps the numba cache of the FMU's own copy warm between runs
            cache = ROOT / "build" / "bench-cache" / "CraneHydraulics"
            full = time_fmu(arguments.fmu, cache, arguments.steps)
            print(f"CraneHydraulics FMU through fmpy:         {full:7.1f} us per 1 ms step")
        else:
            print(f"CraneHydraulics FMU: {arguments.fmu} not found (run python build.py)")
        print(f"empty pythonfmu FMU, same FMI calls:      {empty:7.1f} us per 1 ms step")
    print(
        "(kernel: 1 nominal SDIRK2 sub-step per 1 ms, split where its error estimate asks; "
        f"{1e3 / max(package, 1e-9):.1f}x real time for the package alone)"
    )


if __name__ == "__main__":
    main()

"""The thesis' tests as named scenarios: one small TOML file each in ``crane_scenarios/scenarios/``.

The files are package data, read through :mod:`importlib.resources`, so that an installed package finds
them as a checkout does.

A scenario file says what to run on the crane system and nothing about how the master works::

    description = "1000 rpm trajectory, position controller P ..."
    thesis = "chapter 9 test 4"
    stop_time = 37.0              # s
    # optional: system = "crane-fmi3.ssp", step_size = 0.001, coupling = "gauss-seidel"
    # optional: stages = ["hold", "reopening", "move_down", "final_rest"]   # the cycle it describes
    # optional: leave_out = ["controller.estimated_flow_gain_*"]   # columns results.csv does not hold

    [parameters]                  # start values, as with --set: "component.variable" = value
    "controller.trajectory" = 0

``stages`` lists the stages of the hold cycle the scenario describes (:data:`crane_scenarios.cycle.STAGES`);
without it they follow from the parameters (:func:`crane_scenarios.cycle.default_stages`). An empty list
says the scenario describes no cycle.

``leave_out`` names the columns a run of the scenario leaves out of results.csv (every output is recorded
but these): ``component.variable`` names or patterns with shell wildcards, as ``--leave-out`` takes them
(``leave_out`` of :class:`master.options.RunOptions`); a name that matches no output is refused when the
scenario runs, naming the file.

``system`` is a system file; a relative path names a file of the crane's build (``crane.ssp`` by default:
:func:`crane_build.user_build.crane_build_folder`, the checkout's ``build/`` or, where there is none, the
build made on first use in the user cache), found only when the scenario is run.

Every scenario starts at rest in equilibrium at theta1 = -0.3 rad: ``crane.ssp`` binds the hydraulics'
rest state to the cylinder force that holds the boom there (see ``build.py``).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path

from crane_build.user_build import CRANE_SYSTEM, crane_build_folder
from crane_scenarios.cycle import STAGES
from master.errors import MasterError

SCENARIO_FOLDER: Traversable = files("crane_scenarios") / "scenarios"  # package data
KNOWN_KEYS = {
    "description",
    "thesis",
    "stop_time",
    "step_size",
    "coupling",
    "system",
    "parameters",
    "stages",
    "leave_out",
}


@dataclass(frozen=True)
class Scenario:
    """A named run of the crane system."""

    name: str
    description: str
    thesis: str
    stop_time: float
    parameters: dict[str, bool | int | float | str] = field(default_factory=dict)
    system_file: Path = Path(CRANE_SYSTEM)  # relative: a file of the crane's build
    step_size: float = 1e-3
    coupling: str = "gauss-seidel"
    file: Traversable | None = None
    stages: tuple[str, ...] | None = None  # the file's ``stages``; None: derived from the parameters
    leave_out: tuple[str, ...] = ()  # the columns its runs leave out of results.csv (names or patterns)

    @property
    def system(self) -> Path:
        """The system file to run; a file of the crane's build is found (and built on first use) here."""
        if self.system_file.is_absolute():
            return self.system_file
        return crane_build_folder() / self.system_file


def scenario_names(folder: Traversable = SCENARIO_FOLDER) -> list[str]:
    """The names of the scenarios in ``folder`` (default ``crane_scenarios/scenarios/``), sorted."""
    return sorted(
        entry.name.removesuffix(".toml")
        for entry in folder.iterdir()
        if entry.name.endswith(".toml") and entry.is_file()
    )


def load_scenario(name: str, folder: Traversable = SCENARIO_FOLDER) -> Scenario:
    """Read ``<folder>/<name>.toml``; a :class:`MasterError` names the file and what is wrong."""
    path = folder / f"{name}.toml"
    if not path.is_file():
        raise MasterError(
            f"no scenario named {name!r}; the scenarios are: {', '.join(scenario_names(folder))}",
            file=str(folder),
        )
    try:
        content = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise MasterError(f"not valid TOML: {error}", file=str(path)) from error
    unknown = sorted(set(content) - KNOWN_KEYS)
    if unknown:
        raise MasterError(
            f"unknown keys {', '.join(unknown)} (known: {', '.join(sorted(KNOWN_KEYS))})", file=str(path)
        )
    for key in ("description", "stop_time"):
        if key not in content:
            raise MasterError(f"the key {key!r} is missing", file=str(path))
    parameters = content.get("parameters", {})
    for key, value in parameters.items():
        if "." not in key or not isinstance(value, bool | int | float | str):
            raise MasterError(
                f'parameter {key!r} = {value!r}: expected "component.variable" = a number, a '
                "Boolean or a string",
                file=str(path),
            )
    stages = content.get("stages")  # kept in the order of STAGES
    if stages is not None:
        if not isinstance(stages, list) or any(stage not in STAGES for stage in stages):
            raise MasterError(
                f"stages = {stages!r}: expected a list of the stages {', '.join(STAGES)}", file=str(path)
            )
        if len(set(stages)) != len(stages):
            raise MasterError(f"stages = {stages!r}: a stage is listed twice", file=str(path))
        stages = tuple(stage for stage in STAGES if stage in stages)
    leave_out = content.get("leave_out", [])
    if not isinstance(leave_out, list) or any(
        not isinstance(name, str) or "." not in name for name in leave_out
    ):
        raise MasterError(
            f'leave_out = {leave_out!r}: expected a list of "component.variable" names or patterns',
            file=str(path),
        )
    system = content.get("system", CRANE_SYSTEM)
    if not isinstance(system, str) or not system:
        raise MasterError(f"system = {system!r}: expected the path of a system file", file=str(path))
    return Scenario(
        name=name,
        description=str(content["description"]),
        thesis=str(content.get("thesis", "")),
        stop_time=float(content["stop_time"]),
        parameters=dict(parameters),
        system_file=Path(system),
        step_size=float(content.get("step_size", 1e-3)),
        coupling=str(content.get("coupling", "gauss-seidel")),
        file=path,
        stages=stages,
        leave_out=tuple(leave_out),
    )

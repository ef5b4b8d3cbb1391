"""The start at rest for a changed load: the hydraulics' holding force that goes with a ballast.

``build/crane.ssp`` binds ``hydraulics.initial_cylinder_force`` to the force that holds the thesis' boom (320
kg of ballast) at rest at the start angle (``crane_start_values`` of crane_build/crane_system.py): the
hydraulics start in their rest state for that force. A scenario or sweep that sets ``mechanics.ballast_mass``
(or the start angle ``mechanics.initial_boom_angle``) and not the force would start the boom out of balance
(about 64.7 N, or 0.2 bar on the piston, per kg of ballast at -0.3 rad): :func:`start_at_rest` adds the
matching force, computed by the mechanics package's static balance (eq 4.37-4.38 at rest), as build.py does.

The force is computed in a child process that imports the mechanics package from ``fmus/mechanics``: the
mechanics FMU bundles the same package as ``crane_mechanics``, and Python FMUs share their host's
``sys.modules``, so importing it here would make the FMU run the source tree's copy instead of its own (and
numba's cache of that copy is keyed to its module name, so it cannot be imported under another). About 1 s,
only in runs that change the ballast or the start angle.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from master.errors import MasterError

MECHANICS_FOLDER = Path(__file__).resolve().parent.parent / "fmus" / "mechanics"
BALLAST = "mechanics.ballast_mass"
START_ANGLE = "mechanics.initial_boom_angle"
HOLDING_FORCE = "hydraulics.initial_cylinder_force"
DEFAULT_START_ANGLE = -0.3  # [rad] START_BOOM_ANGLE of crane_build/crane_system.py, bound in crane.ssp

_STATIC_BALANCE = (
    "import sys\n"
    "from crane_mechanics import BoomParameters, static_cylinder_force\n"
    "from crane_mechanics.fmu_variables import BALLAST_PARAMETER\n"
    "name, _, unit, _, low, high = BALLAST_PARAMETER\n"
    "ballast = float(sys.argv[2])\n"
    "if ballast > high:  # above the mechanics FMU's range; a negative one with_ballast refuses itself\n"
    "    sys.exit(f'ValueError: {name} = {ballast!r} is outside its range [{low!r}, {high!r}] {unit}')\n"
    "boom = BoomParameters.with_ballast(ballast)\n"
    "print(repr(static_cylinder_force(float(sys.argv[1]), boom)))\n"
)


def holding_force(ballast_mass: float, boom_angle: float = DEFAULT_START_ANGLE) -> float:
    """Cylinder force [N] that holds the boom with ``ballast_mass`` [kg] at rest at ``boom_angle`` [rad].

    A ballast or angle the mechanics refuse raises :class:`MasterError` with the mechanics' message (a
    ballast above the mechanics FMU's range too: the hydraulics would otherwise fail first, on a rest state
    beyond what the pump can hold).
    """
    environment = {**os.environ, "PYTHONPATH": str(MECHANICS_FOLDER)}
    done = subprocess.run(
        [sys.executable, "-c", _STATIC_BALANCE, repr(float(boom_angle)), repr(float(ballast_mass))],
        capture_output=True,
        text=True,
        env=environment,
        timeout=300,
    )
    if done.returncode != 0:
        last_line = (done.stderr.strip().splitlines() or ["no message"])[-1]
        raise MasterError(
            f"mechanics.ballast_mass = {ballast_mass!r}, mechanics.initial_boom_angle = {boom_angle!r}: "
            f"no static balance ({last_line})"
        )
    return float(done.stdout.strip())


def start_at_rest(values: dict[str, Any]) -> dict[str, Any]:
    """``values`` (``component.variable`` -> value) with the holding force of their ballast and start angle
    added, if they change either from crane.ssp's (320 kg, -0.3 rad) and do not set the force themselves;
    otherwise ``values`` unchanged (so a run at 320 kg is bit-identical to one that does not name it)."""
    thesis_ballast = 320.0  # M4 (eq B.5), the ballast crane.ssp's force holds
    ballast = float(values.get(BALLAST, thesis_ballast))
    angle = float(values.get(START_ANGLE, DEFAULT_START_ANGLE))
    if HOLDING_FORCE in values or (ballast == thesis_ballast and angle == DEFAULT_START_ANGLE):
        return values
    return {**values, HOLDING_FORCE: holding_force(ballast, angle)}

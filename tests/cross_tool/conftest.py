"""What the cross-tool tests share: the FMUs build.py writes cross-check files for.

The whole build they read (FMUs, crane.ssp, cross-check files) is tests/conftest.py's ``project_build``.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CRANE_MODELS = ("CraneController", "CraneHydraulics", "CraneMechanics")


def cross_check_models() -> tuple[str, ...]:
    """The FMUs that build.py writes cross-check files for (its ``CROSS_CHECK``), the crane's among them."""
    spec = importlib.util.spec_from_file_location("crane_build_script_cross_check", ROOT / "build.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    models = tuple(module.CROSS_CHECK)
    assert set(CRANE_MODELS) <= set(models)
    return models


CROSS_CHECK_MODELS = cross_check_models()

#!/usr/bin/env bash
# Install everything into ./.venv, build the FMUs and the system files, and run the main job.
# Safe to run again: it reuses the virtual environment and rebuilds only what build.py rebuilds.
set -euo pipefail
cd "$(dirname "$0")"

PYTHON=${PYTHON:-python3}
if ! "$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
    echo "error: Python 3.11 or newer is needed (tried '$PYTHON'; set PYTHON=/path/to/python3.11)" >&2
    exit 2
fi
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e '.[test]'

.venv/bin/python build.py

# The main job. Until the three crane FMUs exist, it runs the oscillator example system
# (a mass-spring-damper plant under PD control, two plain pythonfmu FMUs).
.venv/bin/python -m master simulate build/examples/oscillator.ssp --stop-time 5 --out out/oscillator --plot

#!/usr/bin/env bash
# Install everything into ./.venv, build the FMUs and the system files, and run the main job.
# Safe to run again: it reuses the virtual environment and rebuilds the FMUs (reproducibly).
set -euo pipefail
cd "$(dirname "$0")"

# System libraries: ecospy (a cross-tool test master) needs Intel TBB (Debian package libtbb12).
export PATH="$PATH:/usr/sbin:/sbin"  # ldconfig
if ! ldconfig -p | grep -q 'libtbb\.so\.12'; then
    if [ "$(id -u)" -eq 0 ]; then
        apt-get update -q && apt-get install -y -q libtbb12
    elif command -v sudo >/dev/null; then
        sudo apt-get update -q && sudo apt-get install -y -q libtbb12
    else
        echo "error: the system library libtbb12 is missing; install it (Debian/Ubuntu: apt-get install libtbb12)" >&2
        exit 2
    fi
fi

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

# The main job: the benchmark scenario (2800 rpm trajectory, static hold, reopening) through the
# co-simulation of the three crane FMUs; prints its figures of merit, writes out/benchmark/ with figures.
.venv/bin/python -m master run benchmark --out out/benchmark --plot

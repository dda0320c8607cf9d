#!/usr/bin/env bash
# Installs what is missing, configures and builds Release into build/ (or $RAYGATE_BUILD_DIR).
# Extra arguments go to cmake's configure step, e.g. -DRAYGATE_NATIVE=OFF. The Python module
# is built for .venv's interpreter (scripts/python-env.sh makes it).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/python-env.sh
build=${RAYGATE_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE="$PWD/${RAYGATE_VENV:-.venv}/bin/python" "$@" >/dev/null
cmake --build "$build" -j "$(nproc)"

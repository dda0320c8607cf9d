#!/usr/bin/env bash
# Installs what is missing, configures and builds Release into build/ (or $RAYGATE_BUILD_DIR).
# Extra arguments go to cmake's configure step, e.g. -DRAYGATE_NATIVE=OFF.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
build=${RAYGATE_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$build" -j "$(nproc)"

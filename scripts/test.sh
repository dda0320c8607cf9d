#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds, runs every GoogleTest case and the
# Python package's pytest files (python/tests) by CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
# PyTorch (Debian's python3-torch) is the outside reference the NnTorch and checkpoint tests
# compare against (install-deps.sh always installs python3-h5py); without it they skip, and
# fail under CI=true.
bash scripts/install-deps.sh python3-torch
bash scripts/python-env.sh  # .venv, the interpreter the module is built and tested with
bash scripts/build.sh "$@"
build=${RAYGATE_BUILD_DIR:-build}
# Passive OpenMP waits: suites run side by side, and spinning workers starve each other.
OMP_WAIT_POLICY=passive ctest --test-dir "$build" --output-on-failure -j "$(nproc)" --timeout 900

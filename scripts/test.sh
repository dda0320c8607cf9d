#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds, runs every GoogleTest case by CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh "$@"
build=${RAYGATE_BUILD_DIR:-build}
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" --timeout 900

#!/usr/bin/env bash
# The main job on the built-in small preset: installs what is missing, builds, then generates
# oracle/DAgger data, trains the Concat and GA networks, evaluates MT and ZSL and prints the
# accuracy table (also in results/small/accuracy.md). Rerunning resumes: finished cells are kept.
# Usage: bash scripts/run-small.sh [PRESET]   (PRESET: small (default) or full)
set -euo pipefail
cd "$(dirname "$0")/.."
preset=${1:-small}
bash scripts/build.sh
build=${RAYGATE_BUILD_DIR:-build}
# Two cells side by side, the cores shared between them: on 2 cores, two cells at 1 thread
# each finish sooner than one after the other at 2 threads (docs/notes/2026-12-18-two-cells-at-a-time.md).
cores=$(nproc)
jobs=$(( cores >= 2 ? 2 : 1 ))
"$build/raygate" table --config "data/experiments/$preset.json" --out "results/$preset" --jobs "$jobs" \
  --threads "$(( cores / jobs ))"

#!/usr/bin/env bash
# Runs raygate's training and inference benchmarks with each GEMM kernel in turn
# (RAYGATE_GEMM=eigen, then openblas), alternating, and prints the medians and their ratio.
#   bench/compare_gemm.sh [--model ga|concat] [--batch B] [--raygate PATH] [--steps N] [--runs R]
# The machine should be quiet: every run uses every core.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
model=ga
batch=8
raygate="$here/../build/raygate"
steps=60
runs=3
while [ $# -gt 0 ]; do
  case "$1" in
    --model) model="$2"; shift 2 ;;
    --batch) batch="$2"; shift 2 ;;
    --raygate) raygate="$2"; shift 2 ;;
    --steps) steps="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    -h|--help) sed -n '2,5p' "$0"; exit 0 ;;
    *) echo "compare_gemm.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[ -x "$raygate" ] || { echo "compare_gemm.sh: no raygate binary at $raygate (build first, or --raygate PATH)" >&2; exit 1; }

results=()
for ((i = 0; i < runs; ++i)); do
  for kernel in eigen openblas; do
    results+=("$(RAYGATE_GEMM=$kernel "$raygate" bench train --model "$model" --batch "$batch" --steps "$steps" --json)")
    results+=("$(RAYGATE_GEMM=$kernel "$raygate" bench infer --model "$model" --batch 64 --steps "$((steps / 4 + 1))" --json)")
  done
done

/usr/bin/python3 - "${results[@]}" <<'PY'
import json, statistics, sys
runs = [json.loads(a) for a in sys.argv[1:]]
def median(what, kernel, key):
    return statistics.median(r[key] for r in runs if r["bench"] == what and r["gemm_backend"] == kernel)
print("model %s, 3x168x300, %d threads, medians of %d alternating runs per kernel" % (
    runs[0]["model"], runs[0]["threads"], len(runs) // 4))
print("%-22s %10s %10s %8s" % ("", "eigen", "openblas", "ratio"))
for what, unit, batch in (("train", "samples/s", runs[0]["batch"]), ("infer", "frames/s", 64)):
    e, o = median(what, "eigen", "samples_per_second"), median(what, "openblas", "samples_per_second")
    print("%-22s %10.1f %10.1f %7.2fx" % ("%s, batch %d (%s)" % (what, batch, unit), e, o, o / e))
e, o = median("train", "eigen", "gemm_gflops"), median("train", "openblas", "gemm_gflops")
print("%-22s %10.1f %10.1f %7.2fx" % ("conv2 GEMM (GFLOP/s)", e, o, o / e))
PY

#!/usr/bin/env bash
# Runs raygate's training and inference benchmarks and the PyTorch reference of the same
# network on this machine, and prints the ratios.
#   bench/compare_torch.sh [--model ga|concat] [--raygate PATH] [--steps N]
# Needs /usr/bin/python3 with torch (Debian's python3-torch). The machine should be quiet:
# both sides use every core.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
model=ga
raygate="$here/../build/raygate"
steps=10
while [ $# -gt 0 ]; do
  case "$1" in
    --model) model="$2"; shift 2 ;;
    --raygate) raygate="$2"; shift 2 ;;
    --steps) steps="$2"; shift 2 ;;
    -h|--help) sed -n '2,6p' "$0"; exit 0 ;;
    *) echo "compare_torch.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[ -x "$raygate" ] || { echo "compare_torch.sh: no raygate binary at $raygate (build first, or --raygate PATH)" >&2; exit 1; }
/usr/bin/python3 -c 'import torch' 2>/dev/null || { echo "compare_torch.sh: /usr/bin/python3 has no torch (apt-get install python3-torch)" >&2; exit 1; }

ours_train=$("$raygate" bench train --model "$model" --batch 32 --steps "$steps" --json)
ours_infer=$("$raygate" bench infer --model "$model" --batch 64 --steps "$steps" --json)
torch=$(/usr/bin/python3 "$here/torch_reference.py" bench --model "$model" --batch 32 --infer-batch 64 --steps 5 --json)

/usr/bin/python3 - "$ours_train" "$ours_infer" "$torch" <<'PY'
import json, sys
train, infer, torch = (json.loads(a) for a in sys.argv[1:4])
print("model %s, 3x168x300, %d threads (PyTorch %s, %d threads)" % (train["model"], train["threads"], torch["torch"], torch["threads"]))
print("%-10s %14s %14s %8s" % ("", "raygate", "pytorch", "ratio"))
for what, ours, theirs, unit in (("train", train["samples_per_second"], torch["train_samples_per_second"], "samples/s"),
                                 ("infer", infer["samples_per_second"], torch["infer_frames_per_second"], "frames/s")):
    print("%-10s %14.1f %14.1f %7.1fx   (%s)" % (what, ours, theirs, ours / theirs, unit))
print("raygate share of the GEMM roofline: train %.0f%% (GEMM %.0f GFLOP/s), infer %.0f%%" % (
    100 * train["share_of_roofline"], train["gemm_gflops"], 100 * infer["share_of_roofline"]))
PY

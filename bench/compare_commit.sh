#!/usr/bin/env bash
# Checks that two raygate binaries (e.g. this tree's and an earlier commit's) write the same
# frames and labels and train to the same weights, for fixed seeds, settings given explicitly,
# the same thread count and GEMM kernel. Prints one digest line per item and exits 1 on any
# difference.
#   bench/compare_commit.sh OLD_RAYGATE NEW_RAYGATE [--threads N] [--keep DIR]
# To build an earlier commit's binary:
#   git worktree add /tmp/old COMMIT && bash /tmp/old/scripts/build.sh
set -euo pipefail
[ $# -ge 2 ] || { sed -n '2,8p' "$0"; exit 2; }
old="$1" new="$2"
shift 2
threads=2
work=""
while [ $# -gt 0 ]; do
  case "$1" in
    --threads) threads="$2"; shift 2 ;;
    --keep) work="$2"; shift 2 ;;
    *) echo "compare_commit.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
for b in "$old" "$new"; do
  [ -x "$b" ] || { echo "compare_commit.sh: no raygate binary at $b" >&2; exit 2; }
done
if [ -z "$work" ]; then
  work="$(mktemp -d)"
  trap 'rm -rf "$work"' EXIT
fi
mkdir -p "$work"

# The presets' settings, spelled so that both versions read them the same way.
settings=(--loss ce --lr 0.0004 --batch 8 --mirror --relabel 0.5 --frame-instructions 4 --drop-repeats
          --val-fraction 0.05 --epochs 2 --seed 3 --threads "$threads" --quiet)
for side in old new; do
  bin="$old"
  [ "$side" = new ] && bin="$new"
  for mode in easy medium hard; do
    oracle=direct
    [ "$mode" = hard ] && oracle=scan
    "$bin" generate --mode "$mode" --split train --episodes 24 --seed 5 --oracle "$oracle" \
      --out "$work/$side/data-$mode" --threads "$threads" >/dev/null 2>&1
  done
  "$bin" train --data "$work/$side/data-easy" --model ga "${settings[@]}" --out "$work/$side/ga.h5" >/dev/null
  "$bin" train --data "$work/$side/data-medium" --model concat "${settings[@]}" --out "$work/$side/concat.h5" >/dev/null
done

/usr/bin/python3 - "$work" <<'EOF'
import glob, hashlib, os, sys
import h5py

work = sys.argv[1]

def digests(path, skip_attrs=True):
    """SHA-256 of every dataset's bytes, by name (attributes such as the tool version or
    the recorded config are not compared)."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = hashlib.sha256(obj[()].tobytes()).hexdigest()[:16]
        f.visititems(visit)
    return out

bad = 0
def compare(label, a, b):
    global bad
    da, db = digests(a), digests(b)
    same = da == db
    bad += not same
    print(f"{'same' if same else 'DIFFERENT'}  {label}: {len(da)} datasets" +
          ("" if same else f" ({sorted(k for k in set(da) | set(db) if da.get(k) != db.get(k))[:5]})"))

for mode in ("easy", "medium", "hard"):
    olds = sorted(glob.glob(f"{work}/old/data-{mode}/*.h5"))
    news = sorted(glob.glob(f"{work}/new/data-{mode}/*.h5"))
    if len(olds) != 1 or len(news) != 1:
        print(f"DIFFERENT  {mode}: {len(olds)} and {len(news)} shards"); bad += 1; continue
    compare(f"shard {mode} (frames, labels, episodes)", olds[0], news[0])
for ck in ("ga.h5", "concat.h5"):
    compare(f"checkpoint {ck} (weights, optimiser state)", f"{work}/old/{ck}", f"{work}/new/{ck}")
sys.exit(1 if bad else 0)
EOF

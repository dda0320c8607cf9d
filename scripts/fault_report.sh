#!/usr/bin/env bash
# Runs the reliability suite (tests/reliability_*_test.cpp: kill -9, write errors, bad
# files, bad flags and configs, readers beside writers) against the built raygate and
# prints its figures: faults injected, bad inputs tried, files checked afterwards, and
# how many were lost or damaged (the suite fails unless that is 0).
#
#   scripts/fault_report.sh            # uses build/ (RAYGATE_BUILD_DIR to change)
#   JOBS=1 scripts/fault_report.sh     # one test at a time
#
# Exit status: that of the suite.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${RAYGATE_BUILD_DIR:-build}
jobs=${JOBS:-$(nproc)}
[ -f "$build/CMakeCache.txt" ] || cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
targets=$(find tests -name 'reliability_*_test.cpp' -printf '%f\n' | sed 's/\.cpp$//' | sort)
cmake --build "$build" -j "$jobs" --target raygate $targets >/dev/null

log=$(mktemp /tmp/raygate-fault-report-XXXXXX.jsonl)
trap 'rm -f "$log"' EXIT
regex=$(ctest --test-dir "$build" --show-only=json-v1 | /usr/bin/python3 -c '
import json, os, re, sys
names = [t["name"] for t in json.load(sys.stdin)["tests"]
         if os.path.basename(t.get("command", [""])[0]).startswith("reliability_")]
print("^(" + "|".join(re.escape(n) for n in names) + ")$")')
start=$(date +%s)
set +e
RAYGATE_RELIABILITY_LOG=$log OMP_WAIT_POLICY=passive \
  ctest --test-dir "$build" -R "$regex" -j "$jobs" --timeout 900 --output-on-failure >"$log.ctest" 2>&1
rc=$?
set -e
seconds=$(( $(date +%s) - start ))
grep -E "tests passed|tests failed|Failed|Not Run|Skipped" "$log.ctest" || true
[ $rc -eq 0 ] || sed -n '/The following tests FAILED/,$p' "$log.ctest"
rm -f "$log.ctest"

/usr/bin/python3 - "$log" "$seconds" "$rc" <<'EOF'
import json, sys
rows = [json.loads(line) for line in open(sys.argv[1]) if line.strip()]
seconds, rc = int(sys.argv[2]), int(sys.argv[3])
faults = {"kill -9", "write-error"}
bad = {"bad-input", "bad-flag", "bit-flip"}
def total(kinds, key="count"):
    return sum(r[key] for r in rows if r["kind"] in kinds)
print(f"\n{'kind':<16} {'count':>6} {'checked':>8} {'lost':>5}  what")
for r in sorted(rows, key=lambda r: (r["kind"], r["target"])):
    print(f"{r['kind']:<16} {r['count']:>6} {r['files_checked']:>8} {r['lost']:>5}  {r['target']}")
    if r["kind"] in ("kill -9", "bit-flip") and "extra" in r:
        print(f"{'':<37}  {json.dumps(r['extra'], sort_keys=True)}")
lost = sum(r["lost"] for r in rows)
print()
mid_run = sum(r.get("extra", {}).get("mid_run", 0) for r in rows if r["kind"] == "kill -9")
print(f"faults injected:    {total(faults)} ({total({'kill -9'})} kill -9 at random moments, {mid_run} of them "
      f"while the job ran; {total({'write-error'})} write errors)")
print(f"bad inputs tried:   {total(bad)} (commands run on a damaged file, bad flag or bad config)")
print(f"concurrent reads:   {total({'concurrent-read'})} (reads of folders and checkpoints while a writer ran)")
print(f"files checked:      {sum(r['files_checked'] for r in rows)} (intact and whole after the faults)")
print(f"lost or damaged:    {lost}" + ("  -> nothing lost" if lost == 0 and rc == 0 else ""))
print(f"suite time:         {seconds} s wall, exit {rc}")
EOF
exit $rc

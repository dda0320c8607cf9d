#!/usr/bin/env bash
# Bounded libFuzzer runs of raygate's readers of untrusted input (fuzz/): a shard file from
# fuzzed bytes, the environment config JSON, the experiment preset JSON and the training
# config a checkpoint stores. Builds fuzz/ with clang (-fsanitize=fuzzer,address,undefined)
# into build-fuzz, seeds each corpus, runs each target for a fixed time and prints, per
# target, the inputs executed and whether anything crashed (crash files: build-fuzz/artifacts).
#
#   scripts/fuzz.sh                 # 60 s per target
#   scripts/fuzz.sh 10              # 10 s per target
#   FUZZ_BUILD_DIR=/tmp/bf scripts/fuzz.sh 60 shard_reader   # one target
#
# Exit status: 0 when no target found a crash, 1 otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-60}
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(shard_reader env_config experiment_config train_config)
BUILD=${FUZZ_BUILD_DIR:-build-fuzz}
JOBS=${JOBS:-2}

if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S fuzz -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
fi
cmake --build "$BUILD" -j"$JOBS" --target fuzz_targets >/dev/null

CORPUS="$BUILD/corpus"
ARTIFACTS="$BUILD/artifacts"
mkdir -p "$ARTIFACTS"
for t in "${TARGETS[@]}"; do mkdir -p "$CORPUS/$t"; done
# Seeds: real layouts to start from (kept between runs, so the corpora grow).
[ -d "$CORPUS/shard_reader" ] && "$BUILD/make_shard_seeds" "$CORPUS/shard_reader" >/dev/null
[ -d "$CORPUS/env_config" ] && cp -n fuzz/seeds/env_config/*.json "$CORPUS/env_config/"
[ -d "$CORPUS/experiment_config" ] && cp -n data/experiments/*.json fuzz/seeds/experiment_config/*.json "$CORPUS/experiment_config/"
[ -d "$CORPUS/train_config" ] && cp -n fuzz/seeds/train_config/*.json "$CORPUS/train_config/"

export RAYGATE_FUZZ_TMP=${RAYGATE_FUZZ_TMP:-/dev/shm}
[ -w "$RAYGATE_FUZZ_TMP" ] || RAYGATE_FUZZ_TMP=/tmp
# HDF5's own error printing is turned off by the reader; leaks in HDF5's global caches are
# not ours to fix, so leak checking is off (ASan still reports every memory error).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0}

status=0
printf '%-18s %8s %10s %12s %s\n' target seconds executions exec/s result
for t in "${TARGETS[@]}"; do
  dict=()
  [ "$t" != shard_reader ] && dict=(-dict=fuzz/json.dict)
  log="$BUILD/fuzz_$t.log"
  set +e
  "$BUILD/fuzz_$t" "${dict[@]}" -max_total_time="$SECONDS_PER_TARGET" -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$ARTIFACTS/${t}-" "$CORPUS/$t" >"$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  if [ $rc -eq 0 ]; then
    result="no crash"
  else
    status=1
    result="FOUND: $(grep -m1 -E 'ERROR: (AddressSanitizer|libFuzzer|UndefinedBehaviorSanitizer)|runtime error|deadly signal|uncaught' "$log" || echo "exit $rc") (log: $log)"
  fi
  printf '%-18s %8s %10s %12s %s\n' "$t" "$SECONDS_PER_TARGET" "${execs:-?}" "${rate:-?}" "$result"
done
exit $status

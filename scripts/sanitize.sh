#!/usr/bin/env bash
# The test suite under AddressSanitizer and UndefinedBehaviorSanitizer: configures with
# -DRAYGATE_SANITIZE=ON into build-asan (or $RAYGATE_ASAN_BUILD_DIR), builds, and runs
# CTest. Any sanitizer report fails the test it happens in (UBSan does not recover; ASan
# aborts). By default the suites labelled whole-run (tests/CMakeLists.txt) are neither built
# nor run: instrumented, their whole training runs alone take longer than the rest of the
# suite. Nor are the four cases that check whole networks' arithmetic by finite differences
# or 200 training steps: 100-200 s each instrumented (8 s plain), a third of the pass, and
# their memory accesses are those of the layer and model cases that do run here.
#
#   scripts/sanitize.sh                       # every test but those above (CI)
#   scripts/sanitize.sh --all                 # every test
#   scripts/sanitize.sh 'reliability|dataset' # the test executables matching a regex
#
# Prints the build and test times at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
filter=${1:-}
whole_run=OFF
if [ "$filter" = --all ]; then
  filter=
  whole_run=ON
fi
[ -z "$filter" ] || whole_run=ON  # a regular expression may name a whole-run suite
build=${RAYGATE_ASAN_BUILD_DIR:-build-asan}
jobs=${JOBS:-$(nproc)}

t0=$(date +%s)
# -O1 keeps the instrumented suite fast enough, and -g1 (line tables, enough for the
# reports' stack traces) halves the build against -g; native code paths stay on (the
# AVX-512 kernels are what runs in production). No Python module: an instrumented one would
# need libasan preloaded into the interpreter; the C++ under it is what the suites cover.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DRAYGATE_SANITIZE=ON -DRAYGATE_PYTHON=OFF -DRAYGATE_WHOLE_RUN_TESTS=$whole_run >/dev/null
if [ -n "$filter" ]; then
  # Only the test executables the filter can select (and raygate, which they run).
  targets=$(find tests -name '*_test.cpp' -printf '%f\n' | sed 's/\.cpp$//' | grep -E "$filter" || true)
  [ -n "$targets" ] || { echo "no test executable matches '$filter'" >&2; exit 2; }
  cmake --build "$build" -j "$jobs" --target raygate $targets
else
  cmake --build "$build" -j "$jobs"
fi
t1=$(date +%s)

# HDF5, OpenMP and OpenCV keep global caches that LeakSanitizer would report at exit: leak
# checking stays off; every other ASan and UBSan report fails the test.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=1:detect_stack_use_after_return=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export OMP_WAIT_POLICY=passive
leave_out=()
[ "$whole_run" = ON ] || leave_out=(-E '^(Model\.WholeNetworkGradientMatchesFiniteDifferences|RecurrentModel\.(GradientThroughTimeMatchesFiniteDifferences(CrossEntropy|Huber)|LearnsWhatOnlyAMemoryCanTell))$')
set +e
if [ -n "$filter" ]; then
  # CTest names tests Suite.Case; select those whose executable matched the filter.
  regex=$(ctest --test-dir "$build" --show-only=json-v1 | /usr/bin/python3 -c '
import json, os, re, sys
want = re.compile(sys.argv[1])
names = [t["name"] for t in json.load(sys.stdin)["tests"]
         if want.search(os.path.basename(t.get("command", [""])[0]))]
print("^(" + "|".join(re.escape(n) for n in names) + ")$")' "$filter")
  ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 1800 -R "$regex"
else
  ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 1800 "${leave_out[@]}"
fi
rc=$?
set -e
t2=$(date +%s)
scope=${filter:-all tests}
[ "$whole_run" = ON ] || [ -n "$filter" ] || scope="all but whole-run and whole-network arithmetic"
echo "sanitize: build $((t1 - t0)) s, tests $((t2 - t1)) s ($scope), exit $rc"
exit $rc

#!/bin/bash
# make sanitize, after the build: the C++ tests, each libFuzzer harness for a fixed time from a
# seed corpus of real maps and states, and the Python smoke run, all under AddressSanitizer and
# UndefinedBehaviorSanitizer. Any report fails it.
set -euo pipefail
BUILD=$1
SECONDS_EACH=${2:-30}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
PY=$ROOT/.venv/bin/python
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
echo "== C++ tests (ASan + UBSan + LeakSanitizer)"
ASAN_OPTIONS=detect_leaks=1 "$BUILD/langrrt_tests" --gtest_brief=1 2>&1 | grep -vE "^(Debug|Info):" | tail -3
echo "== libFuzzer, ${SECONDS_EACH} s per harness"
rm -rf "$BUILD/corpus" && "$PY" "$ROOT/tests/fuzz/seed_corpus.py" "$BUILD/corpus"
for h in map state extend; do
  ASAN_OPTIONS=detect_leaks=0 "$BUILD/fuzz_$h" -max_total_time="$SECONDS_EACH" -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 "$BUILD/corpus/$h" > "$BUILD/fuzz_$h.log" 2>&1 || { tail -40 "$BUILD/fuzz_$h.log"; exit 1; }
  echo "fuzz_$h: $(grep -o 'Done [0-9]* runs' "$BUILD/fuzz_$h.log"), no finding"
done
echo "== Python smoke (the instrumented langrrt._core)"
rm -rf "$BUILD/pkg" && mkdir -p "$BUILD/pkg"
cp -r "$ROOT/python/langrrt" "$BUILD/pkg/" && cp "$BUILD"/_core*.so "$BUILD/pkg/langrrt/"
LD_PRELOAD=$(clang++ -print-file-name=libclang_rt.asan-x86_64.so) ASAN_OPTIONS=detect_leaks=0 \
  PYTHONPATH="$BUILD/pkg" "$PY" "$ROOT/tests/fuzz/smoke.py"

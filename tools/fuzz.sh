#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan) and fuzzes each for a while.
# Usage: tools/fuzz.sh [SECONDS_PER_TARGET] [BUILD_DIR]     (default 60 s, build-fuzz)
# The seed corpus is tests/fuzz/corpus/<target>/; new inputs go to BUILD_DIR/corpus/.
# Exit status: 0 when no target crashed; a crash leaves BUILD_DIR/crash-* to reproduce
# with `BUILD_DIR/tests/fuzz/fuzz_<target> BUILD_DIR/crash-...`.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds="${1:-60}"
build="${2:-$here/build-fuzz}"
cxx="$(command -v clang++-14 || command -v clang++ || true)"
cc="$(command -v clang-14 || command -v clang || true)"
if [ -z "$cxx" ]; then
  echo "fuzz: clang++ not found (apt-get install clang-14 libfuzzer-14-dev libomp-14-dev)" >&2
  exit 77
fi
cmake -S "$here" -B "$build" -DTERN_FUZZ=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_C_COMPILER="$cc" >/dev/null
cmake --build "$build" -j "$(nproc 2>/dev/null || echo 2)" --target fuzz_spec fuzz_artifact fuzz_lookup >/dev/null
status=0
for t in spec artifact lookup; do
  corpus="$build/corpus/$t"
  mkdir -p "$corpus"
  log="$build/fuzz_$t.log"
  if (cd "$build" && "$build/tests/fuzz/fuzz_$t" -max_total_time="$seconds" -max_len=8192 -timeout=10 \
        -print_final_stats=1 "$corpus" "$here/tests/fuzz/corpus/$t" >"$log" 2>&1); then
    result="ok"
  else
    result="CRASH (see $log)"
    status=1
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  echo "fuzz_$t: ${runs:-?} executions in ${seconds} s: $result"
done
exit $status

#!/usr/bin/env bash
# A user's plant through the whole pipeline, against the installed package only:
# installs tern into a staging prefix, builds examples/custom_plant (dc_servo.hpp ->
# tern_add_plant() -> tern_add_policy(... PLANTS) -> the closed-loop controller) with
# find_package(tern), runs the controller, then drives the installed tern by hand with
# the plant library: solve, sim (its success line), inspect, compile (the header must
# equal the one the build generated).
#   host      the above
#   cortex-m  also cross-builds the controller for the Cortex-M4F (the plant library is
#             still built for the host, by tern's compiler), runs it under qemu-system-arm
#             and checks that it prints what the host build printed; exit 77 (skipped)
#             without the cross tools
# Usage: custom_plant_from_install.sh BUILD_DIR WORK [host|cortex-m]
set -euo pipefail
build="$1"; work="$2"; target="${3:-host}"
src="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ "$target" = cortex-m ]; then
  for t in arm-none-eabi-gcc arm-none-eabi-g++ qemu-system-arm; do
    command -v "$t" >/dev/null 2>&1 || { echo "SKIPPED: $t is not installed (tools/setup.sh installs it)"; exit 77; }
  done
fi
t0=$(date +%s)
rm -rf "$work"; mkdir -p "$work"
cmake --install "$build" --prefix "$work/stage" >/dev/null
for f in bin/tern include/tern/plants/declare.hpp include/tern/plants/dynamics.hpp include/tern/gen/plant_library.hpp \
         include/tern/gen/plant_model.hpp include/tern/gen/plant.hpp include/tern/gen/spec.hpp include/tern/gen/fastmath.hpp \
         lib/cmake/tern/TernPlant.cmake; do
  [ -e "$work/stage/$f" ] || { echo "FAIL: $f not installed"; exit 1; }
done
tern="$work/stage/bin/tern"
cp -r "$src/examples/custom_plant" "$work/example"
cmake -S "$work/example" -B "$work/example-build" -DCMAKE_PREFIX_PATH="$work/stage" >/dev/null
cmake --build "$work/example-build" >/dev/null
lib="$work/example-build/libdc_servo.so"
[ -f "$lib" ] || { echo "FAIL: tern_add_plant() did not build $lib"; exit 1; }
# The library was compiled against the staged install only, with tern's flags.
flags="$work/example-build/CMakeFiles/dc_servo.dir/flags.make"
[ -f "$flags" ] || { echo "FAIL: no $flags"; exit 1; }
grep -q -- "$src/generator\|$src/runtime" "$flags" && { echo "FAIL: the plant library was compiled against the source tree"; exit 1; }
grep -q -- "-O3.*-fopenmp-simd" "$flags" || { echo "FAIL: the plant library is not compiled -O3 -fopenmp-simd"; cat "$flags"; exit 1; }
"$work/example-build/servo_loop" > "$work/host.txt"
cat "$work/host.txt"
grep -q "36/36 reached the target" "$work/host.txt" || { echo "FAIL: the host controller did not reach every target"; exit 1; }

# The same by hand, as the example's README shows.
cd "$work"
"$tern" --plants "$lib" spec plants | grep -q "^dc-servo" || { echo "FAIL: tern spec plants does not list dc-servo"; exit 1; }
"$tern" --plants "$lib" spec plant dc-servo > plant.txt
grep -q "speed_tolerance" plant.txt || { echo "FAIL: tern spec plant dc-servo"; cat plant.txt; exit 1; }
"$tern" --plants "$lib" spec check example/dc_servo.toml >/dev/null
rc=0; "$tern" solve --spec example/dc_servo.toml -o nolib.tern -q 2> nolib.txt || rc=$?
[ "$rc" = 3 ] && grep -q "dc-servo" nolib.txt || { echo "FAIL: without --plants the spec's plant is not refused (exit $rc)"; cat nolib.txt; exit 1; }
"$tern" --plants "$lib" solve --spec example/dc_servo.toml -o dc_servo.tern -q
TERN_PLANTS="$lib" "$tern" sim dc_servo.tern > sim.txt
cat sim.txt
"$tern" --plants "$lib" inspect dc_servo.tern > inspect.txt
grep -q "dc-servo" inspect.txt || { echo "FAIL: tern inspect does not name the plant"; cat inspect.txt; exit 1; }
"$tern" compile dc_servo.tern -o dc_servo_policy.hpp --name dc_servo --plants "$lib"
cmp dc_servo_policy.hpp example-build/tern_policies/dc_servo_policy.hpp ||
  { echo "FAIL: the header compiled by hand differs from the build's"; exit 1; }
"$tern" --plants "$lib" sim dc_servo.tern --trials 100 --json sim.json > sim100.txt
python3 - "$work/sim.json" <<'PY' || { cat sim100.txt; exit 1; }
import json, sys
j = json.load(open(sys.argv[1]))
s = j.get("summary", j)
ok, n = s.get("successes"), s.get("trials")
print(f"tern sim, 100 trials: {ok}/{n}")
sys.exit(0 if ok == n == 100 else 1)
PY

# tern bench on the spec: the child solve gets the plant library too.
"$tern" --plants "$lib" bench --quick --spec example/dc_servo.toml --format packed2 --no-valgrind \
  --json bench.json --markdown bench.md -q > /dev/null
python3 - "$work/bench.json" <<'PY' || { cat bench.md; exit 1; }
import json, sys
j = json.load(open(sys.argv[1]))
rows = [r for r in j["policies"] if r.get("plant") == "dc_servo"] if "policies" in j else []
print("tern bench --spec dc_servo.toml:", [(r.get("plant"), r.get("format"), r.get("successes"), r.get("trials")) for r in rows])
sys.exit(0 if rows and rows[0].get("successes") == rows[0].get("trials") else 1)
PY

if [ "$target" = host ]; then
  # An edited model is solved again: the artifact cache is keyed by the library too.
  cache="$work/example-build/tern_cache"
  [ "$(ls "$cache"/*.tern | wc -l)" = 1 ] || { echo "FAIL: expected one cached artifact"; ls "$cache"; exit 1; }
  sed -i 's/d.hold(0.02);  /d.hold(0.025); /' "$work/example/dc_servo.hpp"  # a default the spec overrides
  cmake --build "$work/example-build" >/dev/null
  [ "$(ls "$cache"/*.tern | wc -l)" = 2 ] || { echo "FAIL: a rebuilt plant library did not re-solve"; ls "$cache"; exit 1; }
  "$work/example-build/servo_loop" | diff "$work/host.txt" - || { echo "FAIL: the same spec and dynamics gave another loop"; exit 1; }
fi

if [ "$target" = cortex-m ]; then
  pkg="$work/stage/lib/cmake/tern"
  cmake -S "$work/example" -B "$work/example-m4" -DCMAKE_TOOLCHAIN_FILE="$pkg/arm-none-eabi.cmake" \
        -Dtern_DIR="$pkg" >/dev/null
  cmake --build "$work/example-m4" >/dev/null
  elf="$work/example-m4/servo_loop.elf"
  arm-none-eabi-readelf -h "$elf" | grep -q "Machine:.*ARM" || { echo "FAIL: $elf is not an Arm image"; exit 1; }
  arm-none-eabi-size "$elf"
  status=0
  timeout 120 qemu-system-arm -M mps2-an386 -semihosting-config enable=on,target=native -nographic \
    -monitor none -serial none -kernel "$elf" 2> "$work/m4.txt" >/dev/null || status=$?  # semihosting writes to stderr
  cat "$work/m4.txt"
  [ "$status" = 0 ] || { echo "FAIL: the Cortex-M4F image exited with status $status"; exit 1; }
  diff "$work/host.txt" "$work/m4.txt" || { echo "FAIL: the Cortex-M4F image and the host build disagree"; exit 1; }
  echo "custom plant, installed package, Cortex-M4F under QEMU = host: ok ($(( $(date +%s) - t0 )) s)"
  echo "1 passed, 0 failed"
  exit 0
fi
echo "custom plant from the installed package: plant library, tern_add_policy(PLANTS), closed loop, tern by hand: ok ($(( $(date +%s) - t0 )) s)"
echo "1 passed, 0 failed"

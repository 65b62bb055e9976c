#!/usr/bin/env bash
# Installs tern into a staging prefix and builds examples/firmware_controller against
# it with find_package(tern) + tern_add_policy(), then runs it.
#   host      builds and runs it on the host; edits the spec and checks that only then
#             the header is regenerated
#   cortex-m  cross-builds it for the Cortex-M4F (the installed arm-none-eabi.cmake and
#             tern_qemu_board()), runs it under qemu-system-arm and checks that it prints
#             what the host build prints; exit 77 (skipped) without the cross tools
# Usage: install_and_use.sh BUILD_DIR WORK [host|cortex-m]
set -euo pipefail
build="$1"; work="$2"; target="${3:-host}"
src="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ "$target" = cortex-m ]; then
  for t in arm-none-eabi-gcc arm-none-eabi-g++ qemu-system-arm; do
    command -v "$t" >/dev/null 2>&1 || { echo "SKIPPED: $t is not installed (tools/setup.sh installs it)"; exit 77; }
  done
fi
rm -rf "$work"; mkdir -p "$work"
cmake --install "$build" --prefix "$work/stage" >/dev/null
[ -x "$work/stage/bin/tern" ] || { echo "FAIL: tern not installed"; exit 1; }
[ -f "$work/stage/include/tern/policy.hpp" ] || { echo "FAIL: runtime headers not installed"; exit 1; }
[ -f "$work/stage/include/tern/fw/controller.hpp" ] || { echo "FAIL: controller header not installed"; exit 1; }
cp -r "$src/examples/firmware_controller" "$work/example"
cmake -S "$work/example" -B "$work/example-build" -DCMAKE_PREFIX_PATH="$work/stage" >/dev/null
cmake --build "$work/example-build" >/dev/null
"$work/example-build/controller" > "$work/host.txt"
cat "$work/host.txt"
grep -qx ok "$work/host.txt" || { echo "FAIL: the host build did not print ok"; exit 1; }

if [ "$target" = cortex-m ]; then
  pkg="$work/stage/lib/cmake/tern"
  cmake -S "$work/example" -B "$work/example-m4" -DCMAKE_TOOLCHAIN_FILE="$pkg/arm-none-eabi.cmake" \
        -Dtern_DIR="$pkg" >/dev/null
  cmake --build "$work/example-m4" >/dev/null
  elf="$work/example-m4/controller.elf"
  file "$elf" 2>/dev/null | grep -q "ARM" || arm-none-eabi-readelf -h "$elf" | grep -q "Machine:.*ARM" ||
    { echo "FAIL: $elf is not an Arm image"; exit 1; }
  arm-none-eabi-size "$elf"
  status=0
  timeout 120 qemu-system-arm -M mps2-an386 -semihosting-config enable=on,target=native -nographic \
    -monitor none -serial none -kernel "$elf" 2> "$work/m4.txt" >/dev/null || status=$?  # semihosting writes to stderr
  cat "$work/m4.txt"
  [ "$status" = 0 ] || { echo "FAIL: the Cortex-M4F image exited with status $status"; exit 1; }
  diff "$work/host.txt" "$work/m4.txt" || { echo "FAIL: the Cortex-M4F image and the host build disagree"; exit 1; }
  echo "installed package, cross build with tern_qemu_board(), Cortex-M4F under QEMU = host: ok"
  echo "1 passed, 0 failed"
  exit 0
fi

header="$work/example-build/tern_policies/pendulum_policy.hpp"
before=$(stat -c %Y "$header")
sleep 1.1
cmake --build "$work/example-build" >/dev/null   # nothing changed: no regeneration
[ "$(stat -c %Y "$header")" = "$before" ] || { echo "FAIL: header regenerated without a change"; exit 1; }
sed -i 's/^torque = 5.0/torque = 4.0/' "$work/example/pendulum.toml"
cmake --build "$work/example-build" >/dev/null   # the spec changed: regenerate
grep -q "kTorque = 0x1p+2f" "$header" || { echo "FAIL: editing the spec did not regenerate the header"; exit 1; }
"$work/example-build/controller" >/dev/null
echo "installed package, find_package(tern), tern_add_policy(): ok"
echo "1 passed, 0 failed"

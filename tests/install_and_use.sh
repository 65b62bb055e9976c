#!/usr/bin/env bash
# Installs tern into a staging prefix and builds examples/firmware_controller against
# it with find_package(tern) + tern_add_policy(), then runs it; edits the spec and
# checks that only then the header is regenerated. Usage: install_and_use.sh BUILD_DIR WORK
set -euo pipefail
build="$1"; work="$2"
src="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
rm -rf "$work"; mkdir -p "$work"
cmake --install "$build" --prefix "$work/stage" >/dev/null
[ -x "$work/stage/bin/tern" ] || { echo "FAIL: tern not installed"; exit 1; }
[ -f "$work/stage/include/tern/policy.hpp" ] || { echo "FAIL: runtime headers not installed"; exit 1; }
cp -r "$src/examples/firmware_controller" "$work/example"
cmake -S "$work/example" -B "$work/example-build" -DCMAKE_PREFIX_PATH="$work/stage" >/dev/null
cmake --build "$work/example-build" >/dev/null
"$work/example-build/controller"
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

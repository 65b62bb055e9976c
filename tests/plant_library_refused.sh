#!/usr/bin/env bash
# A bad plant library is refused with one clear message that names the file and the
# piece at fault, exit 3, whatever the verb: a file that is not a shared object, a
# missing file, a shared object without tern's entry points, a library built for
# another tern (ABI string), and plants whose declaration is incomplete (no name; two
# state dimensions but one axis; a symmetry the model lacks). The libraries are tests/plant_libraries/, built by
# tests/CMakeLists.txt (the last three with tern_add_plant()).
# Usage: plant_library_refused.sh TERN WORK NO_ENTRY.so WRONG_ABI.so NO_NAME.so AXIS_MISMATCH.so FALSE_SYMMETRY.so
set -euo pipefail
tern="$1"; work="$2"; no_entry="$3"; wrong_abi="$4"; no_name="$5"; axis_mismatch="$6"; false_symmetry="$7"
rm -rf "$work"; mkdir -p "$work"
echo "not a shared object" > "$work/not_a_library.so"
pass=0; fail=0
# expect LIBRARY PIECE... : tern --plants LIBRARY spec plants fails with exit 3 and a
# message holding the file's path and every PIECE.
expect() {
  local lib="$1"; shift
  local rc=0
  "$tern" --plants "$lib" spec plants > "$work/out.txt" 2> "$work/err.txt" || rc=$?
  local ok=1
  [ "$rc" = 3 ] || ok=0
  grep -qF -- "$lib" "$work/err.txt" || ok=0
  for piece in "$@"; do grep -qF -- "$piece" "$work/err.txt" || ok=0; done
  if [ "$ok" = 1 ]; then
    pass=$((pass + 1)); echo "refused as expected: $(head -c 300 "$work/err.txt" | tr '\n' ' ')"
  else
    fail=$((fail + 1)); echo "FAIL: $lib: exit $rc (want 3 and a message naming the file and: $*)"; cat "$work/err.txt"
  fi
}
expect "$work/not_a_library.so" "cannot load plant library"
expect "$work/missing.so" "cannot load plant library"
expect "$no_entry" "is not a tern plant library" "tern_plant_library_abi"
expect "$wrong_abi" "built for another tern or compiler" "tern-plants/0 (another compiler)" "rebuild it"
expect "$no_name" "no name" "d.plant("
expect "$axis_mismatch" "axis-mismatch" "declares 1 axes but kDims = 2"
expect "$false_symmetry" "false-symmetry" "declares the symmetry x -> -x, u -> -u, but the model does not have it"
# TERN_PLANTS goes the same way, and so does --plants=FILE with another verb.
rc=0; TERN_PLANTS="$wrong_abi" "$tern" spec list > /dev/null 2> "$work/err.txt" || rc=$?
if [ "$rc" = 3 ] && grep -qF "$wrong_abi" "$work/err.txt"; then pass=$((pass + 1)); else
  fail=$((fail + 1)); echo "FAIL: TERN_PLANTS=$wrong_abi: exit $rc"; cat "$work/err.txt"; fi
rc=0; "$tern" spec show pendulum "--plants=$no_name" > /dev/null 2> "$work/err.txt" || rc=$?
if [ "$rc" = 3 ] && grep -qF "$no_name" "$work/err.txt"; then pass=$((pass + 1)); else
  fail=$((fail + 1)); echo "FAIL: --plants=$no_name after the verb: exit $rc"; cat "$work/err.txt"; fi
# Nothing was registered by a refused library: a good run afterwards is unaffected.
"$tern" spec plants > "$work/out.txt"
if grep -q "axis-mismatch\|wrong-abi" "$work/out.txt"; then fail=$((fail + 1)); echo "FAIL: a refused plant is listed"; else pass=$((pass + 1)); fi
echo "$pass passed, $fail failed"
[ "$fail" = 0 ]

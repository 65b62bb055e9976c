#!/usr/bin/env bash
# tools/bank.py: one spec and artifact per combination of factors, each with its scaled
# parameter, and the `tern sim --bank` command it prints runs and picks the heavy
# pendulum's policy on a heavy plant.
# Usage: bank_tool_solves_each_model.sh TERN SOURCE_DIR WORK
set -euo pipefail
tern="$1"; src="$2"; work="$3"
rm -rf "$work"; mkdir -p "$work"
py=/usr/bin/python3
[ -x "$py" ] || { echo "no $py: skipped"; exit 77; }
cmd=$("$py" "$src/tools/bank.py" --tern "$tern" --preset pendulum --vary m --factors 1,1.5 --out "$work")
echo "$cmd"
grep -q '^m = 1.5$' "$work/pendulum-mx1.5.toml" || { echo "FAIL: the m x 1.5 spec does not say m = 1.5"; exit 1; }
grep -q '^m = 1.0$' "$work/pendulum-mx1.toml" || { echo "FAIL: the nominal spec does not say m = 1.0"; exit 1; }
[ -f "$work/pendulum-mx1.tern" ] && [ -f "$work/pendulum-mx1.5.tern" ] || { echo "FAIL: an artifact is missing"; exit 1; }
case "$cmd" in *"pendulum-mx1.tern --bank $work/pendulum-mx1.5.tern") ;; *) echo "FAIL: unexpected command"; exit 1;; esac
out=$($cmd --trials 40 --seed 5 --param-scale m=1.5)
echo "$out"
echo "$out" | grep -q "policy in use at the end: 0:0 1:40" || { echo "FAIL: the bank did not settle on the heavy model's policy"; exit 1; }
# Solving again keeps the artifacts (same spec text).
before=$(stat -c %Y "$work/pendulum-mx1.5.tern")
"$py" "$src/tools/bank.py" --tern "$tern" --preset pendulum --vary m --factors 1,1.5 --out "$work" > /dev/null
[ "$(stat -c %Y "$work/pendulum-mx1.5.tern")" = "$before" ] || { echo "FAIL: an artifact was solved again"; exit 1; }
echo "ok"

#!/usr/bin/env bash
# tools/bank.py: one spec and artifact per combination of factors, each with its scaled
# parameter, and the `tern sim --bank` command it prints runs and picks the heavy
# pendulum's policy on a heavy plant; from a spec file too; --check-rates leaves out a
# policy that fails its own model (the preset grid's l x 0.8 pendulum at 50 Hz).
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
# From a spec file: its name stems the models' names.
"$tern" spec show pendulum | sed 's/^name = "pendulum"/name = "mine"/' > "$work/mine.toml"
cmd=$("$py" "$src/tools/bank.py" --tern "$tern" --spec "$work/mine.toml" --vary m --factors 1,1.5 --out "$work/spec")
case "$cmd" in *"mine-mx1.tern --bank $work/spec/mine-mx1.5.tern") ;; *) echo "FAIL: unexpected command from --spec: $cmd"; exit 1;; esac
grep -q '^name = "mine-mx1.5"$' "$work/spec/mine-mx1.5.toml" || { echo "FAIL: the spec's name was not stemmed"; exit 1; }
# --check-rates: the l x 0.8 policy fails its own model at 50 Hz (65-69%): left out, said on stderr.
cmd=$("$py" "$src/tools/bank.py" --tern "$tern" --preset pendulum --vary l --factors 0.8,1 --out "$work/check" \
      --check-rates 50 --check-trials 40 --min-success 0.95 2> "$work/check.err")
cat "$work/check.err"
case "$cmd" in *"pendulum-lx1.tern") ;; *) echo "FAIL: the failing policy stayed in the bank: $cmd"; exit 1;; esac
grep -q "left out $work/check/pendulum-lx0.8.tern" "$work/check.err" || { echo "FAIL: no word of the policy left out"; exit 1; }
# A policy that passes stays: the same check at 5 Hz, where l x 0.8 reaches the goal.
cmd=$("$py" "$src/tools/bank.py" --tern "$tern" --preset pendulum --vary l --factors 0.8,1 --out "$work/check" \
      --check-rates 5 --check-trials 40 --min-success 0.95 2> /dev/null)
case "$cmd" in *"--bank $work/check/pendulum-lx0.8.tern") ;; *) echo "FAIL: a passing policy was left out: $cmd"; exit 1;; esac
# --models: only the listed models, named as their combination would be; --primary: the
# printed command starts from that artifact, and no nominal member is solved.
cmd=$("$py" "$src/tools/bank.py" --tern "$tern" --preset pendulum --vary m,l --models "m=1.5;m=1.5,l=0.9" \
      --primary "$work/pendulum-mx1.tern" --out "$work/models")
case "$cmd" in
  *"sim $work/pendulum-mx1.tern --bank $work/models/pendulum-mx1.5-lx1.tern --bank $work/models/pendulum-mx1.5-lx0.9.tern") ;;
  *) echo "FAIL: unexpected command from --models: $cmd"; exit 1;;
esac
[ "$(ls "$work/models"/*.tern | wc -l)" = 2 ] || { echo "FAIL: --models solved other models"; ls "$work/models"; exit 1; }
grep -q '^l = 0.9$' "$work/models/pendulum-mx1.5-lx0.9.toml" || { echo "FAIL: the l x 0.9 spec does not say l = 0.9"; exit 1; }
# Without the nominal model or --primary, bad pairs, or both ways of listing models: refused.
for bad in "--models m=1.5" "--models m=1.5,q=2 --primary $work/pendulum-mx1.tern" \
           "--models m=x --primary $work/pendulum-mx1.tern" "--models m=1 --factors 1,2"; do
  if "$py" "$src/tools/bank.py" --tern "$tern" --preset pendulum --vary m,l $bad --out "$work/bad" 2> "$work/bad.err"; then
    echo "FAIL: bank.py accepted $bad"; exit 1
  fi
  grep -q "^bank: " "$work/bad.err" || { echo "FAIL: no clear error for $bad"; cat "$work/bad.err"; exit 1; }
done
echo "ok"

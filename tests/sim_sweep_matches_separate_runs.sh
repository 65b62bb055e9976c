#!/usr/bin/env bash
# `tern sim --sweep NAME=LO:HI:N` gives, at each factor, exactly what a separate
# `tern sim --param-scale NAME=FACTOR` run gives (successes and times to goal), and
# `--sweep-values NAME=LO:HI:N` what separate `--param NAME=VALUE` runs give; and a sweep
# can fail: a factor far off the model, or strong friction, loses trials.
# Usage: sim_sweep_matches_separate_runs.sh TERN WORK
set -euo pipefail
tern="$1"; work="$2"
rm -rf "$work"; mkdir -p "$work"
"$tern" solve --preset pendulum -o "$work/p.tern" -q
common=(--trials 80 --rate 50 --seed 3)
fail=0

# check SWEEP_OPTION SWEEP SEPARATE_OPTION COLUMN: every CSV row against a separate run,
# given the factor (column 2) or the value (column 3).
check() {
  local option="$1" sweep="$2" separate="$3" column="$4" csv="$work/sweep$1.csv" rows=0
  "$tern" sim "$work/p.tern" "${common[@]}" "$option" "$sweep" --sweep-csv "$csv" > "$work/sweep$1.txt"
  cat "$work/sweep$1.txt"
  while IFS=, read -r name factor value trials successes rate median p90; do
    [ "$name" = parameter ] && continue
    rows=$((rows + 1))
    local at="$factor"; [ "$column" = 3 ] && at="$value"
    "$tern" sim "$work/p.tern" "${common[@]}" "$separate" "$name=$at" --json "$work/one.json" -q > /dev/null
    got=$(/usr/bin/python3 -c 'import json,sys; m=json.load(open(sys.argv[1]))["runs"][0]; print(m["successes"], m["t_goal_median_s"], m["t_goal_p90_s"])' "$work/one.json")
    want="$successes $median $p90"
    # The JSON prints times to 9 digits as the CSV does; compare them as numbers.
    if /usr/bin/python3 -c 'import sys; a=sys.argv[1].split(); b=sys.argv[2].split(); sys.exit(0 if int(a[0])==int(b[0]) and all((x in ("None","nan") and y in ("None","nan","-1")) or abs(float(x)-float(y))<=1e-9*max(1,abs(float(y))) for x,y in zip(a[1:],b[1:])) else 1)' "$got" "$want"; then
      echo "$name = $at: sweep $want = separate run $got"
    else
      echo "FAIL: $name = $at: sweep row '$want', separate run '$got'"; fail=1
    fi
  done < "$csv"
  [ "$rows" = 4 ] || { echo "FAIL: $rows rows in $csv, expected 4"; fail=1; }
  lowest=$(awk -F, 'NR > 1 { if (min == "" || $5 < min) min = $5 } END { print min }' "$csv")
  [ "$lowest" -lt 80 ] || { echo "FAIL: $option $sweep lost no trial (lowest $lowest/80): the sweep cannot fail"; fail=1; }
}
check --sweep l=0.5:1.9:4 --param-scale 2
check --sweep-values cf=0:3:4 --param 3   # Coulomb friction up to 3 N m against a 5 N m motor
[ "$fail" = 0 ] && echo "1 passed, 0 failed"
exit "$fail"

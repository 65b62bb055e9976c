#!/usr/bin/env bash
# `tern sim --sweep NAME=LO:HI:N` gives, at each factor, exactly what a separate
# `tern sim --param-scale NAME=FACTOR` run gives (successes and times to goal), and a
# sweep can fail: a factor far off the model loses trials.
# Usage: sim_sweep_matches_separate_runs.sh TERN WORK
set -euo pipefail
tern="$1"; work="$2"
rm -rf "$work"; mkdir -p "$work"
"$tern" solve --preset pendulum -o "$work/p.tern" -q
common=(--trials 80 --rate 50 --seed 3)
"$tern" sim "$work/p.tern" "${common[@]}" --sweep l=0.5:1.9:4 --sweep-csv "$work/sweep.csv" > "$work/sweep.txt"
cat "$work/sweep.txt"
fail=0; rows=0
while IFS=, read -r name factor value trials successes rate median p90; do
  [ "$name" = parameter ] && continue
  rows=$((rows + 1))
  "$tern" sim "$work/p.tern" "${common[@]}" --param-scale "l=$factor" --json "$work/one.json" -q > /dev/null
  got=$(/usr/bin/python3 -c 'import json,sys; m=json.load(open(sys.argv[1]))["runs"][0]; print(m["successes"], m["t_goal_median_s"], m["t_goal_p90_s"])' "$work/one.json")
  want="$successes $median $p90"
  # The JSON prints times to 9 digits as the CSV does; compare them as numbers.
  if /usr/bin/python3 -c 'import sys; a=sys.argv[1].split(); b=sys.argv[2].split(); sys.exit(0 if int(a[0])==int(b[0]) and all((x in ("None","nan") and y in ("None","nan","-1")) or abs(float(x)-float(y))<=1e-9*max(1,abs(float(y))) for x,y in zip(a[1:],b[1:])) else 1)' "$got" "$want"; then
    echo "l x $factor: sweep $want = separate run $got"
  else
    echo "FAIL: l x $factor: sweep row '$want', separate run '$got'"; fail=1
  fi
done < "$work/sweep.csv"
[ "$rows" = 4 ] || { echo "FAIL: $rows rows in the sweep CSV, expected 4"; exit 1; }
lowest=$(awk -F, 'NR > 1 { if (min == "" || $5 < min) min = $5 } END { print min }' "$work/sweep.csv")
[ "$lowest" -lt 80 ] || { echo "FAIL: no factor lost a trial (lowest $lowest/80): the sweep cannot fail"; fail=1; }
[ "$fail" = 0 ] && echo "1 passed, 0 failed"
exit "$fail"

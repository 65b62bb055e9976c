#!/usr/bin/env bash
# tools/tradeoff.py: the margin it writes reaches the solve and the table (a wider margin
# gives a smaller blocks table than m = 0; packed2 is the same policy whatever the margin),
# and its CSV rows are the `tern sim` runs it names (same successes and times as a
# direct run on the same artifact).
# Usage: tradeoff_margin_reaches_the_table.sh TERN SOURCE_DIR WORK
set -euo pipefail
tern="$1"; src="$2"; work="$3"
rm -rf "$work"; mkdir -p "$work"
py=/usr/bin/python3
[ -x "$py" ] || { echo "no $py: skipped"; exit 77; }
"$py" "$src/tools/tradeoff.py" --tern "$tern" --out "$work" --preset pendulum --margins holds:0,holds:1 \
  --trials 40 --rates policy > "$work/out.txt"
cat "$work/out.txt"
grep -q '^admissible_holds = 1.0$' "$work/pendulum.holds1.toml" || { echo "FAIL: the holds:1 spec has no admissible_holds = 1.0"; exit 1; }
"$tern" sim "$work/pendulum.holds1.tern" --format blocks --trials 40 --json "$work/direct.json" > /dev/null
"$py" - "$work/tradeoff.csv" "$work/direct.json" <<'PY'
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
direct = json.load(open(sys.argv[2]))
def one(margin, fmt):
    r = [r for r in rows if r["margin"] == margin and r["format"] == fmt]
    assert len(r) == 1, f"{len(r)} rows for {margin} {fmt}"
    return r[0]
p2, b0, b1 = one("—", "packed2"), one("holds:0", "blocks"), one("holds:1", "blocks")
ok = True
if int(p2["data_bytes"]) != 324:
    print(f"FAIL: packed2 of the pendulum is {p2['data_bytes']} B, not 324"); ok = False
if not int(b1["data_bytes"]) < int(b0["data_bytes"]):
    print(f"FAIL: blocks at holds:1 ({b1['data_bytes']} B) not smaller than at holds:0 ({b0['data_bytes']} B)"); ok = False
for k in ("successes", "t_goal_median_s", "t_goal_p90_s"):
    if abs(float(b1[k]) - float(direct[k])) > 1e-9 * max(1.0, abs(float(direct[k]))):
        print(f"FAIL: holds:1 blocks {k}: CSV {b1[k]}, direct tern sim {direct[k]}"); ok = False
print("1 passed, 0 failed" if ok else "failed")
sys.exit(0 if ok else 1)
PY

#!/usr/bin/env bash
# The whole pipeline, start to finish:
#   set up (packages, build) -> solve the pendulum and acrobot presets -> compile the
#   policies into C++ headers -> build the firmware controller against those headers
#   -> simulate it in closed loop by the seed report's protocol -> figures.
#
# Usage: tools/demo.sh [--quick] [--reuse] [--out DIR] [--build DIR]
#   --quick    skip the acrobot (its solve takes a minute or more); also TERN_DEMO_QUICK=1
#   --reuse    use DIR/acrobot.tern when it exists and reads as a valid artifact, instead of solving
#   --out      where the outputs go (default: out/)
#   --build    the build folder (default: build/)
# Environment: TERN_DEMO_SKIP_SETUP=1 skips tools/setup.sh (the build is current);
#              TERN_JOBS=N builds with N jobs (default: all cores).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
quick="${TERN_DEMO_QUICK:-0}"
reuse=0
out="$here/out"
build="$here/build"
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) quick=1 ;;
    --reuse) reuse=1 ;;
    --out) out="$2"; shift ;;
    --build) build="$2"; shift ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "demo: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done
mkdir -p "$out"
out="$(cd "$out" && pwd)"
py=/usr/bin/python3  # Debian's Python, which has matplotlib (not a pyenv python3 on PATH)
step() { printf '\n==== %s\n' "$*"; }

jobs="${TERN_JOBS:-$(nproc 2>/dev/null || echo 2)}"
if [ "${TERN_DEMO_SKIP_SETUP:-0}" = 1 ]; then
  step "setup skipped (TERN_DEMO_SKIP_SETUP=1): using $build as it is"
  cmake --build "$build" --target tern -j "$jobs"
else
  step "setup: packages and build ($build)"
  "$here/tools/setup.sh" "$build"
fi
tern="$build/tools/tern"

plants=(pendulum)
[ "$quick" = 1 ] || plants+=(acrobot)

step "solve"
"$tern" solve --preset pendulum -o "$out/pendulum.tern"
if [ "$quick" != 1 ]; then
  if [ "$reuse" = 1 ] && [ -f "$out/acrobot.tern" ] && "$tern" inspect "$out/acrobot.tern" >/dev/null 2>&1; then
    echo "reusing $out/acrobot.tern (--reuse)"
  else
    echo "solving the acrobot (30.2 M states; a minute or more on 2 cores; --quick skips it)"
    "$tern" solve --preset acrobot -o "$out/acrobot.tern"
  fi
fi

step "compile the policies into C++ headers"
headers=""
for p in "${plants[@]}"; do
  "$tern" compile "$out/$p.tern" -o "$out/${p}_policy.hpp" --name "$p"
  headers="${headers:+$headers;}$out/${p}_policy.hpp"
done

step "build the firmware controller against the generated headers"
cmake -S "$here" -B "$build" -DTERN_FW_POLICY_HEADERS="$headers" >/dev/null
for p in "${plants[@]}"; do
  cmake --build "$build" --target "tern_fw_sim_$p" -j "$jobs"
done

summary=()
declare -A gif_trial
for p in "${plants[@]}"; do
  step "simulate $p: the seed report's protocol (tern sim, table viewed in memory)"
  "$tern" sim "$out/$p.tern" --json "$out/${p}_sim.json" --csv "$out/${p}_trials.csv"
  step "simulate $p: the firmware built against $out/${p}_policy.hpp"
  "$build/firmware_sim/tern_fw_sim_$p" "$out/$p.tern" --csv "$out/${p}_trials_firmware.csv" \
    --json "$out/${p}_sim_firmware.json"
  if cmp -s "$out/${p}_trials.csv" "$out/${p}_trials_firmware.csv"; then
    same="identical per-trial results"
  else
    same="PER-TRIAL RESULTS DIFFER"
  fi
  echo "header-built firmware vs tern sim: $same"
  step "compare $p: lookups x rates"
  "$tern" sim "$out/$p.tern" --compare --json "$out/${p}_compare.json" --csv "$out/${p}_compare_trials.csv" -q
  rate=$("$py" -c 'import json,sys; print("%.1f%%" % (100 * json.load(open(sys.argv[1]))["success_rate"]))' \
    "$out/${p}_sim.json")
  summary+=("$p: success $rate (seed report's protocol, 5 Hz, nearest); firmware build: $same")

  step "figures for $p"
  # One successful and one failed trial (when there is one), for the trajectory figures.
  pick='NR == 1 { for (i = 1; i <= NF; ++i) if ($i == "success") c = i; next } $c == want { print $1; exit }'
  ok=$(awk -F, -v want=1 "$pick" "$out/${p}_trials.csv")
  bad=$(awk -F, -v want=0 "$pick" "$out/${p}_trials.csv")
  height=()
  [ "$p" = acrobot ] && height=(--height 2.0)
  for t in $ok $bad; do
    "$tern" sim "$out/$p.tern" --trials 1 -q --trajectory "$t" --trajectory-csv "$out/${p}_trajectory_$t.csv" >/dev/null
    "$py" "$here/tools/plot.py" trajectory "$out/${p}_trajectory_$t.csv" ${height[@]+"${height[@]}"} -o "$out/${p}_trajectory_$t.png"
  done
  [ -n "$bad" ] || echo "(no failed $p trial to plot)"
  gif_trial[$p]="${ok:-0}"
  "$tern" export "$out/$p.tern" --policy-npy "$out/${p}_policy.npy"
  "$py" "$here/tools/plot.py" policy "$out/${p}_policy.npy" -o "$out/${p}_policy.png"
  "$py" "$here/tools/plot.py" success-map "$out/${p}_trials.csv" -o "$out/${p}_success_map.png"
done
logs=()
for p in "${plants[@]}"; do logs+=("$out/$p.tern.log.csv"); done
"$py" "$here/tools/plot.py" convergence "${logs[@]}" -o "$out/convergence.png"

step "animations: one GIF per plant (python3 -m tern.plot, the Python module of this build)"
pydir="$build/generator/python"
if compgen -G "$pydir/tern/_tern*.so" >/dev/null && "$py" -c "import matplotlib, PIL" 2>/dev/null; then
  anim=("${plants[@]}")
  for p in cartpole furuta; do  # seconds each: solved here for their animations only
    "$tern" solve --preset "$p" -o "$out/$p.tern" -q
    anim+=("$p")
  done
  for p in "${anim[@]}"; do
    PYTHONPATH="$pydir" "$py" -m tern.plot "$out/$p.tern" -o "$out/${p}_trial.gif" --trial "${gif_trial[$p]:-0}"
  done
else
  echo "(skipped: the Python module is not built (pybind11-dev python3-pybind11 python3-dev), or matplotlib/Pillow missing)"
fi

step "done"
for line in "${summary[@]}"; do echo "$line"; done
cat <<EOF

Outputs in $out:
  *.tern, *.tern.log.csv         solved artifacts and their per-sweep logs
  *_policy.hpp                   the generated headers (what firmware includes)
  *_sim.json, *_trials.csv       tern sim metrics (success_rate, times, settings) and per-trial rows
  *_trials_firmware.csv          the same trials from the firmware built against the header
  *_compare.json                 nearest/vote x {5 Hz, 50 Hz}
  *_trajectory_N.csv/.png        one successful (and one failed) trial
  *_policy.png, *_success_map.png, convergence.png   figures
  *_trial.gif                    a successful trial animated, per plant (pendulum, acrobot, cartpole, furuta)
Firmware simulators: $build/firmware_sim/tern_fw_sim_<name> (built from firmware_sim/header_sil/ against the headers).
EOF

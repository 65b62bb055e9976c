#!/usr/bin/env bash
# Writes what tern produces for a few presets, and a manifest of their SHA-256 sums, so
# that a redesign can show its behaviour is byte-identical:
#
#   tools/snapshot.sh BUILD_DIR OUT_DIR [PRESET ...]     (default: pendulum pendulum-4d acrobot-small)
#   diff OLD/manifest.sha256 NEW/manifest.sha256
#
# Per preset: the artifact (`tern solve`, 1 and 2 threads), its inspection, the generated
# headers for every format x table storage (with the .bin/.S of incbin), and the per-trial
# CSVs of `tern sim` (nearest and vote, policy rate and 50 Hz, every format), and the firmware
# image's configuration (`tern embedded config`).
# Times go to OUT_DIR/times.txt, outside the manifest.
set -euo pipefail
build="${1:?usage: tools/snapshot.sh BUILD_DIR OUT_DIR [PRESET ...]}"
out="${2:?usage: tools/snapshot.sh BUILD_DIR OUT_DIR [PRESET ...]}"
shift 2
presets=("$@")
[ ${#presets[@]} -gt 0 ] || presets=(pendulum pendulum-4d acrobot-small)
tern="$(cd "$build" && pwd)/tools/tern"
[ -x "$tern" ] || { echo "snapshot: no $tern (build first)" >&2; exit 2; }
mkdir -p "$out"
: > "$out/times.txt"
formats=(packed2 base3 blocks blocks-flat runs auto)
forms=(array string incbin)
for p in "${presets[@]}"; do
  d="$out/$p"
  mkdir -p "$d"
  start=$(date +%s.%N)
  "$tern" solve --preset "$p" -o "$d/$p.tern" --threads 2 -q
  echo "$p solve $(echo "$(date +%s.%N) - $start" | bc) s" >> "$out/times.txt"
  "$tern" solve --preset "$p" -o "$d/$p.t1.tern" --threads 1 -q
  cmp "$d/$p.tern" "$d/$p.t1.tern" || { echo "snapshot: $p differs between 1 and 2 threads" >&2; exit 1; }
  rm "$d/$p.t1.tern" "$d"/*.log.csv  # the logs hold timings
  (cd "$d" && "$tern" inspect "$p.tern" > inspect.txt)
  for f in "${formats[@]}"; do
    for s in "${forms[@]}"; do
      "$tern" compile "$d/$p.tern" -o "$d/$p.$f.$s.hpp" --name snap --format "$f" --table-form "$s" 2> /dev/null
    done
  done
  "$tern" compile "$d/$p.tern" -o "$d/$p.lossless.hpp" --name snap --format blocks --lossless 2> /dev/null
  for rate in default 50; do
    ra=(); [ "$rate" = default ] || ra=(--rate "$rate")
    for l in nearest vote; do
      "$tern" sim "$d/$p.tern" --trials 100 --seed 3 --lookup "$l" "${ra[@]}" --csv "$d/sim.$l.$rate.csv" -q > /dev/null
    done
  done
  for f in "${formats[@]}"; do
    "$tern" sim "$d/$p.tern" --trials 100 --seed 3 --format "$f" --csv "$d/sim.format-$f.csv" -q > /dev/null
  done
  # The firmware image's configuration (plants the image models).
  (cd "$d" && "$tern" embedded config "$p.tern" -o image_config.hpp --trials 4 2> /dev/null) || rm -f "$d/image_config.hpp"
  "$tern" sim "$d/$p.tern" --trials 50 --seed 5 --noise-angle 0.5 --noise-velocity 2 --delay-ticks 1 \
      --param-error 5 --disturbance-rate 0.5 --disturbance-torque 1 --csv "$d/sim.perturbed.csv" -q > /dev/null
done
(cd "$out" && find . -type f ! -name manifest.sha256 ! -name times.txt | LC_ALL=C sort | xargs sha256sum) \
  > "$out/manifest.sha256"
echo "snapshot: $(wc -l < "$out/manifest.sha256") files in $out/manifest.sha256"

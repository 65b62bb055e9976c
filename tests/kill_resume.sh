#!/usr/bin/env bash
# A solve killed with SIGKILL mid-sweep and resumed ends with an artifact byte-identical
# to an uninterrupted solve. Usage: kill_resume.sh TERN WORKDIR
set -euo pipefail
tern="$1"; work="$2"
rm -rf "$work"; mkdir -p "$work"; cd "$work"
"$tern" solve --preset pendulum-4d -o ref.tern -q --threads 2
"$tern" solve --preset pendulum-4d -o run.tern -q --threads 1 --checkpoint-every 0.0001 &
pid=$!
for _ in $(seq 1 3000); do
  [ -f run.tern.ckpt ] && break
  sleep 0.01
done
[ -f run.tern.ckpt ] || { echo "FAIL: no checkpoint appeared"; kill -9 $pid; exit 1; }
sleep 0.3
kill -9 $pid 2>/dev/null || { echo "FAIL: the solve finished before it could be killed"; exit 1; }
wait $pid 2>/dev/null || true
[ ! -f run.tern ] || { echo "FAIL: a killed solve left an artifact"; exit 1; }
ls run.tern.tmp.* 2>/dev/null && { echo "FAIL: temporary files left behind"; exit 1; }
swept=$("$tern" solve --preset pendulum-4d -o run.tern -q --resume 2>&1 | tee resume.log | sed -n 's/^resuming from .* after sweep \([0-9]*\)$/\1/p')
[ -n "$swept" ] || { echo "FAIL: did not resume"; cat resume.log; exit 1; }
cmp ref.tern run.tern || { echo "FAIL: resumed artifact differs from the uninterrupted one"; exit 1; }
[ ! -f run.tern.ckpt ] || { echo "FAIL: checkpoint not removed after completion"; exit 1; }
echo "killed after sweep $swept, resumed: artifact byte-identical to the uninterrupted solve"
echo "1 passed, 0 failed"

#!/usr/bin/env bash
# Distributed solves (docs/DISTRIBUTED.md), against one process. Usage:
#   distributed_solve.sh TERN MPIEXEC WORKDIR CASE
# CASE: identical-dense | identical-stochastic | identical-held (with a care region) | kill-resume | memory-plan | error-once
# kill-resume resumes with the same and with another rank count: the checkpoint is the
# whole state, gathered on rank 0, as one process writes it, so any count continues.
# Grids: pendulum-4d coarsened to 20 deg steps (209,952 nodes) and to 30 deg with
# samples_per_cell = 4 and two robust parameter sets (41,472 nodes), so that all cases
# take well under a minute on 2 cores. Ranks are oversubscribed; as root, Open MPI
# needs --allow-run-as-root; in containers its single-copy mechanism is switched off;
# ranks are not bound to cores (Open MPI binds 2 ranks to one core each otherwise).
set -euo pipefail
tern="$1"; mpiexec="$2"; work="$3"; case="$4"
rm -rf "$work"; mkdir -p "$work"; cd "$work"
export OMPI_MCA_btl_vader_single_copy_mechanism=none OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_hwloc_base_binding_policy=none
mpi() { local np="$1"; shift; "$mpiexec" --allow-run-as-root --oversubscribe -np "$np" "$@"; }
fail() { echo "FAIL: $*"; exit 1; }
passed=0

# pendulum-4d at 20 deg (every axis's step doubled, its ends moved half a step in).
"$tern" spec show pendulum-4d | sed -e 's/^name = .*/name = "pendulum-4d-20deg"/' \
  -e 's/^step = 10.0/step = 20.0/' -e 's/^min = 5.0/min = 10.0/' -e 's/^max = 175.0/max = 170.0/' \
  -e 's/^max = 355.0/max = 350.0/' -e 's/^min = -355.0/min = -350.0/' > dense.toml
# ... and at 30 deg, stochastic (K = 4) and robust (mean over 2 parameter sets).
sed -e 's/^name = .*/name = "pendulum-4d-30deg-k4-robust"/' -e 's/^step = 20.0/step = 30.0/' \
  -e 's/^min = 10.0/min = 15.0/' -e 's/^max = 170.0/max = 165.0/' -e 's/^max = 350.0/max = 345.0/' \
  -e 's/^min = -350.0/min = -345.0/' -e 's/^samples_per_cell = 1/samples_per_cell = 4/' dense.toml > stochastic.toml
printf '\n[robust]\nsets = 2\nbackup = "mean"\n[robust.params]\nm = [0.9, 1.1]\nl = [0.9, 1.1]\n' >> stochastic.toml
grep -q 'samples_per_cell = 4' stochastic.toml || fail "could not make the stochastic spec"
# ... and the dense one with 3 held sweeps after each full one (modified policy iteration).
sed -e 's/^name = .*/name = "pendulum-4d-20deg-held"/' -e 's/^max_sweeps = \(.*\)/max_sweeps = \1\nevaluation_sweeps = 3/' \
  dense.toml > held.toml
grep -q 'evaluation_sweeps = 3' held.toml || fail "could not make the held-sweeps spec"
# ... with a care region (rank 0 computes it after the gather, the shell's sets gathered too).
printf '\n[care]\ntrials = 128\nrates = [5, 50]\ndilation = 1\nshell_holds = 1.0\n' >> held.toml

identical() {  # SPEC: 1 process vs 2 and 3 ranks, 1 and 2 threads each
  local spec="$1"
  "$tern" solve --spec "$spec" -o one.tern -q --threads 2
  for np in 2 3; do
    for t in 1 2; do
      mpi "$np" "$tern" solve --spec "$spec" -o "np$np-t$t.tern" -q --threads "$t" --json "np$np-t$t.json" 2> "np$np-t$t.err"
      cmp one.tern "np$np-t$t.tern" || fail "$spec: $np ranks x $t threads differ from one process"
      grep -q '"ranks": '"$np" "np$np-t$t.json" || fail "$spec: --json does not report $np ranks"
      [ "$(grep -c '"owned_nodes"' "np$np-t$t.json")" = "$np" ] || fail "$spec: --json lacks the per-rank entries"
      [ "$(grep -c 'ghost values' "np$np-t$t.err")" = "$np" ] || fail "$spec: no per-rank progress line"
      passed=$((passed + 1))
    done
  done
  echo "$spec: 2 and 3 ranks x 1 and 2 threads byte-identical to one process"
}

case "$case" in
  identical-dense) identical dense.toml ;;
  identical-stochastic) identical stochastic.toml ;;
  identical-held) identical held.toml ;;
  kill-resume)
    "$tern" solve --spec dense.toml -o ref.tern -q --threads 2
    for plan in "2 1 2" "3 2 2" "2 1 1"; do  # ranks, the rank killed, ranks on resume (1: one process)
      read -r np victim again <<< "$plan"
      rm -f run.tern run.tern.ckpt
      # A checkpoint after every sweep; rank $victim dies (SIGKILL) after sweep 20.
      if TERN_TEST_KILL_RANK="$victim" TERN_TEST_KILL_AFTER_SWEEP=20 \
         mpi "$np" -x TERN_TEST_KILL_RANK -x TERN_TEST_KILL_AFTER_SWEEP \
           "$tern" solve --spec dense.toml -o run.tern -q --threads 1 --checkpoint-every 0.000001 > kill.log 2>&1; then
        fail "the job went on although rank $victim was killed"
      fi
      [ ! -f run.tern ] || fail "a job with a killed rank left an artifact"
      ls run.tern.tmp.* 2>/dev/null && fail "temporary files left behind"
      [ -f run.tern.ckpt ] || fail "no checkpoint left by the killed job"
      if [ "$again" = 1 ]; then
        "$tern" solve --spec dense.toml -o run.tern -q --threads 2 --resume 2> resume.log
      else
        mpi "$again" "$tern" solve --spec dense.toml -o run.tern -q --threads 1 --resume 2> resume.log
      fi
      grep -q '^resuming from run.tern.ckpt after sweep 19$' resume.log || { cat resume.log; fail "did not resume after sweep 19"; }
      cmp ref.tern run.tern || fail "resumed ($np ranks killed, $again resumed) differs from one process"
      [ ! -f run.tern.ckpt ] || fail "checkpoint not removed after completion"
      echo "$np ranks, rank $victim killed after sweep 20, resumed with $again ranks: byte-identical"
      passed=$((passed + 1))
    done
    # Rank 1 of 2 asked to stop (SIGTERM) after sweep 20: the whole job stops there with a
    # checkpoint (no periodic ones: --checkpoint-every 0) and exit 130; resumed, identical.
    rm -f run.tern run.tern.ckpt
    set +e
    TERN_TEST_KILL_RANK=1 TERN_TEST_KILL_AFTER_SWEEP=20 TERN_TEST_KILL_SIGNAL=TERM \
      mpi 2 -x TERN_TEST_KILL_RANK -x TERN_TEST_KILL_AFTER_SWEEP -x TERN_TEST_KILL_SIGNAL \
      "$tern" solve --spec dense.toml -o run.tern -q --threads 1 --checkpoint-every 0 > stop.log 2>&1
    rc=$?
    set -e
    [ "$rc" = 130 ] || { cat stop.log; fail "a rank asked to stop: exit $rc, not 130"; }
    grep -q 'interrupted after sweep 20; checkpoint in run.tern.ckpt' stop.log || { cat stop.log; fail "not stopped after sweep 20"; }
    [ "$(grep -c 'interrupted after sweep' stop.log)" = 1 ] || fail "the interruption is not reported once"
    [ ! -f run.tern ] && [ -f run.tern.ckpt ] || fail "a stopped job left an artifact or no checkpoint"
    mpi 2 "$tern" solve --spec dense.toml -o run.tern -q --threads 1 --resume 2> resume.log
    grep -q '^resuming from run.tern.ckpt after sweep 20$' resume.log || { cat resume.log; fail "did not resume after sweep 20"; }
    cmp ref.tern run.tern || fail "stopped (SIGTERM to rank 1) and resumed differs from one process"
    echo "2 ranks, rank 1 asked to stop after sweep 20: checkpoint, exit 130, resumed: byte-identical"
    passed=$((passed + 1))
    ;;
  memory-plan)
    "$tern" solve --spec dense.toml -o ref.tern -q --threads 2
    # One process needs 17 MB by the estimate: refused under 12 MB, with the plan.
    if "$tern" solve --spec dense.toml -o big.tern -q --max-memory 0.012 2> refused.log; then
      fail "one process was not refused under --max-memory 0.012"
    fi
    cat refused.log
    np=$(sed -n 's/.*needs [0-9.]* [MG]B to solve, over the 12 MB of --max-memory; e\.g\. \([0-9]*\) ranks of [0-9.]* [MG]B.*/\1/p' refused.log)
    [ -n "$np" ] || fail "the refusal names no rank count that would fit"
    [ ! -f big.tern ] || fail "a refused solve wrote an artifact"
    [ "$np" -gt 2 ] || fail "the estimate changed: the plan names $np ranks, this test wants more than 2"
    if mpi 2 "$tern" solve --spec dense.toml -o big.tern -q --max-memory 0.012 2> refused2.log; then
      fail "2 ranks accepted though the plan said $np"
    fi
    grep -q "per rank with 2 ranks" refused2.log || { cat refused2.log; fail "2 ranks not refused per rank"; }
    mpi "$np" "$tern" solve --spec dense.toml -o big.tern -q --max-memory 0.012
    cmp ref.tern big.tern || fail "$np ranks within --max-memory differ from one process"
    echo "refused alone and with 2 ranks under 12 MB per rank; accepted with the $np ranks named; byte-identical"
    passed=$((passed + 1))
    ;;
  error-once)
    # Every rank fails (no such spec file): the message reaches the user once, with its rank.
    if mpi 3 "$tern" solve --spec missing.toml -o x.tern -q 2> err.log; then fail "a missing spec was accepted"; fi
    [ "$(grep -c 'missing.toml' err.log)" = 1 ] || { cat err.log; fail "the error is not reported exactly once"; }
    grep -q '^tern: rank 0 of 3: .*missing.toml' err.log || { cat err.log; fail "the error does not name its rank"; }
    echo "an error on every rank is reported once, by rank 0"
    passed=$((passed + 1))
    ;;
  *) fail "unknown case $case" ;;
esac
echo "$passed passed, 0 failed"

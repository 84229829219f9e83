#!/usr/bin/env bash
# The workflow on a real SLURM (slurmctld + slurmd + slurmdbd/MariaDB + munge, all on this
# machine) through snakemake-executor-plugin-slurm and workflow/profiles/slurm.
#
#   bash tests/slurm/test_slurm.sh        (as root; installs the Debian packages if missing)
#
# 1. the smoke scale of one experiment (learning_curve: 2 training runs, trained as one group,
#    + their aggregation) runs as SLURM jobs; one training job per group, every one COMPLETED in
#    sacct; every run's evaluations.csv and values.csv equal, byte for byte, those of a local run;
# 2. the GPU overlay profile (workflow/profiles/slurm-gpu) on a node with a fake GPU: the train
#    job is allocated gres/gpu=1 and sees CUDA_VISIBLE_DEVICES; a local rule is no SLURM job;
# 3. preemption: with longer runs (3000 steps, checkpoint every 500), the group's training job is
#    scancel'ed while RUNNING once its checkpoint exists; the workflow is rerun; the group
#    resumed from its checkpoint (run.json resumed_from) and its runs' evaluations.csv equal an
#    uninterrupted local run's.
# The daemons are always stopped (trap), whatever happens. A few minutes on 2 cores.
set -euo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
CLUSTER=$REPO/workflow/slurm/local-cluster.sh
# a cluster of its own, on ports of its own, so a developer's local cluster is not touched
export TD3_SLURM_DIR=${TD3_SLURM_TEST_DIR:-/tmp/td3-slurm-test}
export TD3_SLURM_PORT_BASE=${TD3_SLURM_TEST_PORT_BASE:-16900}
# exercise the profile's site settings (sbatch -A / -p); the test cluster has both
export TD3_SLURM_ACCOUNT=td3 TD3_SLURM_PARTITION=debug
WORK=$(mktemp -d /tmp/td3-slurm-work.XXXXXX)
TARGET=results/tables/learning_curve_evaluations.csv
SMK_PID= GPU_PID=
T0=$SECONDS
PASSED=0

log() { printf '[test_slurm %3ds] %s\n' $((SECONDS - T0)) "$*"; }
fail() {
  log "FAIL: $*"
  exit 1
}

cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  local p i
  for p in $SMK_PID $GPU_PID; do
    kill -0 "$p" 2>/dev/null || continue
    # SIGINT is snakemake's orderly stop (it scancels its jobs); SIGKILL if it takes > 30 s
    kill -INT "$p" 2>/dev/null || true
    for ((i = 0; i < 60; i++)); do kill -0 "$p" 2>/dev/null || break; sleep 0.5; done
    kill -KILL "$p" 2>/dev/null || true
  done
  if [ $rc != 0 ]; then
    for f in "$WORK"/*.log; do
      [ -s "$f" ] && {
        echo "----- tail of $f"
        tail -n 40 "$f"
      }
    done
    for f in "$TD3_SLURM_DIR"/log/slurmctld.log "$TD3_SLURM_DIR"/log/slurmd.log; do
      [ -s "$f" ] && {
        echo "----- tail of $f"
        tail -n 15 "$f"
      }
    done
  fi
  "$CLUSTER" clean >/dev/null 2>&1 || "$CLUSTER" stop || true
  rm -rf "$WORK"
  log "finished in $((SECONDS - T0)) s"
  if [ $rc = 0 ]; then
    echo "test_slurm: $PASSED passed, 0 failed"
  else
    echo "test_slurm: $PASSED passed, 1 failed"
  fi
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

[ "$(id -u)" = 0 ] || fail "must run as root (it installs packages and starts the SLURM daemons)"

# --- the project's environment (workflow/setup.sh), which has the executor plugin of environment.lock
VENV_BIN=$REPO/.venv/bin
[ -x "$VENV_BIN/python" ] || fail "no $VENV_BIN/python: run bash workflow/setup.sh first"
"$VENV_BIN/python" -c "import snakemake_executor_plugin_slurm" ||
  fail "$VENV_BIN/python lacks snakemake-executor-plugin-slurm (environment.lock): run bash workflow/setup.sh"

# --- the cluster
"$CLUSTER" install
"$CLUSTER" clean >/dev/null 2>&1 || true
# one fake GPU (a gres without a device) for the GPU-overlay check
TD3_SLURM_FAKE_GPUS=1 "$CLUSTER" start
eval "$("$CLUSTER" env)"
log "cluster up: $(sinfo -h -o '%P %T %c cpus')"

# in_dir DIR LOG CMD...: run CMD in DIR, output to LOG; in the background with `wait`, so that a
# signal reaches the trap at once (bash runs traps only after a foreground command ends)
in_dir() {
  local dir=$1 out=$2 rc=0
  shift 2
  (cd "$dir" && exec "$@") >"$out" 2>&1 &
  SMK_PID=$!
  wait "$SMK_PID" || rc=$?
  SMK_PID=
  return $rc
}

# sacct rows (JobID|State|Comment) of the training jobs since the test began
train_jobs() {
  sacct -X -n -P -S "$START_TS" -o JobID,State,Comment | awk -F'|' '$3 ~ /^rule_train_/'
}
# the folders holding the run folders of each group (a group's job trains the seeds of one configuration)
group_dirs() {
  (cd "$1" && find results/runs -name run.json -exec dirname {} \; | xargs -n1 dirname | sort -u)
}
same_files() { # same_files DIR_A DIR_B NAME...: every run's NAME equal byte for byte
  local a=$1 b=$2 n f count=0
  shift 2
  for n in "$@"; do
    while IFS= read -r f; do
      [ -f "$b/$f" ] || fail "$f exists under $a but not under $b"
      cmp -s "$a/$f" "$b/$f" || {
        diff "$a/$f" "$b/$f" | head -n 10
        fail "$f differs between $a and $b"
      }
      count=$((count + 1))
    done < <(cd "$a" && find results/runs -name "$n" | sort)
  done
  [ $count -gt 0 ] || fail "no run files to compare under $a"
  log "  $count run files identical ($*)"
}

# A snapshot of the repository (tracked and untracked-but-not-ignored files) to run from, so
# that edits made while the test runs cannot make the SLURM and the local runs differ.
mkdir -p "$WORK/repo"
if git -C "$REPO" rev-parse --git-dir >/dev/null 2>&1; then
  git -C "$REPO" ls-files -z --cached --others --exclude-standard |
    tar -C "$REPO" --null --ignore-failed-read -T - -cf - 2>/dev/null | tar -C "$WORK/repo" -xf -
else
  tar -C "$REPO" --exclude=./results --exclude=./.snakemake -cf - . | tar -C "$WORK/repo" -xf -
fi
REPO=$WORK/repo

# Every snakemake invocation: a scratch directory as workdir, the repository's Snakefile (so the
# workflow's default profile applies too), for SLURM the profile and a fast first status poll.
# None may hang the CI: SIGINT (orderly stop, it scancels its jobs) after $TD3_SLURM_TEST_TIMEOUT s
# (default 600; an idle 2-core machine needs about a minute per call).
SMK=(timeout -s INT -k 30 "${TD3_SLURM_TEST_TIMEOUT:-600}" "$VENV_BIN/snakemake" -s "$REPO/Snakefile")
SMK_SLURM=("${SMK[@]}" --profile "$REPO/workflow/profiles/slurm"
  --slurm-init-seconds-before-status-checks 2 --slurm-keep-successful-logs)
SMK_LOCAL=("${SMK[@]}" --cores 2)

START_TS=$(date +%Y-%m-%dT%H:%M:%S)

# ---------------------------------------------------------------- 1. smoke run on SLURM
log "1. smoke scale on SLURM: $TARGET"
mkdir -p "$WORK/slurm" "$WORK/local"
in_dir "$WORK/slurm" "$WORK/1-slurm.log" "${SMK_SLURM[@]}" --config scale=smoke -- "$TARGET" ||
  fail "snakemake on SLURM failed (log $WORK/1-slurm.log)"
[ -s "$WORK/slurm/$TARGET" ] || fail "$TARGET not produced"
grep -q "submitted with SLURM jobid" "$WORK/1-slurm.log" || fail "no job went through SLURM"

RUN_JSONS=$(cd "$WORK/slurm" && find results/runs -name run.json | wc -l)
GROUPS_DONE=$(group_dirs "$WORK/slurm" | wc -l)
JOBS=$(train_jobs)
echo "$JOBS" | sed 's/^/    sacct: /'
N_TRAIN=$(echo "$JOBS" | grep -c . || true)
N_DONE=$(echo "$JOBS" | awk -F'|' '$2 == "COMPLETED"' | grep -c . || true)
[ "$N_TRAIN" -ge 1 ] || fail "no training job in sacct"
[ "$RUN_JSONS" -gt "$GROUPS_DONE" ] || fail "$RUN_JSONS runs in $GROUPS_DONE groups: no group of several runs"
[ "$N_TRAIN" = "$GROUPS_DONE" ] || fail "$N_TRAIN training jobs in sacct for $GROUPS_DONE groups"
[ "$N_DONE" = "$N_TRAIN" ] || fail "only $N_DONE of $N_TRAIN training jobs COMPLETED in sacct"
log "  $N_TRAIN training job(s) COMPLETED in sacct, one per group, for $RUN_JSONS runs"
PASSED=$((PASSED + 1))

# the GPU overlay (tiny rules, no training) in the background while the local run trains
mkdir -p "$WORK/gpu"
(cd "$WORK/gpu" && exec "${SMK_SLURM[@]}" -s "$REPO/tests/slurm/gpu_overlay.smk" \
  --profile "$REPO/workflow/profiles/slurm-gpu") >"$WORK/2-gpu.log" 2>&1 &
GPU_PID=$!

log "   the same config locally"
in_dir "$WORK/local" "$WORK/1-local.log" "${SMK_LOCAL[@]}" --config scale=smoke -- "$TARGET" ||
  fail "local snakemake failed (log $WORK/1-local.log)"
same_files "$WORK/slurm" "$WORK/local" evaluations.csv values.csv
PASSED=$((PASSED + 1))

log "2. GPU overlay profile: only train jobs request and get a GPU"
wait "$GPU_PID" || {
  GPU_PID=
  fail "snakemake with the slurm-gpu overlay failed (log $WORK/2-gpu.log)"
}
GPU_PID=
grep -qx 'train CUDA_VISIBLE_DEVICES=0' "$WORK/gpu/out/summary.txt" ||
  fail "the train job saw no GPU: $(cat "$WORK/gpu/out/summary.txt")"
grep -qx 'summary CUDA_VISIBLE_DEVICES=none' "$WORK/gpu/out/summary.txt" ||
  fail "a local rule saw a GPU: $(cat "$WORK/gpu/out/summary.txt")"
TRES=$(sacct -X -n -P -S "$START_TS" -o Comment,AllocTRES | awk -F'|' '$1 == "rule_train" {print $2}')
case $TRES in *gres/gpu=1*) ;; *) fail "train job's AllocTRES is '$TRES', without gres/gpu=1" ;; esac
if sacct -X -n -P -S "$START_TS" -o Comment | grep -qx rule_summary; then
  fail "the local rule summary went to SLURM"
fi
log "  train: gres/gpu=1 and CUDA_VISIBLE_DEVICES=0; the local rule: no SLURM job, no GPU"
PASSED=$((PASSED + 1))

# ------------------------------------------------ 3. a killed training job resumes on rerun
log "3. scancel a RUNNING training job after its first checkpoint, then rerun"
LONG=$WORK/long.yaml
printf 'scales: {smoke: {checkpoint_every: 500}}\nexperiments: {learning_curve: {steps: {smoke: 3000}}}\n' >"$LONG"
mkdir -p "$WORK/resume" "$WORK/resume-local"
START_TS=$(date +%Y-%m-%dT%H:%M:%S)
# --retries 0: the killed job fails this invocation; the rerun below picks it up
(cd "$WORK/resume" && exec "${SMK_SLURM[@]}" --retries 0 \
  --configfile "$LONG" --config scale=smoke -- "$TARGET") >"$WORK/3-killed.log" 2>&1 &
SMK_PID=$!

# learning_curve at the smoke scale is one group (td3, seeds 0-1): one training job, whose
# checkpoint is the group's (checkpoint-seeds0-1.pt beside the run folders).
KILLED_ID= KILLED_COMMENT= KILLED_DIR= CKPT=
for ((i = 0; i < 600; i++)); do
  CKPT=$(cd "$WORK/resume" && find results/runs -name 'checkpoint-seeds*.pt' 2>/dev/null | head -1) || true
  if [ -n "$CKPT" ] && [ ! -f "$WORK/resume/$(dirname "$CKPT")/seed0/run.json" ]; then
    IFS='|' read -r KILLED_ID KILLED_COMMENT < <(squeue -h -t RUNNING -o '%i|%k' | grep '|rule_train_' | head -1) || true
    KILLED_DIR=$(dirname "$CKPT")
  fi
  [ -n "$KILLED_ID" ] && break
  kill -0 "$SMK_PID" 2>/dev/null || fail "snakemake ended before a training job could be killed"
  sleep 0.5
done
[ -n "$KILLED_ID" ] || fail "no RUNNING training job with a checkpoint within 300 s"
scancel "$KILLED_ID"
log "  scancel $KILLED_ID ($KILLED_DIR) while RUNNING, with its checkpoint on disk"
if wait "$SMK_PID"; then
  SMK_PID=
  fail "snakemake succeeded although a training job was cancelled"
fi
SMK_PID=
STATE=$(sacct -X -n -P -j "$KILLED_ID" -o State | head -1)
case $STATE in CANCELLED*) ;; *) fail "job $KILLED_ID is '$STATE' in sacct, not CANCELLED" ;; esac
[ -f "$WORK/resume/$CKPT" ] || fail "the checkpoint did not survive the kill"
[ ! -f "$WORK/resume/$KILLED_DIR/seed0/run.json" ] || fail "the killed group has a run.json"
log "  job $KILLED_ID $STATE in sacct; checkpoint kept, no run.json"

in_dir "$WORK/resume" "$WORK/3-rerun.log" "${SMK_SLURM[@]}" --configfile "$LONG" \
  --config scale=smoke -- "$TARGET" || fail "the rerun on SLURM failed (log $WORK/3-rerun.log)"
RESUMED=$("$VENV_BIN/python" -c 'import json,sys; print(json.load(open(sys.argv[1]))["resumed_from"])' \
  "$WORK/resume/$KILLED_DIR/seed0/run.json")
case $RESUMED in '' | None | null | *[!0-9]*) fail "run.json resumed_from is '$RESUMED', not a step" ;; esac
[ "$RESUMED" -gt 0 ] && [ "$RESUMED" -lt 3000 ] || fail "resumed_from $RESUMED not inside the run"
[ ! -f "$WORK/resume/$CKPT" ] || fail "checkpoint left after the group finished"
JOBS=$(train_jobs)
echo "$JOBS" | sed 's/^/    sacct: /'
LAST=$(echo "$JOBS" | while IFS='|' read -r id st c; do
  [ "$c" = "$KILLED_COMMENT" ] && echo "$st"
done | tail -1)
[ "$LAST" = COMPLETED ] || fail "the resubmitted job of $KILLED_DIR is '$LAST' in sacct"
log "  rerun: $KILLED_DIR resumed from step $RESUMED, its new job COMPLETED"
PASSED=$((PASSED + 1))

log "   the same run uninterrupted, locally"
in_dir "$WORK/resume-local" "$WORK/3-local.log" "${SMK_LOCAL[@]}" --configfile "$LONG" \
  --config scale=smoke -- "$KILLED_DIR/seed0/evaluations.csv" ||
  fail "local snakemake failed (log $WORK/3-local.log)"
for s in seed0 seed1; do
  cmp "$WORK/resume/$KILLED_DIR/$s/evaluations.csv" "$WORK/resume-local/$KILLED_DIR/$s/evaluations.csv" || {
    diff "$WORK/resume/$KILLED_DIR/$s/evaluations.csv" "$WORK/resume-local/$KILLED_DIR/$s/evaluations.csv" | head
    fail "the resumed group's $s/evaluations.csv differs from the uninterrupted group's"
  }
done
log "  the resumed group's evaluations.csv (both runs) identical to the uninterrupted group's"
PASSED=$((PASSED + 1))


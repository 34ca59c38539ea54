#!/usr/bin/env bash
# make test-slurm: the mini config through Snakemake's SLURM executor on a one-node test cluster
# (scripts/slurm_cluster.sh), with the workflow's SLURM profile (profiles/slurm) as a real cluster gets it,
# checked against a local run of the same config (scripts/compare_runs.py): same accuracy tables, every
# job a SLURM job in the partition its resources call for.
#
# Scratch copies of the workflow in $TEST_SLURM_DIR (default build/test-slurm): local/ and slurm/. The local
# run is the smoke run of make test where one is complete in $SMOKE_DIR (default build/smoke) with this
# checkout's workflow files and package (src/) and the same thread cap; otherwise it is run here.
# A cluster that runs already (scripts/slurm_cluster.sh start) is used and left running; one started here
# is stopped here, by the PIDs it recorded, however this script ends.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO="$(pwd)"
VENV="$(cd "${VENV:-.venv}" && pwd)"
WORK="${TEST_SLURM_DIR:-build/test-slurm}"
SMOKE="${SMOKE_DIR:-build/smoke}"
CONFIG=config/mini.yaml
# Both runs give a job at most this many threads: the timing tables record threads, which must agree (the
# profile asks for up to 8; locally a timing job takes --cores).
CORES="$(nproc)"
[ "$CORES" -le 8 ] || CORES=8
# One run may not take longer than this (seconds): the executor can wait forever on a job it lost track
# of, so the run is killed (SIGTERM, then SIGKILL a minute later) rather than left to hang CI.
RUN_LIMIT="${TEST_SLURM_RUN_LIMIT:-2400}"
say() { echo "test_slurm: $*" >&2; }

started=""
cleanup() {
  local status=$?
  if [ -n "$started" ]; then scripts/slurm_cluster.sh stop || status=1; fi
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT TERM  # through the EXIT trap: the daemons are stopped on Ctrl-C and kill too

if ! scripts/slurm_cluster.sh running; then
  started=yes
  scripts/slurm_cluster.sh start
fi
eval "$(scripts/slurm_cluster.sh env)"

rm -rf "$WORK"
mkdir -p "$WORK"
WORK="$(cd "$WORK" && pwd)"
WORKFLOW_FILES=(Snakefile workflow config scenes environment.yml)
for run in local slurm; do
  mkdir -p "$WORK/$run"
  cp -r "${WORKFLOW_FILES[@]}" profiles "$WORK/$run/"
done
# The site's partition file, as README.md "On a cluster" has one: the executor sends each job to the
# partition that fits its resources (GPU jobs to gpu: the cpu partition has max_gpu 0).
gpus="$(scontrol show node -o | sed -n 's/.*Gres=gpu:\([0-9]*\).*/\1/p' | head -n 1)"
cat > "$WORK/partitions.yaml" <<EOF
partitions:
  cpu: {max_runtime: 2880, max_mem_mb: 32000, max_threads: $(nproc)}
  gpu: {max_runtime: 2880, max_mem_mb: 32000, max_threads: $(nproc), max_gpu: ${gpus:-1}}
EOF

# tests/conftest.py (mini_results) writes the stamp after a complete run of $CONFIG with -c<cores>
smoke_matches() {
  [ -f "$SMOKE/.smoke-complete" ] && [ -d "$SMOKE/results/tables" ] || return 1
  grep -q "\"cores\": \"-c$CORES\"" "$SMOKE/.smoke-complete" || return 1
  local item
  for item in "${WORKFLOW_FILES[@]}" src; do  # src: the package that run used, copied beside it
    diff -rq --exclude=__pycache__ --exclude='*.egg-info' "$item" "$SMOKE/$item" >/dev/null || return 1
  done
}
SECONDS=0
if smoke_matches; then
  say "local run: the smoke run of make test in $SMOKE (same workflow files and package, -c$CORES)"
  rm -rf "$WORK/local"
  ln -s "$(cd "$SMOKE" && pwd)" "$WORK/local"
else
  say "local run: snakemake -c$CORES all --configfile $CONFIG"
  (cd "$WORK/local" && timeout --kill-after=60 "$RUN_LIMIT" "$VENV/bin/snakemake" -c"$CORES" all --configfile "$CONFIG") \
    > "$WORK/local.log" 2>&1 || { tail -n 40 "$WORK/local.log" >&2; say "local run failed: $WORK/local.log"; exit 1; }
fi
local_s=$SECONDS

# The README's cluster command, with what this test cluster needs besides: no account (no accounting
# storage), job states from squeue (sacct has no database to read here and would wait forever), frequent
# status checks (jobs take seconds), and threads capped as in the local run (at most the node's CPUs).
SECONDS=0
say "SLURM run: snakemake all --workflow-profile slurm ... --configfile $CONFIG"
(cd "$WORK/slurm" && timeout --kill-after=60 "$RUN_LIMIT" "$VENV/bin/snakemake" all --workflow-profile slurm \
    --slurm-partition-config "$WORK/partitions.yaml" --slurm-no-account \
    --slurm-status-command squeue --slurm-init-seconds-before-status-checks 5 --seconds-between-status-checks 3 \
    --max-threads "$CORES" --configfile "$CONFIG") \
  > "$WORK/slurm.log" 2>&1 || { tail -n 60 "$WORK/slurm.log" >&2; say "SLURM run failed: $WORK/slurm.log"; exit 1; }
slurm_s=$SECONDS

"$VENV/bin/python" scripts/compare_runs.py --local "$WORK/local" --slurm "$WORK/slurm" \
  --snakemake-log "$WORK/slurm.log" --jobcomp "$(dirname "$SLURM_CONF")/log/jobcomp.log" \
  --gpus "$(dirname "$SLURM_CONF")/log/gpus.log" \
  --profile profiles/slurm/config.yaml
say "passed: local run ${local_s} s, SLURM run ${slurm_s} s (logs and results in $WORK)"

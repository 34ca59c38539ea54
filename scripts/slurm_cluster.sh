#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, for testing the workflow's SLURM profile (make test-slurm).
#
#   scripts/slurm_cluster.sh start    install (Debian packages, once) and start munged, slurmctld, slurmd
#   scripts/slurm_cluster.sh stop     stop the daemons that `start` started, by the PIDs it recorded
#   scripts/slurm_cluster.sh status   sinfo of the running cluster
#   scripts/slurm_cluster.sh env      the line to eval so that sbatch / squeue talk to it (SLURM_CONF)
#   scripts/slurm_cluster.sh running  exit status 0 when this cluster's daemons run
#
# Everything lives in $SLURM_TEST_DIR (default build/slurm): slurm.conf, gres.conf, spool, logs, pid files.
# The cluster has its own config file and ports, so it leaves any system-wide SLURM set-up alone. Needs root
# (or passwordless sudo, for the install only): the daemons run as root, munged as the munge user.
set -euo pipefail
cd "$(dirname "$0")/.."

DIR="$(mkdir -p "${SLURM_TEST_DIR:-build/slurm}" && cd "${SLURM_TEST_DIR:-build/slurm}" && pwd)"
CONF="$DIR/slurm.conf"
NODE="$(hostname -s)"
PACKAGES=(munge slurmctld slurmd slurm-client)

say() { echo "slurm_cluster: $*" >&2; }

alive() {  # the PID in pid file $1 runs
  [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null
}

install_packages() {
  if command -v munged >/dev/null && command -v slurmctld >/dev/null && command -v slurmd >/dev/null \
     && command -v sbatch >/dev/null; then
    return 0
  fi
  local sudo=""
  if [ "$(id -u)" != 0 ]; then
    if command -v sudo >/dev/null && sudo -n true 2>/dev/null; then sudo="sudo"; else
      say "installing ${PACKAGES[*]} needs root; run: sudo apt-get install ${PACKAGES[*]}"; exit 1
    fi
  fi
  say "installing ${PACKAGES[*]} (Debian packages)"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${PACKAGES[@]}" >/dev/null
}

write_config() {
  local cpus mem_mb gpus i
  cpus="$(nproc)"
  mem_mb="$(awk '/^MemTotal:/ {print int($2 / 1024)}' /proc/meminfo)"
  # Memory is neither consumable here (CR_CPU) nor enforced (no cgroups), so the node declares at least the
  # largest request of profiles/slurm (32 GB) and that profile is submitted unchanged on a small
  # machine; config_overrides makes slurmd report the declared values instead of refusing to register.
  [ "$mem_mb" -ge 32000 ] || mem_mb=32000
  # Placeholder GPUs, one per CPU so that GPU rules run as many at once as the CPUs allow: null devices of
  # our own (slurmd wants a distinct character device per GPU; nothing can compute on them, so torch finds
  # no CUDA and training.device auto is the CPU). Where mknod is not allowed, one GPU on /dev/null.
  rm -rf "$DIR/dev" && mkdir -p "$DIR/dev"
  echo "# written by scripts/slurm_cluster.sh: placeholder GPUs of a test node" > "$DIR/gres.conf"
  gpus=0
  for ((i = 0; i < cpus; i++)); do
    mknod "$DIR/dev/gpu$i" c 1 3 2>/dev/null || break
    echo "NodeName=$NODE Name=gpu File=$DIR/dev/gpu$i" >> "$DIR/gres.conf"
    gpus=$((gpus + 1))
  done
  if [ "$gpus" = 0 ]; then
    echo "NodeName=$NODE Name=gpu File=/dev/null" >> "$DIR/gres.conf"
    gpus=1
  fi
  rm -rf "$DIR/spool" "$DIR/log/jobcomp.log" "$DIR/log/gpus.log"  # a fresh cluster: no node or job state of an earlier run
  mkdir -p "$DIR/spool/ctld" "$DIR/spool/d" "$DIR/log"
  cat > "$DIR/epilog.sh" <<EOF
#!/bin/sh
echo "JobId=\$SLURM_JOB_ID GPUs=\${SLURM_JOB_GPUS:-none}" >> "$DIR/log/gpus.log"
EOF
  chmod +x "$DIR/epilog.sh"
  cat > "$CONF" <<EOF
# written by scripts/slurm_cluster.sh: a one-node test cluster (not for production)
ClusterName=probeinterp-test
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=6917
SlurmdPort=6918
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$DIR/spool/ctld
SlurmdSpoolDir=$DIR/spool/d
SlurmctldPidFile=$DIR/slurmctld.daemon.pid
SlurmdPidFile=$DIR/slurmd.daemon.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
SlurmdParameters=config_overrides
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
# one line per finished job (state, partition, TRES): how scripts/test_slurm.sh sees where each job ran
JobCompType=jobcomp/filetxt
JobCompLoc=$DIR/log/jobcomp.log
MpiDefault=none
ReturnToService=2
MailProg=/bin/true
# Snakemake's executor reads finished jobs' states from squeue here (no accounting storage for sacct):
# they must stay listed longer than three status checks (profiles/slurm, scripts/test_slurm.sh).
MinJobAge=3600
SchedulerParameters=sched_interval=2
GresTypes=gpu
# the GPUs each job was given (the job completion log's TRES leave GPUs out without slurmdbd)
Epilog=$DIR/epilog.sh
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb Gres=gpu:$gpus State=UNKNOWN
# a CPU and a GPU partition over the one node, as on a cluster (jobs pick one: scripts/test_slurm.sh)
PartitionName=cpu Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
PartitionName=gpu Nodes=$NODE MaxTime=INFINITE State=UP
EOF
}

start_munge() {
  if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    say "munged already runs (not started here, so not stopped here)"
    return 0
  fi
  if [ ! -s /etc/munge/munge.key ]; then  # the package creates it; a key of our own otherwise
    mungekey --create --keyfile /etc/munge/munge.key
    chown munge:munge /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
  fi
  mkdir -p /run/munge && chown munge:munge /run/munge && chmod 755 /run/munge
  # setpriv execs munged as the munge user (runuser would stay its parent), so $! is munged's own PID
  setsid setpriv --reuid munge --regid munge --init-groups munged --foreground >"$DIR/log/munged.log" 2>&1 < /dev/null &
  echo $! > "$DIR/munged.pid"
  for _ in $(seq 50); do
    munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && return 0
    sleep 0.2
  done
  say "munged did not start: $DIR/log/munged.log"; cat "$DIR/log/munged.log" >&2; exit 1
}

start() {
  if alive "$DIR/slurmctld.pid" && alive "$DIR/slurmd.pid"; then
    say "already running ($CONF)"
    return 0
  fi
  install_packages
  # Inside a job, Snakemake's job step runs srun without the SLURM_CONF it was given (the executor drops
  # SLURM_* variables for nested steps), so srun finds the config where SLURM clients look on a compute
  # node: /etc/slurm/slurm.conf, then /run/slurm/conf/ (where configless slurmd keeps it). A link there to
  # this cluster's folder, removed by stop; a machine with a SLURM config of its own is not used.
  if [ -e /etc/slurm/slurm.conf ]; then
    say "/etc/slurm/slurm.conf exists: srun inside this test cluster's jobs would read that cluster's config"
    exit 1
  fi
  if [ -e /run/slurm/conf ] && [ "$(readlink /run/slurm/conf)" != "$DIR" ]; then
    say "/run/slurm/conf exists and is not this test cluster's: another SLURM config is in use here"
    exit 1
  fi
  write_config
  mkdir -p /run/slurm && ln -sfn "$DIR" /run/slurm/conf
  start_munge
  # -D: in the foreground of a background process, so $! is the daemon's own PID; -i: ignore old state
  setsid slurmctld -D -i -f "$CONF" >>"$DIR/log/slurmctld.out" 2>&1 < /dev/null &
  echo $! > "$DIR/slurmctld.pid"
  setsid slurmd -D -f "$CONF" -N "$NODE" >>"$DIR/log/slurmd.out" 2>&1 < /dev/null &
  echo $! > "$DIR/slurmd.pid"
  export SLURM_CONF="$CONF"
  local state=""
  for _ in $(seq 120); do
    state="$(sinfo -h -N -n "$NODE" -o %T 2>/dev/null | sort -u || true)"  # a line per partition
    [ "$state" = idle ] && { say "node $NODE idle ($CONF)"; return 0; }
    case "$state" in inval*|drain*|down*) [ "${waited:-0}" -gt 10 ] && break ;; esac  # the log says why
    waited=$(( ${waited:-0} + 1 ))
    for daemon in slurmctld slurmd; do
      alive "$DIR/$daemon.pid" || { say "$daemon exited:"; tail -n 20 "$DIR/log/$daemon.log" "$DIR/log/$daemon.out" >&2 || true; stop; exit 1; }
    done
    sleep 0.5
  done
  say "node $NODE not idle (state '${state}'):"
  tail -n 20 "$DIR/log/slurmctld.log" "$DIR/log/slurmd.log" >&2 || true
  stop
  exit 1
}

stop() {
  local name pid
  if alive "$DIR/slurmctld.pid"; then  # jobs first: their steps would outlive slurmd
    local jobs
    jobs="$(SLURM_CONF="$CONF" squeue -h -o %i -t PD,R 2>/dev/null || true)"
    # shellcheck disable=SC2086  # one argument per job id
    [ -z "$jobs" ] || SLURM_CONF="$CONF" scancel $jobs || true
    for _ in $(seq 60); do
      [ -z "$(SLURM_CONF="$CONF" squeue -h -o %i -t R,CG 2>/dev/null)" ] && break
      sleep 0.5
    done
  fi
  for name in slurmd slurmctld munged; do  # only what start() started: the PIDs it recorded
    [ -s "$DIR/$name.pid" ] || continue
    pid="$(cat "$DIR/$name.pid")"
    if kill -0 "$pid" 2>/dev/null; then
      kill -TERM "$pid"
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
      if kill -0 "$pid" 2>/dev/null; then say "$name ($pid) ignored SIGTERM for 10 s: SIGKILL"; kill -KILL "$pid"; fi
      say "stopped $name ($pid)"
    fi
    rm -f "$DIR/$name.pid"
  done
  if [ "$(readlink /run/slurm/conf 2>/dev/null)" = "$DIR" ]; then rm -f /run/slurm/conf; fi
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  status) SLURM_CONF="$CONF" sinfo -N -l ;;
  env) echo "export SLURM_CONF=$CONF" ;;
  running) alive "$DIR/slurmctld.pid" && alive "$DIR/slurmd.pid" ;;
  *) echo "usage: $0 start|stop|status|env|running" >&2; exit 2 ;;
esac

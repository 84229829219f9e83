#!/usr/bin/env bash
# A throwaway, single-node SLURM cluster with real accounting (slurmdbd + MariaDB), for CI and
# for trying the workflow's SLURM profile on a laptop. Debian/Ubuntu packages, run as root.
#
#   workflow/slurm/local-cluster.sh install   # apt-get install slurm-wlm slurmdbd mariadb-server munge
#   workflow/slurm/local-cluster.sh start     # generate configs, start the 5 daemons, wait until usable
#   eval "$(workflow/slurm/local-cluster.sh env)"   # point sbatch/sacct/... at it (SLURM_CONF, PATH)
#   workflow/slurm/local-cluster.sh status
#   workflow/slurm/local-cluster.sh stop      # cancel jobs, stop every daemon it started, by pid
#   workflow/slurm/local-cluster.sh clean     # stop, then delete the state directory
#
# Everything lives in $TD3_SLURM_DIR (default /tmp/td3-slurm): configs, munge key and socket,
# MariaDB datadir, spool, logs, pid files. Nothing is written to /etc, no system service is
# touched, the daemons listen on 127.0.0.1 only, on private ports (env TD3_SLURM_PORT_BASE,
# default 16800: slurmctld +17, slurmd +18, slurmdbd +19, MariaDB +6). All daemons run as root
# (SlurmUser=root, SlurmdUser=root, mariadbd --user=root): acceptable for a throwaway test
# cluster, never for a real one. Containers have no usable cgroups, hence
# ProctrackType=proctrack/linuxproc and TaskPlugin=task/none (no CPU/memory enforcement).
# Other settings (environment): TD3_SLURM_CLUSTER (td3local), TD3_SLURM_ACCOUNT_NAME (td3: the
# account root and $SUDO_USER are registered in), TD3_SLURM_PARTITION_NAME (debug),
# TD3_SLURM_CPUS / TD3_SLURM_MEM_MB (the machine's), TD3_SLURM_FAKE_GPUS (0; N > 0 advertises
# N GPU GRES backed by /dev/null, to test GPU requests on a CPU machine).
# `status` exits 3 when any daemon is down. Each daemon runs in the foreground mode under
# setsid; its pid is in $TD3_SLURM_DIR/run/<daemon>.pid, its output in log/<daemon>.{log,out}.
set -euo pipefail

STATE=${TD3_SLURM_DIR:-/tmp/td3-slurm}
PORT_BASE=${TD3_SLURM_PORT_BASE:-16800}
CTLD_PORT=$((PORT_BASE + 17))
SLURMD_PORT=$((PORT_BASE + 18))
DBD_PORT=$((PORT_BASE + 19))
DB_PORT=$((PORT_BASE + 6))
CLUSTER=${TD3_SLURM_CLUSTER:-td3local}
ACCOUNT=${TD3_SLURM_ACCOUNT_NAME:-td3}
PARTITION=${TD3_SLURM_PARTITION_NAME:-debug}
# seconds each daemon may take to answer (it fails at once if the daemon exits); slow,
# shared machines need minutes for MariaDB's first start
START_TIMEOUT=${TD3_SLURM_START_TIMEOUT:-240}
NODE=$(hostname -s)
# daemons in start order; stop goes in reverse
DAEMONS=(munged mariadbd slurmdbd slurmctld slurmd)

ETC=$STATE/etc RUN=$STATE/run LOG=$STATE/log SPOOL=$STATE/spool DB=$STATE/db BIN=$STATE/bin
export SLURM_CONF=$ETC/slurm.conf

say() { printf 'local-cluster: %s\n' "$*" >&2; }
die() {
  say "ERROR: $*"
  exit 1
}

need_root() { [ "$(id -u)" = 0 ] || die "must run as root (the daemons run as root in this test cluster)"; }

need_cmds() {
  local missing=()
  for c in munged mungekey mariadbd mariadb-install-db mariadb mariadb-admin slurmdbd slurmctld slurmd \
    sbatch sacct sacctmgr sinfo squeue scancel scontrol srun; do
    command -v "$c" >/dev/null 2>&1 || [ -x "/usr/sbin/$c" ] || missing+=("$c")
  done
  [ ${#missing[@]} = 0 ] || die "missing commands: ${missing[*]} (run: $0 install)"
}

# the sbin tools are not always on a non-login root's PATH
export PATH=$PATH:/usr/sbin:/sbin

pidfile() { echo "$RUN/$1.pid"; }

# alive NAME: the pid in NAME's pid file is a live process of that program
alive() {
  local f pid comm
  f=$(pidfile "$1")
  [ -s "$f" ] || return 1
  pid=$(cat "$f")
  [ -d "/proc/$pid" ] || return 1
  comm=$(cat "/proc/$pid/comm" 2>/dev/null || true)
  # a pid file can outlive its process and the pid be reused: only trust the right program
  [ "${comm:0:15}" = "${1:0:15}" ] || [ "$comm" = setsid ]
}

# running NAME: the just-launched process exists and is not a zombie (its comm may still be
# the forking shell's for a moment, so no name check here)
running() {
  local f pid
  f=$(pidfile "$1")
  [ -s "$f" ] || return 1
  pid=$(cat "$f")
  [ -d "/proc/$pid" ] && [ "$(awk '{print $3}' "/proc/$pid/stat" 2>/dev/null)" != Z ]
}

# launch NAME CMD...: run in the foreground mode of the daemon, in its own session, detached
# from our stdio (so a CI pipe is not held open), tagged with TD3_SLURM_OWNER so that `stop`
# can find what it spawned (slurmstepd and job processes) even if a daemon died.
launch() {
  local name=$1
  shift
  TD3_SLURM_OWNER=$STATE setsid "$@" </dev/null >"$LOG/$name.out" 2>&1 &
  echo $! >"$(pidfile "$name")"
}

wait_for() { # wait_for SECONDS DAEMON CMD...: poll CMD; give up early if DAEMON died
  local secs=$1 daemon=$2 i
  shift 2
  for ((i = 0; i < secs * 2; i++)); do
    if declare -F "$1" >/dev/null; then
      "$@" >/dev/null 2>&1 && return 0
    else
      timeout 10 "$@" >/dev/null 2>&1 && return 0
    fi
    if [ "$daemon" != - ] && ! running "$daemon"; then
      say "$daemon exited"
      return 1
    fi
    sleep 0.5
  done
  return 1
}

fail_start() { # fail_start DAEMON MESSAGE: show the daemon's log tail, stop everything, fail
  local name=$1
  shift
  say "ERROR: $*"
  for f in "$LOG/$name.log" "$LOG/$name.out"; do
    [ -s "$f" ] && {
      say "--- tail of $f"
      tail -n 25 "$f" >&2
    }
  done
  cmd_stop || true
  exit 1
}

cmd_install() {
  need_root
  export DEBIAN_FRONTEND=noninteractive
  if command -v slurmctld >/dev/null 2>&1 || [ -x /usr/sbin/slurmctld ]; then
    if [ -x /usr/sbin/slurmdbd ] && [ -x /usr/sbin/mariadbd ] && [ -x /usr/sbin/munged ]; then
      say "packages already installed: $(slurmctld -V 2>/dev/null || true)"
      return 0
    fi
  fi
  say "installing slurm-wlm slurmdbd mariadb-server munge (apt-get)"
  apt-get update -qq || die "apt-get update failed"
  # The packages' own services (munge, mariadb, slurm*) are never used here: keep apt from
  # starting them (and leaving them running) with a temporary policy-rc.d, unless one exists.
  local policy=/usr/sbin/policy-rc.d own_policy=0
  if [ ! -e "$policy" ]; then
    printf '#!/bin/sh\n# temporary, from td3 local-cluster.sh install\nexit 101\n' >"$policy"
    chmod 755 "$policy"
    own_policy=1
  fi
  local rc=0
  apt-get install -y -qq --no-install-recommends slurm-wlm slurmdbd mariadb-server munge >/dev/null || rc=$?
  [ $own_policy = 0 ] || rm -f "$policy"
  [ $rc = 0 ] || die "apt-get install failed (exit $rc)"
  say "installed: $(slurmctld -V)"
}

write_configs() {
  mkdir -p "$ETC" "$RUN" "$LOG" "$SPOOL/ctld" "$SPOOL/d" "$DB" "$BIN"
  chmod 755 "$STATE" "$ETC" "$RUN" "$LOG"

  if [ ! -s "$ETC/munge.key" ]; then
    mungekey --create --keyfile="$ETC/munge.key" --force >/dev/null 2>&1 ||
      dd if=/dev/urandom of="$ETC/munge.key" bs=1024 count=1 status=none
  fi
  chmod 400 "$ETC/munge.key"
  [ -s "$ETC/db.pass" ] || { head -c 18 /dev/urandom | base64 | tr -dc 'A-Za-z0-9' >"$ETC/db.pass"; }
  chmod 600 "$ETC/db.pass"

  local cpus mem
  cpus=${TD3_SLURM_CPUS:-$(nproc)}
  # RealMemory as slurmd itself measures it (never more, or the node would be marked invalid)
  mem=$(slurmd -C 2>/dev/null | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' | head -1)
  [ -n "$mem" ] || mem=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024))
  mem=${TD3_SLURM_MEM_MB:-$mem}
  # TD3_SLURM_FAKE_GPUS=N: the node advertises N "gpu" GRES without devices, so that GPU
  # requests (sbatch --gres=gpu:1, the slurm-gpu profile) are scheduled and accounted; the jobs
  # still run on the CPU.
  local gpus=${TD3_SLURM_FAKE_GPUS:-0} gres_conf="" node_gres=""
  rm -f "$ETC/gres.conf"
  if [ "$gpus" -gt 0 ]; then
    gres_conf="GresTypes=gpu
AccountingStorageTRES=gres/gpu"
    node_gres="Gres=gpu:$gpus"
    # gres/gpu wants a device file per GPU; /dev/null stands in
    for ((g = 0; g < gpus; g++)); do echo "NodeName=$NODE Name=gpu File=/dev/null"; done >"$ETC/gres.conf"
  fi

  cat >"$ETC/slurm.conf" <<EOF
# generated by workflow/slurm/local-cluster.sh: single-node throwaway test cluster
ClusterName=$CLUSTER
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$RUN/munge.socket
CredType=cred/munge
StateSaveLocation=$SPOOL/ctld
SlurmdSpoolDir=$SPOOL/d
SlurmctldPidFile=$RUN/slurmctld.pid
SlurmdPidFile=$RUN/slurmd.pid
SlurmctldLogFile=$LOG/slurmctld.log
SlurmdLogFile=$LOG/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# no cgroups in containers
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
# a job without --mem gets this much per CPU instead of the whole node
DefMemPerCPU=1000
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=10
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=127.0.0.1
AccountingStoragePort=$DBD_PORT
# for connections to slurmdbd the munge socket is given here, not by AuthInfo
AccountingStoragePass=$RUN/munge.socket
AccountingStorageEnforce=associations
# keep the --comment the executor plugin sets (rule and wildcards) in sacct
AccountingStoreFlags=job_comment
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
SlurmdParameters=config_overrides
MinJobAge=300
KillWait=5
InactiveLimit=0
Waittime=0
SlurmctldTimeout=30
SlurmdTimeout=60
$gres_conf
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem $node_gres State=UNKNOWN
PartitionName=$PARTITION Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF

  cat >"$ETC/slurmdbd.conf" <<EOF
# generated by workflow/slurm/local-cluster.sh
AuthType=auth/munge
AuthInfo=socket=$RUN/munge.socket
DbdHost=$NODE
DbdAddr=127.0.0.1
DbdPort=$DBD_PORT
SlurmUser=root
DebugLevel=info
LogFile=$LOG/slurmdbd.log
PidFile=$RUN/slurmdbd.pid
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=$DB_PORT
StorageUser=slurm
StoragePass=$(cat "$ETC/db.pass")
StorageLoc=slurm_acct_db
EOF
  # slurmdbd refuses a config readable by others (it holds the DB password); owner = SlurmUser
  chown root:root "$ETC/slurmdbd.conf"
  chmod 600 "$ETC/slurmdbd.conf"

  # The executor plugin's job step strips SLURM_* variables (SLURM_CONF included) before its
  # inner `srun`; this shim on PATH puts our config back, so nothing has to go to /etc/slurm.
  cat >"$BIN/srun" <<EOF
#!/bin/sh
SLURM_CONF=$ETC/slurm.conf exec /usr/bin/srun "\$@"
EOF
  chmod 755 "$BIN/srun"

  cat >"$STATE/env" <<EOF
export SLURM_CONF=$ETC/slurm.conf
export PATH=$BIN:\$PATH:/usr/sbin
EOF
}

start_munged() {
  rm -f "$RUN/munge.socket" "$RUN/munge.socket.lock"
  launch munged munged --foreground --force --key-file="$ETC/munge.key" --socket="$RUN/munge.socket" \
    --pid-file="$RUN/munged.daemon.pid" --log-file="$LOG/munged.log" --seed-file="$RUN/munged.seed"
  wait_for "$START_TIMEOUT" munged sh -c "munge -s x -S '$RUN/munge.socket' | unmunge -S '$RUN/munge.socket'" ||
    fail_start munged "munged did not answer on $RUN/munge.socket"
}

db() { mariadb --no-defaults -S "$RUN/mysqld.sock" -u root "$@"; }

start_mariadbd() {
  if [ ! -d "$DB/mysql" ]; then
    say "initialising MariaDB datadir $DB"
    mariadb-install-db --no-defaults --datadir="$DB" --user=root --auth-root-authentication-method=socket \
      --skip-test-db >"$LOG/mariadb-install.out" 2>&1 || {
      tail -n 20 "$LOG/mariadb-install.out" >&2
      die "mariadb-install-db failed"
    }
  fi
  launch mariadbd mariadbd --no-defaults --datadir="$DB" --socket="$RUN/mysqld.sock" --port="$DB_PORT" \
    --bind-address=127.0.0.1 --skip-name-resolve --pid-file="$RUN/mariadbd.daemon.pid" \
    --log-error="$LOG/mariadbd.log" --user=root --innodb-buffer-pool-size=64M \
    --innodb-log-file-size=16M --innodb-lock-wait-timeout=900
  wait_for "$START_TIMEOUT" mariadbd mariadb-admin --no-defaults -S "$RUN/mysqld.sock" -u root ping ||
    fail_start mariadbd "mariadbd did not answer on $RUN/mysqld.sock"
  local pw
  pw=$(cat "$ETC/db.pass")
  db -e "CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY '$pw';
         ALTER USER 'slurm'@'127.0.0.1' IDENTIFIED BY '$pw';
         GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1'; FLUSH PRIVILEGES;" ||
    fail_start mariadbd "could not create the slurm database user"
}

start_slurmdbd() {
  # slurmdbd has no -f: it reads slurmdbd.conf from the directory of $SLURM_CONF
  launch slurmdbd slurmdbd -D
  # sacctmgr talks to slurmdbd directly: it answering means the DB schema is up
  wait_for "$START_TIMEOUT" slurmdbd sacctmgr -n -P list cluster format=cluster ||
    fail_start slurmdbd "slurmdbd did not answer on 127.0.0.1:$DBD_PORT"
}

register_accounting() {
  local out
  if [ -z "$(sacctmgr -n -P list cluster "$CLUSTER" format=cluster)" ]; then
    out=$(sacctmgr -i add cluster "$CLUSTER" 2>&1) || fail_start slurmdbd "sacctmgr add cluster: $out"
  fi
  if [ -z "$(sacctmgr -n -P list account "$ACCOUNT" format=account)" ]; then
    out=$(sacctmgr -i add account "$ACCOUNT" cluster="$CLUSTER" description=td3-reacher organization=td3 2>&1) ||
      fail_start slurmdbd "sacctmgr add account: $out"
  fi
  local user
  user=${SUDO_USER:-$(id -un)}
  for u in $(printf '%s\n' root "$user" | sort -u); do
    if [ -z "$(sacctmgr -n -P list assoc cluster="$CLUSTER" account="$ACCOUNT" user="$u" format=user)" ]; then
      out=$(sacctmgr -i add user "$u" account="$ACCOUNT" defaultaccount="$ACCOUNT" cluster="$CLUSTER" 2>&1) ||
        fail_start slurmdbd "sacctmgr add user $u: $out"
    fi
  done
}

node_idle() { timeout 10 sinfo -h -n "$NODE" -o %T | grep -qx idle; }

start_slurmctld() {
  launch slurmctld slurmctld -D -f "$ETC/slurm.conf"
  wait_for "$START_TIMEOUT" slurmctld scontrol ping ||
    fail_start slurmctld "slurmctld did not answer on 127.0.0.1:$CTLD_PORT"
}

start_slurmd() {
  launch slurmd slurmd -D -f "$ETC/slurm.conf" -N "$NODE"
  # a node drained/invalid in an earlier start (state is kept in the spool) gets a new chance
  wait_for 30 slurmd sh -c "sinfo -h -n '$NODE' -o %T | grep -vqE 'unknown|not_responding|^$'" || true
  if timeout 10 sinfo -h -n "$NODE" -o %T | grep -Eq 'drain|down|inval'; then
    say "node $NODE was $(sinfo -h -n "$NODE" -o '%T (%E)'): resuming it"
    scontrol update nodename="$NODE" state=resume || true
  fi
  wait_for "$START_TIMEOUT" slurmd node_idle ||
    fail_start slurmd "node $NODE did not become idle: $(sinfo -h -N -o '%N %T %E' 2>&1)"
}

cmd_start() {
  need_root
  need_cmds
  local running=0 n
  for n in "${DAEMONS[@]}"; do alive "$n" && running=$((running + 1)); done
  if [ "$running" = "${#DAEMONS[@]}" ] && node_idle_or_busy; then
    say "already running ($STATE)"
    return 0
  fi
  if [ "$running" -gt 0 ]; then
    say "partly running ($running of ${#DAEMONS[@]} daemons): restarting"
    cmd_stop
  fi
  for p in $CTLD_PORT $SLURMD_PORT $DBD_PORT $DB_PORT; do
    if (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then
      die "port $p on 127.0.0.1 is already in use (set TD3_SLURM_PORT_BASE to another base)"
    fi
  done
  write_configs
  say "starting in $STATE (node $NODE, cluster $CLUSTER, ports $CTLD_PORT/$SLURMD_PORT/$DBD_PORT/$DB_PORT)"
  start_munged
  start_mariadbd
  start_slurmdbd
  register_accounting
  start_slurmctld
  start_slurmd
  wait_for "$START_TIMEOUT" slurmdbd sacct -n -X -S now-1hours ||
    fail_start slurmdbd "sacct does not answer"
  say "ready: $(sinfo -h -o '%P %D %T %c cpus %m MB')"
  say "use it with: eval \"\$($0 env)\""
}

node_idle_or_busy() { timeout 10 sinfo -h -n "$NODE" -o %T 2>/dev/null | grep -Eqx 'idle|mixed|allocated'; }

# pids of processes tagged with our TD3_SLURM_OWNER (slurmstepd, job steps, orphans)
owned_pids() {
  grep -lzxF "TD3_SLURM_OWNER=$STATE" /proc/[0-9]*/environ 2>/dev/null |
    sed -n 's|^/proc/\([0-9]*\)/environ$|\1|p' | grep -vx "$$" || true
}

# slurmstepd processes of this cluster (they keep $LOG/slurmd.log open) and all their
# descendants (the jobs' processes): only left over if slurmd died while jobs ran
stepd_pids() {
  local p stepds=""
  for p in /proc/[0-9]*; do
    case "$(tr '\0' ' ' 2>/dev/null <"$p/cmdline")" in
    "slurmstepd: "*) ls -l "$p/fd" 2>/dev/null | grep -qF "$STATE/" && stepds="$stepds ${p#/proc/}" ;;
    esac
  done
  [ -n "$stepds" ] || return 0
  ps -eo pid=,ppid= | awk -v roots="$stepds" '
    BEGIN { n = split(roots, r, " "); for (i = 1; i <= n; i++) root[r[i]] = 1 }
    { parent[$1] = $2 }
    END { for (p in parent) { q = p; while (q != "" && q > 1) { if (q in root) { print p; break } q = parent[q] } } }'
}

stop_pid() { # stop_pid NAME PID
  local name=$1 pid=$2 i
  kill -TERM "$pid" 2>/dev/null || return 0
  for ((i = 0; i < 40; i++)); do
    [ -d "/proc/$pid" ] && [ "$(cat /proc/$pid/stat 2>/dev/null | awk '{print $3}')" != Z ] || return 0
    sleep 0.25
  done
  say "$name (pid $pid) ignored SIGTERM for 10 s: SIGKILL"
  kill -KILL "$pid" 2>/dev/null || true
  sleep 0.5
}

cmd_stop() {
  [ -d "$RUN" ] || {
    say "nothing to stop ($STATE does not exist)"
    return 0
  }
  # cancel what is still queued or running, so no slurmstepd outlives slurmd
  if alive slurmctld; then
    scancel --full --quiet -u root 2>/dev/null || true
    [ -z "${SUDO_USER:-}" ] || scancel --full --quiet -u "$SUDO_USER" 2>/dev/null || true
    wait_for 20 - sh -c '[ -z "$(squeue -h -o %i 2>/dev/null)" ]' || say "jobs still listed after scancel"
  fi
  local i n
  for ((i = ${#DAEMONS[@]} - 1; i >= 0; i--)); do
    n=${DAEMONS[i]}
    if alive "$n"; then
      stop_pid "$n" "$(cat "$(pidfile "$n")")"
      say "stopped $n"
    fi
    rm -f "$(pidfile "$n")"
  done
  local left
  left=$(owned_pids; stepd_pids)
  if [ -n "$left" ]; then
    say "killing leftover processes of this cluster: $(echo $left)"
    for p in $left; do kill -KILL "$p" 2>/dev/null || true; done
    sleep 0.5
  fi
  left=$(owned_pids; stepd_pids)
  [ -z "$left" ] || die "processes still running: $(echo $left)"
  say "stopped; nothing of $STATE is running"
}

cmd_status() {
  local n rc=0
  for n in "${DAEMONS[@]}"; do
    if alive "$n"; then
      printf '%-10s running (pid %s)\n' "$n" "$(cat "$(pidfile "$n")")"
    else
      printf '%-10s stopped\n' "$n"
      rc=3
    fi
  done
  if [ $rc = 0 ]; then
    sinfo -N -o '%N %P %T %c %m' || rc=3
    squeue || true
  fi
  return $rc
}

cmd_clean() {
  cmd_stop
  case $STATE in
  / | /tmp | /root | /home | "") die "refusing to delete $STATE" ;;
  esac
  rm -rf "$STATE"
  say "removed $STATE"
}

case ${1:-} in
install) cmd_install ;;
start) cmd_start ;;
stop) cmd_stop ;;
status) cmd_status ;;
clean) cmd_clean ;;
env) echo "export SLURM_CONF=$ETC/slurm.conf; export PATH=$BIN:\$PATH:/usr/sbin" ;;
*)
  echo "usage: $0 install|start|stop|status|env|clean   (state in \$TD3_SLURM_DIR, default /tmp/td3-slurm)" >&2
  exit 2
  ;;
esac

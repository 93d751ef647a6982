#!/usr/bin/env bash
# A one-node Slurm with accounting on 127.0.0.1, for tests/test_cluster_slurm.py (and by hand).
#
# Installs Debian's slurm-wlm, slurmdbd, munge and mariadb-server when they are missing (as root;
# about 70 s with apt-get update), then starts, each only if it is not already running: munged,
# MariaDB (database slurm_acct_db, user slurm on localhost), slurmdbd, slurmctld and slurmd, with
# cluster "mgpipe", account "mgpipe" (root and the caller are its users) and
# AccountingStorageEnforce=associations, so a job under an unknown account is refused at
# submission, as on a real cluster. One partition "debug" holds the node (this machine's CPUs,
# its memory less 2 GB). No cgroups (containers lack them): proctrack/linuxproc, task/none.
# Idempotent: a second run finds everything up and changes nothing. Logs and state:
# /var/log/slurm-mgpipe/ and /var/lib/slurm-mgpipe/.
#
#   bash tests/cluster/start_slurm.sh          # install if needed, start, wait until the node is idle
#   bash tests/cluster/start_slurm.sh --stop   # stop the Slurm daemons (by their pid files)
# Exit status 3: Slurm cannot be installed here (not root, no apt-get, or apt-get failed); the
# test skips with this script's message. Any other failure is a failure.
set -euo pipefail

LOG=/var/log/slurm-mgpipe
STATE=/var/lib/slurm-mgpipe
CONF=/etc/slurm
NODE=mgpipe-node
CLUSTER=mgpipe
ACCOUNT=mgpipe

running() { pgrep -x "$1" >/dev/null; }

stop_daemons() {  # each by the pid its own pid file holds
    for d in slurmd slurmctld slurmdbd; do
        if [[ -s /run/$d.pid ]]; then kill "$(cat "/run/$d.pid")" 2>/dev/null || true; fi
    done
}

if [[ "${1:-}" == "--stop" ]]; then
    stop_daemons
    exit 0
fi

if [[ $(id -u) -ne 0 ]]; then
    echo "start_slurm.sh: needs root (apt-get, the daemons' users and files)" >&2
    exit 3
fi

if ! command -v slurmctld >/dev/null || ! command -v slurmdbd >/dev/null \
    || ! command -v munged >/dev/null || ! command -v mariadbd >/dev/null; then
    echo "== installing slurm-wlm slurmdbd munge mariadb-server"
    if ! command -v apt-get >/dev/null; then
        echo "start_slurm.sh: Slurm is not installed and there is no apt-get to install it" >&2
        exit 3
    fi
    t0=$SECONDS
    if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
        slurm-wlm slurmdbd munge mariadb-server >/dev/null; }; then
        echo "start_slurm.sh: apt-get could not install slurm-wlm slurmdbd munge mariadb-server" >&2
        exit 3
    fi
    echo "   installed in $((SECONDS - t0)) s"
fi

mkdir -p "$LOG" "$STATE/ctld" "$STATE/d" /run/munge /run/mysqld
chown munge:munge /run/munge
chown mysql:mysql /run/mysqld

# --- munge (authentication between the Slurm daemons and commands) ---
if [[ ! -s /etc/munge/munge.key ]]; then
    dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
if ! running munged; then
    runuser -u munge -- /usr/sbin/munged
fi

# --- MariaDB, the accounting storage ---
if ! running mariadbd; then
    if [[ ! -d /var/lib/mysql/mysql ]]; then
        mariadb-install-db --user=mysql --datadir=/var/lib/mysql >/dev/null
    fi
    (setsid mariadbd --user=mysql --bind-address=127.0.0.1 >"$LOG/mariadb.log" 2>&1 &)
    for _ in $(seq 60); do
        mariadb -e 'select 1' >/dev/null 2>&1 && break
        sleep 1
    done
fi
mariadb -e "CREATE DATABASE IF NOT EXISTS slurm_acct_db;
CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY 'mgpipe-test';
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost'; FLUSH PRIVILEGES;"

# --- configuration ---
cpus=$(nproc)
mem=$(($(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) - 2048))
cat >"$CONF/slurmdbd.conf.new" <<EOF
DbdHost=localhost
DbdAddr=127.0.0.1
SlurmUser=root
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageUser=slurm
StoragePass=mgpipe-test
StorageLoc=slurm_acct_db
LogFile=$LOG/slurmdbd.log
PidFile=/run/slurmdbd.pid
EOF
cat >"$CONF/slurm.conf.new" <<EOF
ClusterName=$CLUSTER
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=$LOG/slurmctld.log
SlurmdLogFile=$LOG/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStorageEnforce=associations
JobAcctGatherType=jobacct_gather/linux
JobCompType=jobcomp/none
MinJobAge=300
ReturnToService=2
SchedulerType=sched/backfill
MpiDefault=none
NodeName=$NODE NodeHostname=$(hostname) NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
changed=0
for f in slurm.conf slurmdbd.conf; do
    if ! cmp -s "$CONF/$f.new" "$CONF/$f"; then
        mv "$CONF/$f.new" "$CONF/$f"
        changed=1
    else
        rm "$CONF/$f.new"
    fi
done
chmod 600 "$CONF/slurmdbd.conf"
if [[ $changed == 1 ]]; then  # a new configuration: restart what runs on the old one
    stop_daemons
    sleep 2
fi

# --- the daemons ---
if ! running slurmdbd; then
    slurmdbd
    for _ in $(seq 30); do
        sacctmgr -n show cluster >/dev/null 2>&1 && break
        sleep 1
    done
fi
if ! sacctmgr -n -P show cluster format=cluster | grep -qx "$CLUSTER"; then
    sacctmgr -i add cluster "$CLUSTER" >/dev/null
fi
if ! sacctmgr -n -P show account format=account | grep -qx "$ACCOUNT"; then
    sacctmgr -i add account "$ACCOUNT" cluster="$CLUSTER" description=tests organization=mgpipe >/dev/null
fi
for user in root ${SUDO_USER:-}; do
    if ! sacctmgr -n -P show assoc where user="$user" account="$ACCOUNT" format=user | grep -qx "$user"; then
        sacctmgr -i add user "$user" account="$ACCOUNT" cluster="$CLUSTER" >/dev/null
    fi
done
if ! running slurmctld; then
    slurmctld
fi
if ! running slurmd; then
    slurmd -N "$NODE"
fi
for _ in $(seq 60); do
    state=$(sinfo -h -n "$NODE" -o %T 2>/dev/null || true)
    case "$state" in
        idle | mixed | allocated) break ;;
        down* | drain*) scontrol update nodename="$NODE" state=resume >/dev/null 2>&1 || true ;;
    esac
    sleep 1
done
state=$(sinfo -h -n "$NODE" -o %T 2>/dev/null || true)
if [[ "$state" != idle && "$state" != mixed && "$state" != allocated ]]; then
    echo "start_slurm.sh: node $NODE is '$state' (see $LOG/slurmctld.log, $LOG/slurmd.log)" >&2
    exit 1
fi
echo "slurm up: cluster $CLUSTER, account $ACCOUNT, node $NODE ($cpus CPUs, $mem MB), partition debug"

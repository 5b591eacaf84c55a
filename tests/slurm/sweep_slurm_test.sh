#!/bin/bash
# Integration test: a real single-node Slurm cluster (Debian 12's slurmctld,
# slurmd and munge) runs an emitted sweep plan; its merged summary must
# equal a local run of the same plan (every metric except the machine's:
# runtime_s, the time_*_s phase timings, peak_rss_mb, peak_rss_run_mb). Starts its own munged (private socket) and
# daemons on private ports under a temporary folder, and stops them.
# Usage: sweep_slurm_test.sh AUVSLAM_BINARY SOURCE_DIR
set -euo pipefail
AUVSLAM=$(readlink -f "$1")
SRC=$(readlink -f "$2")
T=$(mktemp -d /tmp/auvslam-slurm.XXXXXX)
MUNGED_PID=""
cleanup() {
  set +e
  if [ -f "$T/slurm.conf" ]; then
    SLURM_CONF="$T/slurm.conf" scontrol shutdown >/dev/null 2>&1
    sleep 1
  fi
  for f in "$T/slurmctld.pid" "$T/slurmd.pid"; do
    [ -f "$f" ] && kill "$(cat "$f")" 2>/dev/null
  done
  [ -n "$MUNGED_PID" ] && kill "$MUNGED_PID" 2>/dev/null
  sleep 1
  rm -rf "$T"
}
trap cleanup EXIT

for b in munged slurmctld slurmd sbatch squeue scontrol; do
  command -v "$b" >/dev/null || { echo "FAIL: $b not installed (scripts/install-deps.sh installs it)"; exit 1; }
done
[ "$(id -u)" -eq 0 ] || { echo "FAIL: the single-node Slurm test runs as root"; exit 1; }

# munge with a private key and socket.
mkdir -p "$T/munge" "$T/state" "$T/spool" "$T/out"
chmod 700 "$T/munge"
dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$T/munge/munge.key"
munged --force --key-file="$T/munge/munge.key" --socket="$T/munge/munge.sock" \
  --pid-file="$T/munged.pid" --log-file="$T/munged.log" --seed-file="$T/munge/seed"
MUNGED_PID=$(cat "$T/munged.pid")

HOST=$(hostname)
PORT=$((20000 + ($$ % 20000)))
NODE=$(slurmd -C | head -1)
cat > "$T/slurm.conf" <<CONF
ClusterName=auvslamtest
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge/munge.sock
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
$NODE State=UNKNOWN
PartitionName=auvslam Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$T/slurm.conf"
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for i in $(seq 1 60); do
  if sinfo -h -o %t 2>/dev/null | grep -q idle; then break; fi
  sleep 1
done
sinfo -h -o %t | grep -q idle || { echo "FAIL: the node did not come up"; cat "$T/slurmctld.log" "$T/slurmd.log"; exit 1; }

# The plan: 2 parameter values x 2 seeds on the bundled sample.
cat > "$T/plan.yaml" <<PLAN
dataset: $SRC/datasets/samples/mini-survey
backends: [rbpf-grid]
seeds: [1, 2]
parameters:
  backends.rbpf-grid.particles: [5, 10]
PLAN
"$AUVSLAM" sweep --plan "$T/plan.yaml" --out "$T/slurm-out" --emit-slurm "$T/slurm" --max-memory-mb 4000
grep -q -- '--max-memory-mb 4000' "$T/slurm/array.sbatch" || { echo "FAIL: the array task has no memory budget"; exit 1; }
bash "$T/slurm/submit.sh" | tee "$T/submit.txt"
for i in $(seq 1 300); do
  if [ -z "$(squeue -h 2>/dev/null)" ]; then break; fi
  sleep 1
done
[ -z "$(squeue -h)" ] || { echo "FAIL: jobs still queued after 300 s"; squeue; exit 1; }
[ -f "$T/slurm-out/summary.csv" ] || { echo "FAIL: the merge job wrote no summary"; cat "$T/slurm-out/slurm-logs/"* 2>/dev/null; exit 1; }

"$AUVSLAM" sweep --plan "$T/plan.yaml" --out "$T/local-out"
filter() { grep -v -E ',(runtime_s|time_[a-z_]+_s|peak_rss_mb|peak_rss_run_mb),' "$1"; }
if ! diff <(filter "$T/local-out/summary.csv") <(filter "$T/slurm-out/summary.csv"); then
  echo "FAIL: the Slurm summary differs from the local one"
  exit 1
fi
rows=$(filter "$T/slurm-out/summary.csv" | wc -l)
[ "$rows" -gt 10 ] || { echo "FAIL: only $rows summary rows"; exit 1; }
grep -q 'plot-ate-rmse-m-vs-backends-rbpf-grid-particles' "$T/slurm-out/report.html" || { echo "FAIL: no sweep plot"; exit 1; }
echo "PASS: $(grep -c . "$T/slurm-out/summary.csv") summary rows, Slurm and local agree"

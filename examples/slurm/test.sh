#!/bin/bash
# The Slurm path for real, on a one-node cluster started here (Debian's slurm-wlm, run as
# root): a 4-task array job of `simulate --shard auto` and the merge as a dependent job, whose
# table must equal the unsharded run's byte for byte. Used by .ci/run after the test suite.
#   examples/slurm/test.sh FRICTIONMAP_BINARY
set -euo pipefail
FM=$(realpath "$1")
HERE=$(dirname "$(realpath "$0")")
ROOT=$(realpath "$HERE/../..")
WORK=$(mktemp -d /tmp/frictionmap-slurm.XXXXXX)
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    rm -rf "$WORK"
}
trap cleanup EXIT

# munge, then the controller and the node daemon in the foreground of background jobs.
mkdir -p /etc/munge /var/log/munge /var/lib/munge /run/munge
[ -f /etc/munge/munge.key ] || mungekey --create
chown -R munge:munge /etc/munge /var/log/munge /var/lib/munge /run/munge
chmod 700 /etc/munge
pgrep -x munged >/dev/null || runuser -u munge -- /usr/sbin/munged
mkdir -p /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
H=$(hostname -s)
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=local
SlurmctldHost=$H
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
NodeName=$H CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
/usr/sbin/slurmctld -D >"$WORK/slurmctld.log" 2>&1 & pids+=($!)
/usr/sbin/slurmd -D >"$WORK/slurmd.log" 2>&1 & pids+=($!)
for _ in $(seq 60); do
    sinfo -h -o %T 2>/dev/null | grep -qE 'idle|mixed|alloc' && break
    sleep 1
done
sinfo -h -o %T | grep -qE 'idle|mixed|alloc' || { echo "slurm did not come up"; cat "$WORK"/*.log; exit 1; }

SCENARIO="$ROOT/tests/data/slurm_sweep.toml"
export FRICTIONMAP="$FM" BACKEND=cpu
out=$("$HERE/submit.sh" "$SCENARIO" "$WORK/run" 4)
echo "$out"
merge_id=$(echo "$out" | sed -n 's/.*merge job \([0-9]*\).*/\1/p')
for _ in $(seq 300); do
    [ -z "$(squeue -h -j "$merge_id" 2>/dev/null)" ] && break
    sleep 1
done
[ -f "$WORK/run/results.csv" ] || { echo "no merged table"; cat "$WORK"/run/*.log "$WORK"/*.log 2>/dev/null; exit 1; }
"$FM" simulate "$SCENARIO" --backend cpu --out "$WORK/whole.csv" 2>"$WORK/whole.log"
cmp "$WORK/whole.csv" "$WORK/run/results.csv"
shards=$(ls "$WORK"/run/shards/part-*.csv | wc -l)
echo "slurm: $shards array tasks merged = the unsharded run, byte for byte ($(($(wc -l < "$WORK/whole.csv") - 1)) rows)"

# Each task plans only its part: its plan line counts its own instances (together the whole
# run's, each fewer), and says how long its planning took.
planned() { sed -n 's/^plan: \([0-9]*\) instances.*planned in \([0-9.]*\) s.*/\1 \2/p' "$1"; }
read -r whole_n whole_s < <(planned "$WORK/whole.log")
sum=0
for log in "$WORK"/run/frictionmap-shard-*_*.log; do
    read -r n s < <(planned "$log") || { echo "no plan line in $log"; cat "$log"; exit 1; }
    echo "slurm task $(basename "$log"): plan: $n of the run's $whole_n instances, planned in $s s (whole run: $whole_s s)"
    [ "$n" -lt "$whole_n" ] || { echo "a task planned the whole run"; exit 1; }
    sum=$((sum + n))
done
[ "$sum" -eq "$whole_n" ] || { echo "the tasks planned $sum instances, the run has $whole_n"; exit 1; }

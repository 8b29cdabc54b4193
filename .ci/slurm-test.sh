#!/usr/bin/env bash
# A real single-node Slurm on localhost (Debian's slurm-wlm and munge): the survey of a
# generated plant (6 scans) submitted with `bim2scan cluster slurm` as an array of 3 tasks plus
# the merge job must give the same bytes as a local `scan`; a task cancelled mid-scan and the
# recipe run again must recompute only the missing scans; `survey merge` on a truncated scan
# names it. Needs root (it starts munged, slurmctld and slurmd, and stops them at the end,
# whatever happens). Usage: .ci/slurm-test.sh [path/to/bim2scan]
set -euo pipefail

BIN=$(realpath "${1:-target/release/bim2scan}")
WORK=$(mktemp -d /tmp/bim2scan-slurm.XXXXXX)
LOG=$WORK/daemons
mkdir -p "$LOG"

if ! command -v slurmctld > /dev/null || ! command -v munged > /dev/null; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge > "$LOG/apt.log" 2>&1 ||
        { tail -n 20 "$LOG/apt.log"; exit 1; }
fi

stop() {
    set +e
    scancel --quiet --user=root 2> /dev/null
    [ -f "$WORK/slurmd.pid" ] && kill "$(cat "$WORK/slurmd.pid")" 2> /dev/null
    [ -f "$WORK/slurmctld.pid" ] && kill "$(cat "$WORK/slurmctld.pid")" 2> /dev/null
    [ -f "$WORK/munged.pid" ] && kill "$(cat "$WORK/munged.pid")" 2> /dev/null
    sleep 1
    pkill -f "slurmd -N localhost" 2> /dev/null
    pkill -x slurmctld 2> /dev/null
}
trap stop EXIT

# munge: a key, the daemon as root (--force: this throwaway node has no munge user setup).
mkdir -p /etc/munge /var/log/munge /var/lib/munge /run/munge
[ -s /etc/munge/munge.key ] || mungekey --create --keyfile=/etc/munge/munge.key
chmod 0600 /etc/munge/munge.key
munged --force --pid-file="$WORK/munged.pid" --log-file="$LOG/munged.log"

cpus=$(nproc)
mem=$(($(awk '/MemTotal/ {print int($2/1024)}' /proc/meminfo) / 2))
mkdir -p /etc/slurm "$WORK/spool/ctld" "$WORK/spool/d"
cat > /etc/slurm/slurm.conf << EOF
ClusterName=bim2scan-ci
SlurmctldHost=localhost
AuthType=auth/munge
SlurmUser=root
SlurmdUser=root
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
# A merge whose tasks failed or were cancelled is removed instead of pending forever.
SchedulerParameters=kill_invalid_depend
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
StateSaveLocation=$WORK/spool/ctld
SlurmdSpoolDir=$WORK/spool/d
SlurmctldLogFile=$LOG/slurmctld.log
SlurmdLogFile=$LOG/slurmd.log
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=ci Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -i
slurmd -N localhost
for _ in $(seq 60); do
    sinfo -h -o %t 2> /dev/null | grep -qE '^(idle|mix|alloc)' && break
    sleep 1
done
sinfo -h -o '%P %t %c' | grep -qE 'idle|mix|alloc' || { echo "slurm did not come up"; tail -n 30 "$LOG"/*.log; exit 1; }
echo "slurm up: $(sinfo -h -o '%P %t %c cpus')"

cd "$WORK"
# 1/16: each scan takes seconds on one core, long enough to cancel a task while it scans.
"$BIN" generate plant --size small --seed 4 --positions 6 --resolution 1/16 --out plant.ifc > /dev/null
# With a voxel-subsampled merged cloud, which the merge job makes from the tasks' spools.
sed -i 's/^out = "scans"$/out = "scans"\nsubsample_voxel = 0.05/' plant.survey.toml
grep -q '^subsample_voxel = 0.05$' plant.survey.toml || { echo "survey file not as expected"; exit 1; }
# The reference: a local run of the same survey from the same folder.
"$BIN" scan plant.survey.toml --out local > /dev/null 2>&1

# Wait (bounded) until the jobs given (default: all of ours) are neither queued nor running.
wait_jobs() {
    local limit=$1; shift
    local which=(-u root)
    [ $# -gt 0 ] && which=(-j "$(IFS=,; echo "$*")")
    for _ in $(seq "$limit"); do
        [ -z "$(squeue -h "${which[@]}" 2> /dev/null)" ] && return 0
        sleep 1
    done
    echo "jobs did not finish in time:"; squeue; return 1
}
same() {
    # parts/ differs by design: the tasks' part manifests also name their spools.
    [ -f scans/merged.las ] || { echo "$1: no merged cloud"; exit 1; }
    diff -r --exclude=logs --exclude=parts local scans > "$WORK/diff" ||
        { echo "$1: outputs differ from the local run"; head -n 20 "$WORK/diff"; exit 1; }
    echo "ok: $1"
}

"$BIN" cluster slurm plant.survey.toml --out recipe --tasks 3 --cpus-per-task 1 --mem 1G --time 00:10:00
bash recipe/submit.sh
wait_jobs 600
for f in scans/logs/scan_0.out scans/logs/scan_1.out scans/logs/scan_2.out scans/logs/merge.out; do
    [ -f "$f" ] || { echo "missing log $f"; ls -R scans; exit 1; }
done
same "3-task array + merge job"

# Preemption: lose two scans, then cancel a task while it is scanning again; resubmitting the
# recipe recomputes only what is missing.
rm scans/manifest.json scans/scan_001.las scans/scan_004.las
"$BIN" cluster slurm plant.survey.toml --out recipe --tasks 3 --cpus-per-task 1 --mem 1G --time 00:10:00 > /dev/null
bash recipe/submit.sh > "$WORK/submit2"
read -r array merge < scans/logs/jobs
for _ in $(seq 300); do
    squeue -h -j "${array}_1" -t R 2> /dev/null | grep -q . && break
    sleep 0.2
done
scancel "${array}_1" || true
wait_jobs 600 "$array"
# The merge's dependency can no longer be met: it must not have run.
[ -f scans/manifest.json ] && { echo "the merge ran although a task was cancelled"; exit 1; }
scancel "$merge" 2> /dev/null || true
wait_jobs 60
bash recipe/submit.sh > "$WORK/submit3"
wait_jobs 600
rescanned=$(cat scans/logs/scan_*.out | grep -c "points of" || true)
reused=$(cat scans/logs/scan_*.out | grep -c "checksum valid" || true)
echo "third submission: $rescanned scans computed, $reused reused"
[ "$rescanned" -le 2 ] && [ "$reused" -ge 4 ] || { echo "resume recomputed more than the missing scans"; cat scans/logs/scan_*.out; exit 1; }
same "cancelled task resubmitted with --resume"

# A truncated scan file: the merge names it.
truncate -s 1000 scans/scan_003.las
if "$BIN" survey merge scans > "$WORK/merge.out" 2>&1; then
    echo "survey merge accepted a truncated scan"; exit 1
fi
grep -q "scan_003.las" "$WORK/merge.out" || { cat "$WORK/merge.out"; exit 1; }
echo "ok: survey merge names the truncated scan_003.las"

# A data set of 3 plants as a 2-task array (one plant per item) plus `dataset merge`: the same
# bytes as a whole local run.
args=(--layout pointcept --plants 3 --size small --seed 2 --resolution 1/32)
"$BIN" dataset "${args[@]}" --out data_local > /dev/null 2>&1
"$BIN" dataset "${args[@]}" --out data --prepare > /dev/null
"$BIN" cluster slurm data --out data_recipe --tasks 2 --cpus-per-task 1 --mem 1G --time 00:10:00 > /dev/null
bash data_recipe/submit.sh
wait_jobs 600
diff -r --exclude=logs data_local data > "$WORK/diff" ||
    { echo "data set: differs from the local run"; head -n 20 "$WORK/diff"; cat data/logs/*.out; exit 1; }
echo "ok: data set as a 2-task array + dataset merge"
echo "slurm test passed ($WORK)"

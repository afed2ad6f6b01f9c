#!/bin/sh
# vcanoid hil campaign --slurm on a real single-node Slurm cluster started
# here (docs/hil.md, "Campaigns"): munged, slurmctld and slurmd on this
# machine, as root, with every file in a scratch folder. A 4-shard campaign
# goes through sbatch as one array task per shard; its merged result must
# equal the same campaign run here shard by shard and merged.
#   hil_slurm_test.sh BIN_DIR SOURCE_DIR
# Exit 77 (skipped) without root or without slurm-wlm and munge.
set -eu
bin=$(cd "$1" && pwd); src=$(cd "$2" && pwd)
spec="$src/tests/tools/hil/campaign.yaml"
for tool in munged slurmctld slurmd sbatch squeue sinfo; do
  command -v "$tool" >/dev/null || { echo "skip: $tool missing (install slurm-wlm munge)"; exit 77; }
done
[ "$(id -u)" = 0 ] || { echo "skip: the cluster runs as root here"; exit 77; }

d=$(mktemp -d "${TMPDIR:-/tmp}/vcanoid-slurm-XXXXXX")
chmod 755 "$d"
pids=""
cleanup() {
  status=$?
  for p in $pids; do kill "$p" 2>/dev/null || true; done
  for p in $pids; do
    for _ in 1 2 3 4 5 6 7 8 9 10; do kill -0 "$p" 2>/dev/null || break; sleep 0.2; done
    kill -9 "$p" 2>/dev/null || true
  done
  if [ "$status" = 0 ]; then rm -rf "$d"; else echo "kept: $d (logs: munged.log slurmctld.log slurmd.log)"; fi
}
trap cleanup EXIT
free_port() { /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

# munged as user munge, its key, socket and logs here.
mkdir -p "$d/munge"
cp /etc/munge/munge.key "$d/munge/munge.key" 2>/dev/null || mungekey --create --keyfile="$d/munge/munge.key"
chown -R munge:munge "$d/munge"
chmod 700 "$d/munge"
chmod 400 "$d/munge/munge.key"
runuser -u munge -- munged --foreground --force --key-file="$d/munge/munge.key" --socket="$d/munge/munge.sock" \
  --pid-file="$d/munge/munged.pid" --log-file="$d/munge/munged.log" --seed-file="$d/munge/seed" >"$d/munged.log" 2>&1 &
pids="$pids $!"
for _ in $(seq 100); do [ -S "$d/munge/munge.sock" ] && break; sleep 0.1; done

host=$(hostname -s)
mkdir -p "$d/state" "$d/spool"
cat >"$d/slurm.conf" <<CONF
ClusterName=vcanoidtest
SlurmctldHost=$host
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$d/munge/munge.sock
CredType=cred/munge
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
NodeName=$host CPUs=2 State=UNKNOWN
PartitionName=hil Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$d/slurm.conf"
slurmctld -D -f "$SLURM_CONF" >"$d/slurmctld.log" 2>&1 &
pids="$pids $!"
slurmd -D -f "$SLURM_CONF" >"$d/slurmd.log" 2>&1 &
pids="$pids $!"
up=no
for _ in $(seq 150); do
  if sinfo -h -o '%T' 2>/dev/null | grep -q idle; then up=yes; break; fi
  sleep 0.2
done
[ "$up" = yes ] || { echo "FAIL: the node never came up:"; sinfo 2>&1; tail -20 "$d/slurmctld.log" "$d/slurmd.log"; exit 1; }

# The campaign through Slurm. Its 0.1 s cells fail by design: status 1.
status=0
(cd "$d" && "$bin/vcanoid" hil campaign "$spec" --slurm --out "$d/slurm") >"$d/slurm.txt" 2>&1 || status=$?
cat "$d/slurm.txt"
[ "$status" = 1 ] || { echo "FAIL: vcanoid hil campaign --slurm exited $status, expected 1"; exit 1; }
grep -q "submitted job .*: 4 array tasks" "$d/slurm.txt" || { echo "FAIL: no job array submitted"; exit 1; }
grep -q "4/4 shards done" "$d/slurm.txt" || { echo "FAIL: no progress to 4/4"; exit 1; }
grep -q "^#SBATCH --array=0-3$" "$d/slurm/campaign.sbatch" || { echo "FAIL: not a 4-task array"; exit 1; }
for i in 0 1 2 3; do
  ls "$d/slurm/slurm-"*"_$i.out" >/dev/null 2>&1 || { echo "FAIL: array task $i left no output"; exit 1; }
done

# The same campaign here, shard by shard, then merged.
# Round-robin: shard i has runs i and i + 4, so shards 2 and 3 hold the 0.1 s cells.
for i in 0 1 2 3; do
  s=0
  (cd "$d" && "$bin/vcanoid" hil campaign "$spec" --shard "$i/4" --out "$d/local") >"$d/local-$i.txt" 2>&1 || s=$?
  want=0; [ "$i" -ge 2 ] && want=1
  [ "$s" = "$want" ] || { echo "FAIL: shard $i/4 exited $s, expected $want"; cat "$d/local-$i.txt"; exit 1; }
done
s=0
"$bin/vcanoid" hil merge "$d/local/shard-3-of-4.json" "$d/local/shard-1-of-4.json" "$d/local/shard-0-of-4.json" \
  "$d/local/shard-2-of-4.json" --json "$d/local/merged.json" --junit "$d/local/merged.xml" >"$d/merge.txt" || s=$?
[ "$s" = 1 ] || { echo "FAIL: merge exited $s, expected 1"; exit 1; }
cmp "$d/slurm/merged.json" "$d/local/merged.json" || { echo "FAIL: Slurm's merged JSON differs from the local run's"; diff "$d/slurm/merged.json" "$d/local/merged.json" | head -20; exit 1; }
cmp "$d/slurm/merged.xml" "$d/local/merged.xml" || { echo "FAIL: Slurm's merged JUnit differs from the local run's"; exit 1; }
/usr/bin/python3 - "$d/local/merged.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert d["total"] == 8 and d["passed"] == 4, (d["total"], d["passed"])
assert [c["run"] for c in d["cases"]] == list(range(8)), [c["run"] for c in d["cases"]]
assert d["axes"]["limit"] == {"0.25": {"passed": 4, "total": 4, "rate": 1.0}, "0.1": {"passed": 0, "total": 4, "rate": 0.0}}, d["axes"]
assert d["axes"]["joint"]["left_knee"]["rate"] == 0.5 and d["axes"]["seed"]["2"]["total"] == 4, d["axes"]
PY
cat "$d/merge.txt"
echo "ok: 4 shards through slurmctld/slurmd, merged, equal to the local run"

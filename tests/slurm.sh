#!/usr/bin/env bash
# chore campaign --slurm through a one-node Slurm cluster this test starts on this machine
# (Debian's slurmctld, slurmd and munge; every daemon on 127.0.0.1, its files under WORKDIR):
# the campaign's missions run as a job array and their results are collected.
# Usage: slurm.sh CHORE_BINARY SOURCE_DIR WORKDIR
# Exit 77 (skipped) when the Slurm or munge programs are missing or this is not root.
set -uo pipefail
CHORE=$(readlink -f "$1")
SRC=$(readlink -f "$2")
W=$(readlink -m "$3")
for p in slurmctld slurmd sbatch sinfo munged; do
  command -v "$p" >/dev/null || { echo "SKIP: $p not installed (scripts/test installs slurmctld slurmd slurm-client munge)"; exit 77; }
done
[ "$(id -u)" = 0 ] || { echo "SKIP: starting slurmd takes root"; exit 77; }
rm -rf "$W"
mkdir -p "$W"/{state,spool,log,munge}
fail() { echo "FAIL: $*"; for f in "$W"/log/*; do echo "== $f"; tail -20 "$f"; done; exit 1; }
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done
  sleep 0.5
  for p in "${PIDS[@]}"; do kill -9 "$p" 2>/dev/null; done
}
trap cleanup EXIT

# munge with a key of its own, on a socket of its own
dd if=/dev/urandom of="$W/munge/munge.key" bs=1024 count=1 status=none
chmod 711 "$W/munge"
chmod 400 "$W/munge/munge.key"
munged -F -f --key-file="$W/munge/munge.key" --socket="$W/munge/socket" --pid-file="$W/munge/pid" \
  --log-file="$W/log/munged.log" --seed-file="$W/munge/seed" > "$W/log/munged.out" 2>&1 &
PIDS+=($!)

NODE=$(hostname -s)
CPUS=$(nproc)
PORT=$((16000 + RANDOM % 4000))
cat > "$W/slurm.conf" <<EOF
ClusterName=chore_test
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$W/munge/socket
CredType=cred/munge
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/slurmctld.pid
SlurmdPidFile=$W/slurmd.pid
SlurmctldLogFile=$W/log/slurmctld.log
SlurmdLogFile=$W/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SchedulerType=sched/builtin
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$CPUS State=UNKNOWN
PartitionName=test Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$W/slurm.conf"
for i in $(seq 50); do [ -S "$W/munge/socket" ] && break; sleep 0.1; done
[ -S "$W/munge/socket" ] || fail "munged did not start"
slurmctld -D -i -f "$SLURM_CONF" > "$W/log/slurmctld.out" 2>&1 &
PIDS+=($!)
slurmd -D -f "$SLURM_CONF" > "$W/log/slurmd.out" 2>&1 &
PIDS+=($!)
ok=0
for i in $(seq 100); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed)'; then ok=1; break; fi
  sleep 0.2
done
[ "$ok" = 1 ] || fail "the node did not come up: $(sinfo 2>&1 | tail -2)"

export CHORE_HOME="$W/home"  # a knowledge base of its own
cd "$W" || exit 1
"$CHORE" campaign --slurm --homes "$SRC/data/homes/home.json" --generated none --chores clean_mug,wipe_window --seeds 1 \
  --faults none,loss10 --out "$W/campaign" --json "$W/campaign.json" > "$W/campaign.out" 2>&1 \
  || fail "campaign: $(tail -5 "$W/campaign.out")"
python3 - "$W" <<'PY' || fail "results"
import json, os, sys
w = sys.argv[1]
r = json.load(open(os.path.join(w, "campaign.json")))
assert r["slurm"] is True, r["slurm"]
assert r["missions"] == 4, r["missions"]
assert r["crashed"] == 0, r["crashed"]
assert r["knowledge_base_unchanged"], "knowledge base"
ok = sum(row["success"] for row in r["rows"])
assert ok == 4, [(x["chore"], x["fault"], x["cause"]) for x in r["rows"]]
# each mission ran as a task of the array: its output file is there
outs = [f for f in os.listdir(os.path.join(w, "campaign", "cells")) if f.endswith(".out")]
assert len(outs) == 4, outs
print("slurm campaign: 4 missions as array tasks, all succeeded")
PY
# resumable: a second run submits nothing
"$CHORE" campaign --slurm --homes "$SRC/data/homes/home.json" --generated none --chores clean_mug,wipe_window --seeds 1 \
  --faults none,loss10 --out "$W/campaign" > "$W/campaign2.out" 2>&1 || fail "second campaign"
grep -q "4 done before, 0 to run" "$W/campaign2.out" || fail "not resumed: $(grep missions "$W/campaign2.out")"
grep -q sbatch "$W/campaign2.out" && fail "the second run submitted a job"
echo "PASS"

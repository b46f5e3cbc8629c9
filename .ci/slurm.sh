#!/bin/bash
# Optional CI stage: the cluster path of sharp_eval on a single-node Slurm (docs/fleet_replay.md).
#
#   bash .ci/slurm.sh            (from the repository root, after the build; as root)
#
# Starts munged and a one-node Slurm (Debian's slurm-wlm and munge) configured in a temporary
# directory (nothing in /etc is touched), generates a few dozen synthetic scenarios, runs
# examples/fleet/slurm/submit.sh with a 3-shard array job and the dependent merge job, and checks that the
# manifest, steps file and metric tables equal those of a single-process run, and that
# `sharp_eval check` passes. Everything it started is stopped on exit.
#
# Skips (exit 0, a line starting with "SKIP:") where Slurm cannot start: binaries missing, not
# root, daemons that do not come up. SHARP_SLURM_REQUIRED=1 turns a skip into a failure.
# SHARP_SLURM_INSTALL=1 first installs slurm-wlm and munge with apt-get when they are missing.
# Env: SHARP_BUILD_DIR (default build), SHARP_TESTDATA (default $SHARP_BUILD_DIR/testdata),
# SHARP_PYTHON (default /usr/bin/python3), SHARP_SLURM_SCENARIOS (default 36).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
build=${SHARP_BUILD_DIR:-build}
data=${SHARP_TESTDATA:-$build/testdata}
py=${SHARP_PYTHON:-/usr/bin/python3}
count=${SHARP_SLURM_SCENARIOS:-36}
eval_bin=$root/$build/examples/sharp_eval
[[ $build == /* ]] && eval_bin=$build/examples/sharp_eval

skip() {
  echo "SKIP: slurm stage: $*"
  if [[ ${SHARP_SLURM_REQUIRED:-0} == 1 ]]; then
    echo "FAIL: SHARP_SLURM_REQUIRED=1" >&2
    exit 1
  fi
  exit 0
}

need=(munged slurmctld slurmd sbatch squeue sinfo scontrol)
missing=()
for b in "${need[@]}"; do command -v "$b" >/dev/null 2>&1 || missing+=("$b"); done
if [[ ${#missing[@]} -gt 0 && ${SHARP_SLURM_INSTALL:-0} == 1 && $(id -u) == 0 ]] && command -v apt-get >/dev/null; then
  echo "slurm stage: installing slurm-wlm munge (apt-get)"
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends slurm-wlm munge >/dev/null
  missing=()
  for b in "${need[@]}"; do command -v "$b" >/dev/null 2>&1 || missing+=("$b"); done
fi
[[ ${#missing[@]} -eq 0 ]] || skip "not installed: ${missing[*]} (Debian: apt-get install slurm-wlm munge)"
[[ $(id -u) == 0 ]] || skip "needs root (slurmd runs jobs as their users; this stage runs everything as root)"
[[ -x $eval_bin ]] || { echo "FAIL: $eval_bin missing: build first (cmake --build $build --target sharp_eval)" >&2; exit 1; }

tmp=$(mktemp -d /tmp/sharp_slurm.XXXXXX)
pids=()
cleanup() {
  local rc=$?
  if command -v scancel >/dev/null && [[ -f $tmp/slurm.conf ]]; then
    SLURM_CONF=$tmp/slurm.conf scancel --quiet --user=root 2>/dev/null || true
  fi
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill "${pids[i]}" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  if [[ $rc -ne 0 ]]; then
    for f in "$tmp"/*.log "$tmp"/out/logs/*; do
      [[ -f $f ]] && { echo "--- $f"; tail -n 20 "$f"; }
    done
  fi
  rm -rf "$tmp"
  exit "$rc"
}
trap cleanup EXIT

# ---- munge: a fresh key and socket in the temporary directory
mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool"
chmod 700 "$tmp/munge"
head -c 1024 /dev/urandom >"$tmp/munge/munge.key"
chmod 400 "$tmp/munge/munge.key"
sock=$tmp/munge/munge.socket
munged -F --force --key-file="$tmp/munge/munge.key" --socket="$sock" --pid-file="$tmp/munge/munged.pid" \
  --seed-file="$tmp/munge/munged.seed" --log-file="$tmp/munged.log" >/dev/null 2>&1 &
pids+=($!)
for _ in $(seq 50); do [[ -S $sock ]] && break; sleep 0.1; done
[[ -S $sock ]] || skip "munged did not start ($(tail -n 3 "$tmp/munged.log" 2>/dev/null | tr '\n' ' '))"

# ---- slurm.conf for this host only, on free ports
host=$(hostname -s)
read -r cpus mem < <(slurmd -C | awk '/^NodeName/ {for (i = 1; i <= NF; i++) {split($i, kv, "="); v[kv[1]] = kv[2]} print v["CPUs"], v["RealMemory"]}')
port() { "$py" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
cat >"$tmp/slurm.conf" <<EOF
ClusterName=sharpci
SlurmctldHost=$host
SlurmctldPort=$(port)
SlurmdPort=$(port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$sock
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SlurmdParameters=config_overrides
MinJobAge=300
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$tmp/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" >"$tmp/slurmctld.stdout.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$tmp/slurmd.stdout.log" 2>&1 &
pids+=($!)
up=0
for _ in $(seq 60); do
  if sinfo -h -N -o '%t' 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then up=1; break; fi
  sleep 0.5
done
if [[ $up != 1 ]]; then
  for f in slurmctld slurmd; do echo "--- $f.log"; tail -n 8 "$tmp/$f.log" 2>/dev/null || true; done
  skip "the single-node Slurm did not come up within 30 s (logs above)"
fi
echo "slurm stage: single-node Slurm up ($(sinfo -h -o '%P %D node %c CPUs %t'))"

# ---- inputs: synthetic scenarios on the real map, the fixture weights
map=$tmp/av2.scenario
codegen/av2-import/av2-import tests/data/av2/0a1e6f0a-1817-4a98-b02e-db8c9327d151 "$map" 2>/dev/null
"$py" codegen/sharp-synth-scenarios --map "$map" --count "$count" --seed 21 --timesteps 21:40 --tracks 1:4 \
  --scored 0:2 --crop 30:80 --quiet "$tmp/scenarios"
sa=$data/rt_seed1.bin
if [[ ! -f $sa ]]; then
  sa=$tmp/rt_seed1.bin
  "$py" codegen/sharp-random-checkpoint --seed 1 "$tmp/rt_seed1.ckpt" >/dev/null
  "$py" codegen/sharp-convert "$tmp/rt_seed1.ckpt" "$sa" --quiet >/dev/null
fi
weights=(--weights "$sa")
[[ -f $data/rt_ma_seed4.bin ]] && weights+=(--weights "$data/rt_ma_seed4.bin")

# ---- the reference: one process
t0=$(date +%s)
"$eval_bin" run "${weights[@]}" --out "$tmp/single" --quiet "$tmp/scenarios" >/dev/null
"$eval_bin" merge --out "$tmp/single_merged" "$tmp/single" >/dev/null
t1=$(date +%s)

# ---- the cluster path: 3-shard array job + dependent merge job
ids=$(examples/fleet/slurm/submit.sh --shards 3 --out "$tmp/out" --eval "$eval_bin" \
  --golden "$tmp/single_merged/manifest.txt" -- "${weights[@]}" "$tmp/scenarios")
echo "slurm stage: submitted: $(echo "$ids" | tr '\n' ' ')"
merge_id=$(awk '$1 == "merge" {print $2}' <<<"$ids")
for _ in $(seq 600); do
  [[ -z $(squeue -h -j "$merge_id" -o %i 2>/dev/null) ]] && break
  sleep 1
done
t2=$(date +%s)
state=$(scontrol show job "$merge_id" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -1)
[[ -f $tmp/out/merged/manifest.txt ]] || { echo "FAIL: the merge job wrote no manifest ($state)" >&2; exit 1; }
n_shards=$(ls "$tmp"/out/logs/shard_*.out 2>/dev/null | wc -l)
[[ $n_shards == 3 ]] || { echo "FAIL: expected 3 shard logs, found $n_shards" >&2; exit 1; }
for f in manifest.txt manifest.steps.txt metrics.md metrics.json; do
  if ! cmp -s "$tmp/single_merged/$f" "$tmp/out/merged/$f"; then
    echo "FAIL: $f of the Slurm run differs from the single-process run" >&2
    diff "$tmp/single_merged/$f" "$tmp/out/merged/$f" | head -20 >&2
    exit 1
  fi
done
grep -q "identical bits" "$tmp/out/merged/check.txt" || { echo "FAIL: sharp_eval check in the merge job" >&2; exit 1; }
[[ $state == JobState=COMPLETED ]] || { echo "FAIL: merge job $state" >&2; exit 1; }
echo "slurm stage: PASS: $count scenarios, 3-shard array job + merge job: manifest, steps, metrics identical to" \
  "the single-process run; check: identical bits (single process $((t1 - t0)) s, Slurm $((t2 - t1)) s)"

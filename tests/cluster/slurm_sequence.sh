#!/usr/bin/env bash
# The cluster test (ctest label "cluster"; docs/cluster.md): starts a one-node Slurm cluster
# in a temporary folder (munged, slurmctld and slurmd with a generated slurm.conf, nothing
# installed as a service, everything stopped on exit), runs a 24-frame sequence as 4 array
# tasks on it and the same sequence locally, and checks the two merged sequences are the same
# bit for bit; then a small study as array tasks against the same study in one process.
# Prints the sequence's times. Exit 77 (ctest: skipped) without Slurm and munge.
#
#   bash tests/cluster/slurm_sequence.sh HAIRREF_BINARY
#   (by hand: sudo apt-get install slurm-wlm munge; it needs root or the daemons' users)
# The daemons run in the foreground as this script's children, so that they end with it
# (cleanup cancels the jobs, stops the daemons and waits for them); the waits add up to
# under ctest's 600 s.
set -euo pipefail
HAIRREF="$(realpath "${1:?usage: slurm_sequence.sh HAIRREF_BINARY}")"
ROOT="$(realpath "$(dirname "$0")/../..")"
SCENE="$ROOT/data/scenes/default.toml"
for tool in munged slurmctld slurmd sbatch squeue scontrol; do
  command -v "$tool" > /dev/null || { echo "skipped: '$tool' not found (sudo apt-get install slurm-wlm munge)"; exit 77; }
done

T="$(mktemp -d /tmp/hairref-slurm.XXXXXX)"
export SLURM_CONF="$T/slurm.conf"
PIDS=()
PRE_STEPD=" $(pgrep -x slurmstepd | tr '\n' ' ' || true) "  # job step daemons not this test's
cleanup() {
  trap - EXIT
  set +e  # every step runs, whatever the one before it found
  scancel --full --quiet --user="$(id -un)" 2> /dev/null || true
  for _ in $(seq 40); do
    [ -z "$(squeue -h -o %i 2> /dev/null)" ] && break
    sleep 0.25
  done
  # Steps of jobs killed mid-run outlive slurmd: end those this test started, and their tasks.
  for p in $(pgrep -x slurmstepd); do
    case "$PRE_STEPD" in *" $p "*) ;; *) pkill -9 -P "$p" 2> /dev/null; kill -9 "$p" 2> /dev/null ;; esac
  done
  for pid in "${PIDS[@]}"; do kill "$pid" 2> /dev/null || true; done
  for _ in $(seq 20); do
    alive=0
    for pid in "${PIDS[@]}"; do kill -0 "$pid" 2> /dev/null && alive=1; done
    [ $alive = 0 ] && break
    sleep 0.25
  done
  for pid in "${PIDS[@]}"; do kill -9 "$pid" 2> /dev/null || true; done
  wait 2> /dev/null || true
  if [ "${KEEP:-0}" = 1 ]; then echo "kept $T"; else rm -rf "$T" 2> /dev/null || { sleep 1; rm -rf "$T"; }; fi
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
fail() {
  echo "FAIL: $*" >&2
  for log in "$T"/*.log "$T"/seq/slurm/*.log "$T"/study-slurm/points/*/slurm/*.log; do [ -f "$log" ] && { echo "--- $log" >&2; tail -20 "$log" >&2; }; done
  exit 1
}

# munge: a fresh key and a private socket.
mkdir -p "$T/munge" && chmod 700 "$T/munge"
dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 status=none && chmod 400 "$T/munge/munge.key"
munged --foreground --force --key-file="$T/munge/munge.key" --socket="$T/munge/munge.sock" --pid-file="$T/munged.pid" \
  --log-file="$T/munged.log" --seed-file="$T/munge/munge.seed" &
PIDS+=($!)
for _ in $(seq 40); do [ -S "$T/munge/munge.sock" ] && break; sleep 0.25; done
[ -S "$T/munge/munge.sock" ] || fail "munged did not start"

# Ports unlikely to be taken; this host as the only node, its CPUs and memory as Slurm sees them.
port=$((20000 + RANDOM % 20000))
host="$(hostname -s)"
cpus="$(nproc)"
mem_mb=$(($(awk '/MemTotal/ { print $2 }' /proc/meminfo) / 1024 * 9 / 10))
mkdir -p "$T/state" "$T/spool"
cat > "$SLURM_CONF" <<EOF
ClusterName=hairref-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=$(id -un)
SlurmdUser=$(id -un)
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge/munge.sock
SlurmctldPort=$port
SlurmdPort=$((port + 1))
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/pgid
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
SlurmdTimeout=60
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -i &
PIDS+=($!)
sleep 1
slurmd -D &
PIDS+=($!)
for _ in $(seq 60); do
  state="$(sinfo -h -N -o %T 2> /dev/null | head -1)"
  [ "$state" = idle ] && break
  sleep 1
done
[ "$state" = idle ] || fail "the node did not come up (sinfo says '$state')"
echo "slurm: one node ($host, $cpus CPUs, ${mem_mb} MB) up"

# Small frames keep the test short; HAIRREF_CLUSTER_FULL=1 runs the scene's own (docs/cluster.md's timings).
SMALL=(--set render.width=160 --set render.height=120 --set interpolate.strands_per_guide=8)
[ "${HAIRREF_CLUSTER_FULL:-0}" = 1 ] && SMALL=()
start=$(date +%s%N)
"$HAIRREF" sequence "$SCENE" --frames 0:24 --chunk-frames 6 --jobs 1 --threads 1 --quiet --out "$T/local" ${SMALL[@]+"${SMALL[@]}"} > /dev/null
local_ms=$((($(date +%s%N) - start) / 1000000))

start=$(date +%s%N)
"$HAIRREF" sequence "$SCENE" --frames 0:24 --chunk-frames 6 --threads 1 --executor slurm --time 00:10:00 --mem 1G \
  --cpus-per-task 1 --quiet --out "$T/seq" ${SMALL[@]+"${SMALL[@]}"} || fail "submission failed"
for _ in $(seq 360); do
  [ -z "$(squeue -h -o %i)" ] && break
  sleep 0.5
done
slurm_ms=$((($(date +%s%N) - start) / 1000000))
[ -z "$(squeue -h -o %i)" ] || fail "jobs still queued after 3 minutes: $(squeue)"
[ -f "$T/seq/sequence_manifest.json" ] || fail "no merged sequence (a task failed; its log is below)"
tasks=$(ls "$T"/seq/slurm/task-*.log | wc -l)
[ "$tasks" = 4 ] || fail "expected 4 array tasks, found $tasks logs"

# The same frames bit for bit: every buffer and image file, and the sequences' fingerprints.
n=0
for f in "$T"/local/default/frame_*/*.npy "$T"/local/default/frame_*/*.png "$T"/local/default/frame_*/*.exr; do
  cmp -s "$f" "$T/seq/${f#"$T"/local/}" || fail "${f#"$T"/local/} differs between the local and the Slurm sequence"
  n=$((n + 1))
done
sha() { /usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["sequence_sha256"])' "$1"; }
[ "$(sha "$T/local/sequence_manifest.json")" = "$(sha "$T/seq/sequence_manifest.json")" ] || fail "sequence fingerprints differ"
echo "PASS: 24 frames, $n files identical; local (4 chunks, 1 at a time) $local_ms ms, Slurm (4 array tasks) $slurm_ms ms"

# A small study (the density-grid study at three resolutions): its reference and points as
# Slurm array tasks, merged, against the same study in one process.
sed -e "s|^scene = .*|scene = \"$SCENE\"|" -e 's|^values = .*|values = [8, 16, 32]|' -e 's|interhair.grid=256|interhair.grid=64|' \
  "$ROOT/data/studies/density-grid.toml" > "$T/density-grid.toml"
"$HAIRREF" converge "$T/density-grid.toml" --out "$T/study-local" > /dev/null 2>&1 || fail "the in-process study failed"
"$HAIRREF" converge "$T/density-grid.toml" --executor slurm --time 00:10:00 --mem 1G --cpus-per-task 1 --out "$T/study-slurm" \
  > /dev/null || fail "study submission failed"
for _ in $(seq 360); do
  [ -z "$(squeue -h -o %i)" ] && break
  sleep 0.5
done
[ -f "$T/study-slurm/density-grid.json" ] || fail "no merged study (a point failed; its log is below)"
/usr/bin/python3 - "$T/study-local/density-grid.json" "$T/study-slurm/density-grid.json" <<'PY' || fail "the Slurm study's errors differ from the in-process one's"
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:])
keys = ("rms_error", "max_error", "to_next_level", "estimated_error")
pa = [[p.get(k) for k in keys] for p in a["points"]]
pb = [[p.get(k) for k in keys] for p in b["points"]]
sys.exit(0 if pa == pb and a["fit"] == b["fit"] and len(pa) == 3 else 1)
PY
echo "PASS: the density-grid study as 4 array tasks (reference and 3 points) equals the in-process study"

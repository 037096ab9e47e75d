#!/usr/bin/env bash
# dsm farm on a real Slurm: starts munged, slurmctld and slurmd on this machine (one node, its
# cores, ports on the loopback interface, configuration, state and logs in WORK), bakes the
# built-in example with an animated card over 3 frames in 4 regions, and checks every stitched
# map against a one-process bake, byte for byte. Frame 3's data is broken while the jobs are
# held, so its tasks fail and its stitch job fails with a readable log; the same farm command,
# run again once the data is mended, bakes and stitches only frame 3.
#
#   slurm_farm_test.sh DSM WORK
#
# Needs root (the daemons run as root) and Debian's slurm-wlm and munge; exits 77 (skipped)
# without them. The daemons this test started are stopped by their process ids on any exit.
set -euo pipefail

DSM=$1
WORK=$2

skip() {
  echo "skipped: $*"
  exit 77
}
[ "$(id -u)" -eq 0 ] || skip "needs root to run the Slurm daemons (CI runs as root)"
for tool in munged slurmctld slurmd sbatch squeue scontrol; do
  command -v "$tool" > /dev/null || skip "$tool is not installed (scripts/install-deps.sh installs slurm-wlm and munge)"
done

rm -rf "$WORK"
mkdir -p "$WORK"/{state,spool,data,out,ref}
WORK=$(cd "$WORK" && pwd)
# munged's socket path must stay short (108 bytes); the rest lives in WORK.
SOCKET_DIR=$(mktemp -d /tmp/dsm-munge.XXXXXX)
PIDS=()
cleanup() {
  local code=$?
  for pid in "${PIDS[@]}"; do
    kill "$pid" 2> /dev/null || true
  done
  for pid in "${PIDS[@]}"; do
    for _ in $(seq 50); do
      kill -0 "$pid" 2> /dev/null || break
      sleep 0.1
    done
    kill -9 "$pid" 2> /dev/null || true
  done
  rm -rf "$SOCKET_DIR"
  if [ "$code" -ne 0 ] && [ "$code" -ne 77 ]; then
    echo "--- failed; daemon logs:"
    tail -n 20 "$WORK"/slurmctld.log "$WORK"/slurmd.log "$WORK"/munged.log 2> /dev/null || true
  fi
  exit "$code"
}
trap cleanup EXIT

# Two free loopback ports above 16000, from this process's id.
port_free() { ! (exec 3<> "/dev/tcp/127.0.0.1/$1") 2> /dev/null; }
BASE=$((16000 + ($$ % 2000) * 2))
while ! port_free "$BASE" || ! port_free $((BASE + 1)); do
  BASE=$((BASE + 2))
done

HOST=$(hostname -s)
CPUS=$(nproc)
dd if=/dev/urandom of="$WORK/munge.key" bs=1024 count=1 status=none
chmod 600 "$WORK/munge.key"
cat > "$WORK/slurm.conf" << EOF
ClusterName=dsmtest
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$BASE
SlurmdPort=$((BASE + 1))
AuthType=auth/munge
AuthInfo=socket=$SOCKET_DIR/munge.socket
CredType=cred/munge
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmUser=root
SlurmdUser=root
ReturnToService=2
MpiDefault=none
SchedulerType=sched/backfill
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS State=UNKNOWN
PartitionName=dsm Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$WORK/slurm.conf

started=$(date +%s.%N)
munged --force --socket="$SOCKET_DIR/munge.socket" --key-file="$WORK/munge.key" --pid-file="$WORK/munged.pid" \
  --log-file="$WORK/munged.log" --seed-file="$WORK/munge.seed"
PIDS+=("$(cat "$WORK/munged.pid")")
slurmctld -D -f "$SLURM_CONF" > "$WORK/slurmctld.out" 2>&1 &
PIDS+=("$!")
slurmd -D -f "$SLURM_CONF" > "$WORK/slurmd.out" 2>&1 &
PIDS+=("$!")
for _ in $(seq 300); do
  if sinfo -h -o %T 2> /dev/null | grep -q idle; then
    break
  fi
  sleep 0.1
done
sinfo -h -o %T | grep -q idle || { echo "the Slurm node did not come up"; exit 1; }
echo "Slurm up in $(echo "$(date +%s.%N) - $started" | bc) s (ports $BASE, $((BASE + 1)))"

# The example, with a card whose height changes frame by frame: every frame's map differs.
"$DSM" example -o "$WORK/data" > /dev/null
card() { # card FILE HEIGHT
  printf 'ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n' > "$1"
  printf 'element face 2\nproperty list uchar int vertex_indices\nend_header\n' >> "$1"
  printf -- '-0.6 %s -0.6\n0.6 %s -0.6\n0.6 %s 0.6\n-0.6 %s 0.6\n3 0 1 2\n3 0 2 3\n' "$2" "$2" "$2" "$2" >> "$1"
}
for f in 1 2 3; do
  card "$WORK/data/card.000$f.ply" "$(echo "3.2 + 0.3 * $f" | bc)"
done
/usr/bin/python3 - "$WORK/data/scene.json" << 'EOF'
import json, sys
path = sys.argv[1]
scene = json.load(open(path))
scene["map"].update({"resolution": [96, 96], "samples": 2})
scene["objects"].append({"type": "mesh", "file": "card.$F4.ply", "opacity": 0.5})
json.dump(scene, open(path, "w"), indent=2)
EOF
SCENE=$WORK/data/scene.json
OUT="$WORK/out/map.\$F4.dtex"

wait_for_queue() {
  for _ in $(seq 1200); do
    [ -z "$(squeue -h)" ] && return 0
    sleep 0.25
  done
  echo "jobs still queued after 300 s:"
  squeue
  exit 1
}

# 1. Held while frame 3's card is broken, then released: frames 1 and 2 stitch, frame 3 fails.
submitted=$(date +%s.%N)
"$DSM" farm "$SCENE" -o "$OUT" --frames 1-3 --regions 4 --threads 1 --slurm --sbatch-args "--hold" | tee "$WORK/farm1.out"
grep -q "^bake job [0-9]*: 12 tasks" "$WORK/farm1.out"
[ "$(grep -c '^stitch job' "$WORK/farm1.out")" -eq 3 ]
cp "$WORK/data/card.0003.ply" "$WORK/card.0003.ply.good"
echo "not a ply file" > "$WORK/data/card.0003.ply"
for job in $(squeue -h -o %F | sort -u); do
  scontrol release "$job"
done
wait_for_queue
echo "3 frames x 4 regions (frame 3 failing) done $(echo "$(date +%s.%N) - $submitted" | bc) s after submission"
[ -f "$WORK/out/map.0001.dtex" ] && [ -f "$WORK/out/map.0002.dtex" ]
[ ! -e "$WORK/out/map.0003.dtex" ]
ls "$WORK"/out/map.0001.part* 2> /dev/null && { echo "frame 1's parts were not removed"; exit 1; }
log=$(cat "$WORK"/out/map.farm/stitch-3-*.log)
echo "$log"
grep -q "frame 3 cannot be stitched: these parts were not baked" <<< "$log"
grep -q "run the same command again" <<< "$log"
grep -q "is not a PLY file\|card.0003.ply" "$WORK"/out/map.farm/bake-*_8.log

# 2. Mended and submitted again with the same command: only frame 3's 4 tasks and its stitch.
cp "$WORK/card.0003.ply.good" "$WORK/data/card.0003.ply"
resubmitted=$(date +%s.%N)
"$DSM" farm "$SCENE" -o "$OUT" --frames 1-3 --regions 4 --threads 1 --slurm 2>&1 | tee "$WORK/farm2.out"
grep -q "already done: 2 of 3 frames' maps" "$WORK/farm2.out"
grep -q "^bake job [0-9]*: 4 tasks" "$WORK/farm2.out"
[ "$(grep -c '^stitch job' "$WORK/farm2.out")" -eq 1 ]
wait_for_queue
echo "frame 3 again, 4 regions, done $(echo "$(date +%s.%N) - $resubmitted" | bc) s after submission"

# 3. Every stitched map is byte for byte the map of one process.
"$DSM" bake "$SCENE" --frames 1-3 -o "$WORK/ref/map.\$F4.dtex" -q
for f in 1 2 3; do
  cmp "$WORK/out/map.000$f.dtex" "$WORK/ref/map.000$f.dtex"
done
if cmp -s "$WORK/out/map.0001.dtex" "$WORK/out/map.0002.dtex"; then
  echo "frames 1 and 2 should differ"
  exit 1
fi
echo "all 3 stitched maps are byte-identical to one-process bakes"

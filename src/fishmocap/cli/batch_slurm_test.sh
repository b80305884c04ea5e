#!/usr/bin/env bash
# `fishmocap batch --slurm` on a real one-node Slurm cluster that this script
# starts in WORK: munged, slurmctld and slurmd on 127.0.0.1, each with its own
# configuration, key, socket, state folders and ports, stopped on exit. It
# installs nothing; without the daemons (slurm-wlm, munge), or where they
# cannot start, it exits 77, which CTest reports as skipped.
#
# A three-recording manifest is run through --slurm (an array job and the
# collect job after it) and, as the reference, through a local batch; the
# array tasks must complete, the collected table must say done for every
# row, and each params.csv must equal the local run's up to float noise. A
# fourth Slurm row whose scene is missing must fail alone: its task FAILED,
# the table's reason track's error, the collect job (exit 1) FAILED.
#
#   batch_slurm_test.sh FISHMOCAP WORK
set -euo pipefail
fishmocap="$1"
work="$2"

skip() {
  echo "SKIPPED: $*"
  exit 77
}
fail() {
  echo "FAILED: $*" >&2
  exit 1
}

for program in munged slurmctld slurmd sbatch scontrol; do
  command -v "$program" > /dev/null || skip "'$program' is not installed (apt-get install slurm-wlm munge)"
done

rm -rf "$work"
mkdir -p "$work"/{munge,slurm/state,slurm/spool,slurm/log,data}
chmod 700 "$work/munge"
work="$(cd "$work" && pwd)"

pids=()
stop_daemons() {
  for pid in "${pids[@]}"; do kill "$pid" 2> /dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2> /dev/null || true; done
}
trap stop_daemons EXIT

# Dumps the daemons' logs and skips: the cluster could not come up here.
cannot_start() {
  for log in "$work"/munge/munged.log "$work"/slurm/log/*.log; do
    [ -f "$log" ] && { echo "--- $log"; tail -n 20 "$log"; }
  done
  skip "$*"
}

# munged with its own key and socket.
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munge_socket="$work/munge/munge.socket"
munged --foreground --force --socket="$munge_socket" --key-file="$work/munge/munge.key" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" --seed-file="$work/munge/munged.seed" \
  > "$work/munge/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$munge_socket" ] && break; sleep 0.1; done
[ -S "$munge_socket" ] || cannot_start "munged did not start"

# Ports from the process id, so that runs side by side do not meet.
port=$((20000 + ($$ % 20000)))
user="$(id -un)"
cpus="$(nproc)"
export SLURM_CONF="$work/slurm/slurm.conf"
cat > "$SLURM_CONF" << EOF
ClusterName=fishmocaptest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$munge_socket
StateSaveLocation=$work/slurm/state
SlurmdSpoolDir=$work/slurm/spool
SlurmctldPidFile=$work/slurm/slurmctld.pid
SlurmdPidFile=$work/slurm/slurmd.pid
SlurmctldLogFile=$work/slurm/log/slurmctld.log
SlurmdLogFile=$work/slurm/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
MinJobAge=3600
NodeName=localhost NodeAddr=127.0.0.1 NodeHostname=localhost CPUs=$cpus RealMemory=1000 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -D -i -f "$SLURM_CONF" > "$work/slurm/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" > "$work/slurm/log/slurmd.out" 2>&1 &
pids+=($!)
up=0
for _ in $(seq 60); do
  if scontrol show node localhost 2> /dev/null | grep -Eq "State=(IDLE|MIXED|ALLOCATED)"; then
    up=1
    break
  fi
  for pid in "${pids[@]}"; do kill -0 "$pid" 2> /dev/null || cannot_start "a daemon exited while starting"; done
  sleep 0.5
done
[ "$up" = 1 ] || cannot_start "the node did not come up in 30 s ($(scontrol show node localhost 2>&1 | grep -o 'State=[^ ]*'))"
echo "cluster up: slurmctld on 127.0.0.1:$port, slurmd on :$((port + 1)), munged on $munge_socket"

# Three recordings, one manifest each for the Slurm and the local run.
export FISHMOCAP_CACHE_DIR="$work/cache"
for seed in 1 2 3; do
  "$fishmocap" -q synth --preset paper-dataset-1 --frames 20 --seed "$seed" --no-images -o "$work/data/rec$seed"
done
for run in slurm local; do
  {
    echo "scene,model,inputs,options,output"
    for seed in 1 2 3; do
      echo "data/rec$seed/scene.json,data/rec$seed/model.glb,front=masks:data/rec$seed/masks/front;top=masks:data/rec$seed/masks/top,--threads 1,$run/rec$seed"
    done
  } > "$work/$run.csv"
done
# The Slurm run's fourth row fails (its scene is missing): its task fails, the others go on.
echo "data/missing/scene.json,data/rec1/model.glb,top=masks:data/rec1/masks/top,,slurm/missing" >> "$work/slurm.csv"

"$fishmocap" batch "$work/local.csv" --workers 2 > "$work/local.out" 2>&1 || { cat "$work/local.out"; fail "local batch"; }

"$fishmocap" batch "$work/slurm.csv" --slurm --slurm-cpus 1 --slurm-mem 200M --slurm-time 00:10:00 \
  > "$work/submit.out" 2>&1 || { cat "$work/submit.out"; fail "batch --slurm"; }
cat "$work/submit.out"
array_job="$(sed -n 's/^array job \([0-9]*\):.*/\1/p' "$work/submit.out")"
collect_job="$(sed -n 's/^collect job \([0-9]*\):.*/\1/p' "$work/submit.out")"
[ -n "$array_job" ] && [ -n "$collect_job" ] || fail "no job ids printed"

# Wait for the collect job, which runs after every array task.
# The states of a job's tasks with their counts: "COMPLETED=2,RUNNING=1".
job_state() {
  scontrol -o show job "$1" 2> /dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2 | sort | uniq -c |
    awk '{ printf "%s%s=%s", separator, $2, $1; separator = "," }'
}
for _ in $(seq 600); do
  state="$(job_state "$collect_job")"
  case "$state" in *PENDING* | *RUNNING* | *CONFIGURING* | *COMPLETING* | "") sleep 1 ;; *) break ;; esac
done
echo "array job $array_job tasks: $(scontrol -o show job "$array_job" | sed -n 's/.*ArrayTaskId=\([0-9]*\).*JobState=\([A-Z_]*\).*/task \1 \2/p' | tr '\n' ',')"
echo "collect job $collect_job: $(job_state "$collect_job")"
[ "$(job_state "$array_job")" = "COMPLETED=3,FAILED=1" ] || fail "array tasks: $(job_state "$array_job")"
# The collect job ran after them and, as a row failed, exited 1.
[ "$(job_state "$collect_job")" = "FAILED=1" ] || fail "collect job: $(job_state "$collect_job")"
grep -q "^3,slurm/missing,failed,[0-9.]*,track exited with code 1: .*data/missing/scene.json" "$work/slurm.status.csv" ||
  fail "row 3 is not failed with track's error"

echo "--- collected table ($work/slurm.status.csv)"
cat "$work/slurm.status.csv"
for seed in 1 2 3; do
  grep -q "^$((seed - 1)),slurm/rec$seed,done," "$work/slurm.status.csv" || fail "row $((seed - 1)) is not done"
  grep -q "^$((seed - 1)),local/rec$seed,done," "$work/local.status.csv" || fail "local row $((seed - 1)) is not done"
  ls "$work"/slurm.slurm/"${array_job}"_$((seed - 1)).log > /dev/null || fail "no log of task $((seed - 1))"
  # Same columns; numbers equal to 1e-9 relative (or absolute below 1), words equal.
  awk -F, -v file="rec$seed" '
    NR == FNR { line[FNR] = $0; rows = FNR; next }
    {
      if (!(FNR in line)) { print file ": extra line " FNR; bad = 1; next }
      n = split(line[FNR], a, ",")
      if (n != NF) { print file ": line " FNR " has " NF " fields, not " n; bad = 1; next }
      for (i = 1; i <= NF; ++i) {
        if ($i == a[i]) continue
        if ($i ~ /^-?[0-9.eE+-]+$/ && a[i] ~ /^-?[0-9.eE+-]+$/) {
          d = $i - a[i]; if (d < 0) d = -d
          s = a[i] < 0 ? -a[i] : a[i]; if (s < 1) s = 1
          if (d <= 1e-9 * s) continue
        }
        print file ": line " FNR " field " i ": " a[i] " vs " $i; bad = 1
      }
    }
    END { if (FNR != rows) { print file ": " FNR " lines, not " rows; bad = 1 } exit bad }
  ' "$work/local/rec$seed/params.csv" "$work/slurm/rec$seed/params.csv" || fail "params.csv of rec$seed differs"
done
echo "PASSED: 3 rows through Slurm equal the local run, the fourth failed alone"

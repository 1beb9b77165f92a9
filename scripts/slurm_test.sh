#!/usr/bin/env bash
# Issue 17: a real single-node Slurm cluster on this machine, started and
# stopped by this script. It writes a slurm.conf for the local host
# (cgroup-free: proctrack/linuxproc, task/none, select/cons_tres), creates a
# munge key, starts munged, slurmctld and slurmd in a temporary folder,
# submits a small sharded config through `alfd slurm` with 2 array tasks,
# waits for the array and the merge job, and checks that the merged run
# folder is byte for byte the folder of a single-process run (`diff -r`,
# nothing excluded). Then it does the same with 1 worker and prints the wall
# times and each worker's own accounting (units, compute, waiting, claims,
# merge), the measurement of docs/performance.md. Then preemption: the
# running array is cancelled (SIGTERM to each task) after its first finished
# units, and a resubmission with --resume finishes the run, identical again.
# Last (built-in config only), a two-member suite: a job array and a merge
# job per member and a suite job after them, identical to a single process.
#
# It installs nothing: without Debian's slurm-wlm and munge (`.ci/run`
# installs them) it says what is missing and exits 0. Usage:
#   scripts/slurm_test.sh [CONFIG.toml [--set KEY=VALUE ...]]
# (default: a small built-in config). ALFD=path/to/alfd picks the binary
# (default: target/release/alfd, built if missing). SLURM_TEST_TIMEOUT
# bounds each wait in seconds (default 600).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

missing=()
for tool in munged slurmctld slurmd sbatch squeue sinfo scontrol; do
    command -v "$tool" >/dev/null 2>&1 || missing+=("$tool")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "slurm_test: skipped: not installed: ${missing[*]} (apt-get install slurm-wlm munge)"
    exit 0
fi

ALFD=${ALFD:-$repo/target/release/alfd}
if [ ! -x "$ALFD" ]; then
    cargo build --release --locked
fi
ALFD=$(realpath "$ALFD")
timeout_s=${SLURM_TEST_TIMEOUT:-600}

work=$(mktemp -d /tmp/alfd-slurm-test.XXXXXX)
pids=()
cleanup() {
    local status=$?
    # stop only the daemons this script started, newest first
    for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
        kill "${pids[$i]}" 2>/dev/null || true
    done
    for pid in "${pids[@]}"; do
        wait "$pid" 2>/dev/null || true
    done
    if [ "$status" != 0 ]; then
        echo "slurm_test: FAILED (status $status); daemon logs:"
        tail -n 20 "$work"/*.log 2>/dev/null || true
        for f in "$work"/runs/*.slurm/*.out; do
            [ -f "$f" ] && { echo "== $f"; cat "$f"; }
        done
    fi
    rm -rf "$work"
    exit "$status"
}
trap cleanup EXIT INT TERM

user=$(id -un)
host=$(hostname -s)
cpus=$(nproc)
mkdir -p "$work"/{munge,state,spool,runs}
chmod 711 "$work/munge"

# munge: a fresh key, its own socket (no system munged is touched)
mungekey --create --keyfile="$work/munge/munge.key" 2>/dev/null \
    || dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged --foreground --force --key-file="$work/munge/munge.key" --socket="$work/munge/munge.socket" \
    --pid-file="$work/munge/munged.pid" --seed-file="$work/munge/munge.seed" \
    --log-file="$work/munged.log" 2>>"$work/munged.log" &
pids+=($!)

# ports above the defaults, so that a system Slurm is not disturbed
cat > "$work/slurm.conf" <<EOF
ClusterName=alfdtest
SlurmctldHost=$host
SlurmUser=$user
SlurmdUser=$user
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
KillWait=10
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$work/slurm.conf"

# wait until munged answers
for _ in $(seq 50); do [ -S "$work/munge/munge.socket" ] && break; sleep 0.1; done
slurmctld -D -i -f "$SLURM_CONF" >>"$work/slurmctld.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$host" >>"$work/slurmd.log" 2>&1 &
pids+=($!)

deadline=$((SECONDS + 60))
until sinfo -h -o %T 2>/dev/null | grep -qx idle; do
    if [ $SECONDS -ge $deadline ]; then
        echo "slurm_test: the node did not become idle within 60 s: $(sinfo -h -o '%T %E' 2>&1)"
        exit 1
    fi
    sleep 1
done
echo "slurm_test: single-node Slurm up on $host ($cpus CPUs)"

config="$work/sharded.toml"
set_args=()
custom=0
if [ $# -gt 0 ]; then
    custom=1
    config=$(realpath "$1")
    shift
    set_args=("$@")
else
    # the tests' tiny subsets config (tests/util.rs), with this script's name and seed
    { printf 'name = "slurm_test"\nseed = 17\nrepetitions = 2\nthreads = 1\n'
      cat "$repo/tests/data/tiny_subsets_body.toml"; } > "$config"
fi

cd "$work"
t0=$SECONDS
"$ALFD" run "$config" "${set_args[@]}" --out runs/single -q
echo "slurm_test: single process: $((SECONDS - t0)) s"

# submits through `alfd slurm` with N workers and waits for both jobs; prints the wall time
sharded() {
    local n=$1 out=runs/workers$1 start ids array merge
    start=$(date +%s.%N)
    ids=$("$ALFD" slurm "$config" "${set_args[@]}" --out "$out" --workers "$n" --time 00:30:00 --merge-time 00:10:00)
    array=$(echo "$ids" | sed -n 1p)
    merge=$(echo "$ids" | sed -n 2p)
    local deadline=$((SECONDS + timeout_s))
    while [ -n "$(squeue -h -j "$array,$merge" 2>/dev/null)" ]; do
        if [ $SECONDS -ge $deadline ]; then
            echo "slurm_test: jobs $array/$merge still queued or running after $timeout_s s"
            squeue
            exit 1
        fi
        sleep 0.5
    done
    local end
    end=$(date +%s.%N)
    if [ ! -f "$out/manifest.json" ]; then
        echo "slurm_test: $n workers: no merged run folder"
        exit 1
    fi
    diff -r runs/single "$out"
    echo "slurm_test: $n worker(s) through Slurm: merged folder identical to the single-process run;" \
        "wall time $(awk "BEGIN { printf \"%.1f\", $end - $start }") s (submission to the end of the merge job)"
    grep -h "alfd worker" "$out.slurm"/*.out | sed 's/^/  /'
}

# waits until none of the given jobs is queued or running
wait_jobs() {
    local deadline=$((SECONDS + timeout_s))
    while [ -n "$(squeue -h -j "$1" 2>/dev/null)" ]; do
        if [ $SECONDS -ge $deadline ]; then
            echo "slurm_test: jobs $1 still queued or running after $timeout_s s"
            squeue
            exit 1
        fi
        sleep 0.5
    done
}

# Preemption: Slurm cancels the running array (SIGTERM to each task, as on a
# time limit or preemption) after some units have finished; the merge job
# that follows must leave the unfinished run alone, and submitting again
# with --resume must finish it, redoing only the abandoned units, with the
# merged folder identical to a single-process run. Bigger than the default
# config so that units are still running when the signal comes.
preempted() {
    local big=("${set_args[@]}" --set world.size=256 --set learner.iterations=30 --set design.subsets=3)
    local out=runs/preempted ids array merge total done_units
    t0=$SECONDS
    "$ALFD" run "$config" "${big[@]}" --out runs/single_big -q
    echo "slurm_test: preemption config, single process: $((SECONDS - t0)) s"
    ids=$("$ALFD" slurm "$config" "${big[@]}" --out "$out" --workers 2 --time 00:30:00 --merge-time 00:10:00)
    array=$(echo "$ids" | sed -n 1p)
    merge=$(echo "$ids" | sed -n 2p)
    # wait for the first finished unit (the arms phase has 6)
    local deadline=$((SECONDS + timeout_s))
    until "$ALFD" status "$out" 2>/dev/null | awk '$1 == "arms" && $2 >= 1 { ok = 1 } END { exit !ok }'; do
        if [ $SECONDS -ge $deadline ] || [ -z "$(squeue -h -j "$array" 2>/dev/null)" ]; then
            echo "slurm_test: the array ended or timed out before a unit finished"
            exit 1
        fi
        sleep 0.2
    done
    "$ALFD" status "$out" | sed 's/^/  before the signal: /'
    scancel "$array"
    wait_jobs "$array,$merge"
    if [ -f "$out/manifest.json" ]; then
        echo "slurm_test: the run finished before the cancel; nothing was preempted (make the config bigger)"
        exit 1
    fi
    if ! grep -q "stopped (SIGTERM or SIGINT)" "$out.slurm"/worker-*.out; then
        echo "slurm_test: no worker reported stopping on SIGTERM:"
        cat "$out.slurm"/worker-*.out
        exit 1
    fi
    "$ALFD" status "$out" | sed 's/^/  after the cancel: /'
    done_units=$("$ALFD" status "$out" | awk '$1 == "arms" || $1 == "subsets" { s += $2 } END { print s + 0 }')
    mkdir -p "$work/first"
    mv "$out.slurm"/*.out "$work/first/"
    sed 's/^/  merge job after the cancel: /' "$work/first"/merge-*.out
    ids=$("$ALFD" slurm "$config" "${big[@]}" --out "$out" --workers 2 --time 00:30:00 --merge-time 00:10:00 --resume)
    wait_jobs "$(echo "$ids" | paste -sd,)"
    if [ ! -f "$out/manifest.json" ]; then
        echo "slurm_test: resubmitted array: no merged run folder"
        cat "$out.slurm"/*.out
        exit 1
    fi
    diff -r runs/single_big "$out"
    total=$(grep -ho "computed [0-9]* units" "$out.slurm"/worker-*.out | awk '{ s += $2 } END { print s + 0 }')
    echo "slurm_test: preempted after ${done_units:-?} unit(s) finished (SIGTERM via scancel); the resubmitted" \
        "array computed $total more and its merged folder is identical to the single-process run"
    grep -h "alfd worker" "$out.slurm"/*.out | sed 's/^/  /'
}

# A suite through Slurm: the built-in config as a two-member suite; each
# member is its own job array and merge job (submitted at once), and a
# suite job after both merges writes the suite's files: the folder must be
# the single-process suite run's.
suite() {
    local cfg="$work/suite.toml" out=runs/suite_slurm ids last
    { sed 's/^name = "slurm_test"/name = "slurm_suite"/' "$config"
      printf '\n[[suite]]\nname = "first"\n\n[[suite]]\nname = "second"\nseed = 18\n'; } > "$cfg"
    "$ALFD" run "$cfg" --out runs/suite_single -q
    ids=$("$ALFD" slurm "$cfg" --out "$out" --workers 2 --time 00:30:00 --merge-time 00:10:00)
    last=$(echo "$ids" | tail -1 | awk '{ print $2 }')
    wait_jobs "$(echo "$ids" | awk '{ for (i = 2; i <= NF; i++) printf "%s,", $i }' | sed 's/,$//')"
    if [ ! -f "$out/suite.json" ]; then
        echo "slurm_test: suite: no suite folder after job $last"
        cat "$out.slurm"/*.out "$out.slurm"/*/*.out 2>/dev/null
        exit 1
    fi
    diff -r runs/suite_single "$out"
    echo "slurm_test: a two-member suite through Slurm (2 job arrays, 2 merge jobs, the suite job $last):" \
        "identical to the single-process suite run"
}

# only a custom config's own scenarios when one is given
sharded 2
sharded 1
preempted
if [ $custom -eq 0 ]; then
    suite
fi
echo "slurm_test: ok"

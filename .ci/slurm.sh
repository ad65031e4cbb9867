#!/usr/bin/env bash
# `nox -s slurm [-- --spec FILE --seeds LIST --keep]`: the runner's SLURM launcher on a real cluster.
#   0. a cluster: the one `sinfo` answers for (a user's own: nothing is started or stopped), or,
#      as root with apt-get, a one-node cluster of Debian's slurm-wlm and munge packages,
#      stopped on exit, with the packages this script installed purged (their munge key and users
#      go with them): the machine is left as it was. Then tests/test_slurm.py, whose cluster test
#      needs one;
#   1. a ci-profile spec through `--launcher slurm` (one job array per stage), then through
#      `--launcher local`, each training from scratch in its own cache: the metrics must be identical;
#   2. the same spec into a fresh cache, its training job sent SIGUSR2 (what submitit has SLURM send
#      before a time limit; submitit requeues the job) and, once the requeued job has checkpointed,
#      scancel'ed: the unit is recorded interrupted; a rerun resumes from the checkpoint, not from
#      step 0, and gives the uninterrupted run's metrics.
# Runs in the project's Python env (nox puts it on PATH). Work files: .cache/slurm-ci.*, removed
# on exit unless --keep.
set -euo pipefail
cd "$(dirname "$0")/.."

SPEC=ablations/deployment.yaml
SEEDS=0
KEEP=
usage() { echo "usage: bash .ci/slurm.sh [--spec FILE] [--seeds 0[,1..]] [--keep]"; }
while (($#)); do
    case $1 in
        --spec) SPEC=$2; shift 2 ;;
        --seeds) SEEDS=$2; shift 2 ;;
        --keep) KEEP=1; shift ;;
        -h | --help) usage; exit 0 ;;
        *) usage >&2; exit 2 ;;
    esac
done

CPUS=$(env -u OMP_NUM_THREADS -u OMP_THREAD_LIMIT nproc)  # nproc obeys those
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE PYTHONUNBUFFERED=1
# a ci job uses one thread and under 4 GB; a user's own settings win
export MILE_BENCH_SLURM_CPUS=${MILE_BENCH_SLURM_CPUS:-1} MILE_BENCH_SLURM_MEM_GB=${MILE_BENCH_SLURM_MEM_GB:-4} \
    MILE_BENCH_SLURM_TIMEOUT_MIN=${MILE_BENCH_SLURM_TIMEOUT_MIN:-30}
mkdir -p .cache
WORK=$(mktemp -d "$PWD/.cache/slurm-ci.XXXXXX")  # on the repo's file system: compute nodes must see it
CLUSTER=        # the cluster's folder when this script started one
CREATED_KEY=    # set when this script created the munge key
PACKAGES_BEFORE=  # the installed packages, when this script ran apt-get install
USER_NAME=$(id -un)

log() { printf '\n== [%4ds] %s\n' "$SECONDS" "$*"; }
die() { printf 'slurm.sh: FAILED: %s\n' "$*" >&2; exit 1; }
wait_for() {  # SECONDS WHAT COMMAND...: poll COMMAND every second until it succeeds
    local end=$((SECONDS + $1)) what=$2
    shift 2
    until "$@"; do
        ((SECONDS < end)) || die "no $what after waiting"
        sleep 1
    done
}

stop_pid() {  # PIDFILE NAME: stop a daemon this script started (checking the pid is still it)
    local pid
    pid=$(cat "$1" 2>/dev/null) || return 0
    [[ $(cat "/proc/$pid/comm" 2>/dev/null) == "$2" ]] || return 0
    kill "$pid"
    for _ in $(seq 20); do [[ -d /proc/$pid ]] || return 0; sleep 0.5; done
    kill -KILL "$pid" 2>/dev/null || true
}

cleanup() {
    local rc=$?
    set +e
    # this run's jobs that are still queued (after a failure midway): the ids sbatch gave submitit
    local ids
    ids=$(find "$WORK" -name '*_submission.sh' -printf '%f\n' 2>/dev/null | sed 's/_submission\.sh$//' | sort -u)
    if [[ -n $ids ]]; then
        # shellcheck disable=SC2086
        scancel $ids 2>/dev/null
        for _ in $(seq 30); do
            # shellcheck disable=SC2086
            [[ -z $(squeue -h -u "$USER_NAME" -j "$(echo $ids | tr ' ' ,)" -t pending,running,completing,configuring 2>/dev/null) ]] && break
            sleep 1
        done
    fi
    if [[ -n $CLUSTER ]]; then
        echo "stopping the cluster this script started"
        stop_pid "$CLUSTER/run/slurmd.pid" slurmd
        stop_pid "$CLUSTER/run/slurmctld.pid" slurmctld
        stop_pid "$CLUSTER/munge/munged.pid" munged
        rm -rf "$CLUSTER"
    fi
    [[ -n $CREATED_KEY ]] && rm -f /etc/munge/munge.key
    if [[ -n $PACKAGES_BEFORE ]]; then
        local added
        added=$(comm -13 <(echo "$PACKAGES_BEFORE") <(installed_packages))
        if [[ -n $added ]]; then
            echo "purging the $(wc -w <<<"$added") packages this script installed"
            # purge, not remove: munge's purge also deletes the key and the user its install created
            # shellcheck disable=SC2086
            DEBIAN_FRONTEND=noninteractive apt-get purge -y -qq $added >/dev/null
        fi
    fi
    if [[ -n $KEEP ]]; then echo "kept $WORK"; else rm -rf "$WORK"; fi
    exit "$rc"
}
trap cleanup EXIT

installed_packages() { dpkg-query -W -f '${db:Status-Abbrev} ${Package}\n' | awk '$1 == "ii" {print $2}' | sort; }
node_idle() { [[ $(sinfo -h -N -o %t 2>/dev/null) == idle ]]; }

start_cluster() {
    log "0. starting a one-node SLURM cluster (slurm-wlm, munge)"
    if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
        export DEBIAN_FRONTEND=noninteractive
        PACKAGES_BEFORE=$(installed_packages)
        apt-get install -y -qq slurm-wlm munge >/dev/null ||
            { apt-get update -qq && apt-get install -y -qq slurm-wlm munge >/dev/null; }
    fi
    if [[ ! -f /etc/munge/munge.key ]]; then
        mungekey -c
        chown munge:munge /etc/munge/munge.key
        CREATED_KEY=1
    fi
    CLUSTER=$(mktemp -d -t mile-bench-slurm.XXXXXX)  # local: munge refuses sockets on odd file systems
    chmod 755 "$CLUSTER"
    mkdir -p "$CLUSTER"/{munge,state,spool,log,run}
    chown munge:munge "$CLUSTER/munge"
    chmod 711 "$CLUSTER/munge"
    # its own munged on its own socket: a munged already running is left alone
    runuser -u munge -- munged --socket="$CLUSTER/munge/munge.socket.2" --pid-file="$CLUSTER/munge/munged.pid" \
        --log-file="$CLUSTER/munge/munged.log" --seed-file="$CLUSTER/munge/munged.seed"
    local host mem
    host=$(hostname -s)
    mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)  # MB, below the machine's
    cat >"$CLUSTER/slurm.conf" <<EOF
ClusterName=milebench
SlurmctldHost=$host
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$CLUSTER/munge/munge.socket.2
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SlurmUser=root
SlurmdUser=root
MailProg=/bin/true
StateSaveLocation=$CLUSTER/state
SlurmdSpoolDir=$CLUSTER/spool
SlurmctldLogFile=$CLUSTER/log/slurmctld.log
SlurmdLogFile=$CLUSTER/log/slurmd.log
SlurmctldPidFile=$CLUSTER/run/slurmctld.pid
SlurmdPidFile=$CLUSTER/run/slurmd.pid
ReturnToService=2
# a cancelled job is killed 2 s after its SIGTERM; finished jobs stay in squeue for an hour
KillWait=2
MinJobAge=3600
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$CPUS RealMemory=$mem State=UNKNOWN
PartitionName=ci Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
    export SLURM_CONF=$CLUSTER/slurm.conf  # for sinfo, sbatch, squeue, scancel, scontrol, and the jobs
    # jobs inherit slurmd's priority: nice, as this machine's other work comes first
    nice -n 10 slurmctld -f "$SLURM_CONF"
    nice -n 10 slurmd -f "$SLURM_CONF"
    if ! (wait_for 60 "idle node in sinfo" node_idle); then
        tail -n 20 "$CLUSTER"/log/*.log >&2
        die "the cluster did not come up (logs above)"
    fi
    echo "cluster up in $CLUSTER: node $host, $CPUS CPUs, ${mem} MB"
}

if sinfo >/dev/null 2>&1; then
    log "0. using the running SLURM cluster (nothing is started or stopped)"
elif [[ $(id -u) == 0 ]] && command -v apt-get >/dev/null; then
    start_cluster
else
    die "no SLURM cluster answers sinfo, and this is not root with apt-get to start one"
fi
sinfo
log "0. tests/test_slurm.py against the cluster"
nice -n 10 python -m pytest -q -n 0 -p no:cacheprovider tests/test_slurm.py || die "tests/test_slurm.py failed"

SPEC_NAME=$(python -c "import sys; from benchmark.specs.schema import load_spec; print(load_spec(sys.argv[1]).spec)" "$SPEC")
bench() {  # NAME LAUNCHER [SEEDS]: the spec on ci into $WORK/NAME/{results,cache,tables}
    timeout 1800 nice -n 10 python -m benchmark.run "$SPEC" --profile ci --seeds "${3:-$SEEDS}" --launcher "$2" \
        --results "$WORK/$1/results" --cache "$WORK/$1/cache" --tables "$WORK/$1/tables"
}
records() {  # NAME: the records' counts by stage and status
    python - "$WORK/$1/results" <<'EOF'
import collections, sys
from benchmark.specs.compare import load_records
counts = collections.Counter((r["stage"], r["status"]) for r in load_records(sys.argv[1]).values())
print("records: " + ", ".join(f"{stage} {status} {n}" for (stage, status), n in sorted(counts.items())))
EOF
}

failures() {  # NAME: each failed unit's traceback and the end of its SLURM jobs' logs, for CI's log
    python - "$WORK/$1/results" <<'EOF' >&2
import sys
from benchmark.specs.compare import load_records
for unit, r in sorted(load_records(sys.argv[1]).items()):
    if r["status"] != "done":
        print(f"-- {unit}: {r['status']}\n{(r.get('error') or '').rstrip()}")
EOF
    find "$WORK/$1/cache/submitit" -name '*_log.err' 2>/dev/null | sort | while read -r log; do
        if grep -q . "$log"; then echo "-- tail of $log"; tail -n 40 "$log"; fi >&2
    done
}

# ---------------------------------------------------------------- 1. slurm against local
log "1a. $SPEC --seeds $SEEDS --profile ci --launcher slurm (fresh cache)"
start=$SECONDS
bench slurm slurm || { failures slurm; die "the slurm run failed"; }
echo "slurm run: $((SECONDS - start)) s"
records slurm
echo "-- the jobs (squeue; MinJobAge keeps them listed a while)"
squeue -r -t all -u "$USER_NAME" -o '%.10i %.9P %.40j %.10T %.8M %R' | grep -E "JOBID|mile-bench-$SPEC_NAME" || true
sacct -X -n -o JobID,JobName%40,State,Elapsed -S now-1hours 2>/dev/null | grep "mile-bench-$SPEC_NAME" || true
echo "-- submitit's submission files"
mapfile -t subs < <(find "$WORK/slurm/cache/submitit" -name '*_submission.sh' | sort)
for f in "${subs[@]}"; do
    echo "$(basename "$f"): $(grep -E -- '--(job-name|array|cpus-per-task|mem|time)=' "$f" | sed 's/#SBATCH //' | tr '\n' ' ')"
done
((${#subs[@]})) && grep -q -- '--array=' "${subs[@]}" || die "no stage went to SLURM as a job array"

log "1b. the same with --launcher local (fresh cache)"
start=$SECONDS
bench local local || { failures local; die "the local run failed"; }
echo "local run: $((SECONDS - start)) s"
records local
log "1c. slurm records against local records"
python -m benchmark.specs.compare "$WORK/slurm/results" "$WORK/local/results" || die "slurm and local results differ"

# ---------------------------------------------------------------- 2. requeue, scancel, resume
SEED=${SEEDS%%,*}
R=$WORK/resume
mkdir -p "$R/cache"
ln -s "$WORK/slurm/cache/data" "$R/cache/data"  # the collected data, so that this trains at once
log "2a. --seeds $SEED into a fresh cache (the collected data shared); interrupt its training"
bench resume slurm "$SEED" >"$R/first.log" 2>&1 &
runner=$!
runner_alive() { kill -0 "$runner" 2>/dev/null || { cat "$R/first.log" >&2; die "the runner ended before the interruptions"; }; }
checkpoint() { compgen -G "$R/cache/runs/*/checkpoint.pt" | head -n 1; }
has_checkpoint() { runner_alive && [[ -n $(checkpoint) ]]; }
wait_for 900 "training checkpoint" has_checkpoint
ckpt=$(checkpoint)
run_dir=$(dirname "$ckpt")
job=$(squeue -h -r -u "$USER_NAME" -n "mile-bench-$SPEC_NAME-train" -o %i | head -n 1)
[[ -n $job ]] || die "no training job in squeue"
state() { squeue -h -j "$job" -o %T 2>/dev/null; }
echo "training job $job has checkpointed ($(basename "$run_dir")); SIGUSR2, as before a time limit"
mtime=$(date -r "$ckpt" +%s%N)
scancel --signal=USR2 "$job"
is_pending() { [[ $(state) == PENDING ]]; }
wait_for 60 "requeue of job $job" is_pending
# SLURM holds a requeued job for about 2 minutes; skip that where the cluster lets us
scontrol update JobId="$job" StartTime=now || echo "(the requeued job waits out SLURM's hold)"
newer_checkpoint() { runner_alive && [[ $(date -r "$ckpt" +%s%N) != "$mtime" ]]; }
wait_for 900 "checkpoint from the requeued job" newer_checkpoint
echo "the requeued job $job ($(state)) has checkpointed again; scancel"
# submitit ignores the SIGTERM of a cancel, so training would go on for the cluster's KillWait
# (30 s by default) and might finish: interrupt it first, as a kill would
scancel --signal=INT "$job"
scancel "$job"
rc=0
wait "$runner" || rc=$?
((rc != 0)) || die "the runner finished although its training was cancelled"
tail -n 4 "$R/first.log"
scontrol show job "$job" 2>/dev/null | grep -o -E 'JobState=[A-Z]+|Restarts=[0-9]+' | sed "s/^/job $job: /" || true
grep -h -E "SIGUSR2|Requeued|CANCELLED" "$R"/cache/submitit/*/ci/"${job}"*_log.err | sed 's/^/job log: /' || true
python - "$R/results" "$run_dir" <<'EOF' >"$R/interrupted.txt" || die "the cancelled unit's record or checkpoint is not as expected"
import sys, torch
from benchmark.specs.compare import load_records
train = [r for r in load_records(sys.argv[1]).values() if r["stage"] == "train"]
assert all(r["status"] == "interrupted" for r in train), [r["status"] for r in train]
for r in train:
    print(f"record {r['unit']}: {r['status']}: {r['error'].strip().splitlines()[-1]}", file=sys.stderr)
print(torch.load(f"{sys.argv[2]}/checkpoint.pt", weights_only=False)["step"])
EOF
step=$(cat "$R/interrupted.txt")
echo "checkpoint left at step $step"

log "2b. rerun: training resumes from step $step"
bench resume slurm "$SEED" >"$R/second.log" 2>&1 || { cat "$R/second.log" >&2; die "the rerun failed"; }
tail -n 6 "$R/second.log"
records resume
python - "$run_dir" "$step" <<'EOF' || die "training did not resume from its checkpoints"
import json, sys
import yaml
run, cancelled_at = sys.argv[1], int(sys.argv[2])
train = yaml.safe_load(open(f"{run}/config.yaml"))["train"]
log = [json.loads(line) for line in open(f"{run}/metrics.jsonl")]
segments = {}  # one per process that trained, by the step it began at
for line in log:
    segments.setdefault(line["began_at"], []).append(line)
for i, seg in enumerate(segments.values()):
    print(f"training process {i + 1}: logged steps {seg[0]['step']}-{seg[-1]['step']}, "
          f"{seg[-1]['seconds']:.0f} s into the run")
starts = list(segments)
assert len(segments) == 3, f"expected 3 training processes (first, requeued, rerun), got {len(segments)}"
assert starts[0] == 0 and all(s > 0 and s % train["checkpoint_every"] == 0 for s in starts[1:]), starts
assert starts[2] == cancelled_at, (starts, cancelled_at)
assert log[-1]["step"] == train["steps"]
print(f"resumed from steps {starts[1]} (after the requeue) and {starts[2]} (after scancel), "
      f"finished at {train['steps']}")
EOF
log "2c. resumed records against the uninterrupted slurm run's"
python -m benchmark.specs.compare --subset "$R/results" "$WORK/slurm/results" || die "the resumed run's results differ"
log "all SLURM checks passed in $SECONDS s"

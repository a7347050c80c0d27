#!/usr/bin/env bash
# End-to-end test of the Slurm recipe (EXPERIMENT.md, scripts/slurm-study.sh) on a
# single-node Slurm set up on this machine from Debian's packages (slurm-wlm, munge). Needs
# root (apt-get, munged, slurmd) and about 5 minutes on 2 cores after the build. Not part of
# .ci/run: it installs packages and runs system daemons.
#
#   sudo scripts/slurm-selftest.sh [--bin PATH] [--keep]
#
#   --bin PATH  use this mergeplan binary instead of installing one with
#               `cargo install --path crates/mergeplan-cli --locked` (into a scratch prefix)
#   --keep      keep the scratch directory (studies, logs, the Slurm state) for inspection
#
# What it does, each step checked (any failure exits 1):
#  1. installs slurm-wlm and munge, starts munged (unless one runs already), slurmctld and
#     slurmd as a private one-node cluster: its own configuration (SLURM_CONF in the scratch
#     directory, /etc/slurm is not touched) on ports 16817/16818 of 127.0.0.1, so it does not
#     meet a real cluster on this machine; the daemons it started are stopped at exit;
#  2. installs mergeplan and writes the study's configuration with `mergeplan config`;
#  3. asks for more CPUs than the node has: refused at once, with the largest count;
#  4. a dry-run study of 3 shards x 20 trials: array job, merge, compared with a one-machine
#     dry run (scripts/compare_runs.py);
#  5. a real study of 3 shards x 20 trials, likewise compared with a one-machine run;
#  6. a real study of 3 shards x 90 trials whose shard 2 is cancelled mid-run: the merge job
#     must be cancelled by Slurm (not left pending), `merge --require-complete` on the
#     shards must fail naming shard 2/3, `slurm-study.sh --rerun 2` must resume it (the log
#     appended to), and the merged result must equal a one-machine run;
#  7. the 3 x 20 study again with 2 CPUs per task (one task at a time), its shard 3 cancelled
#     while still pending and rerun at once, while shard 1 runs: the new merge must wait for
#     the old tasks too (afterany), then equal the one-machine run.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
bin="" keep=0
while [ $# -gt 0 ]; do
    case "$1" in
    --bin) bin="$(realpath "${2:?--bin needs a path}")"; shift 2 ;;
    --keep) keep=1; shift ;;
    -h | --help) sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; exit 0 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
    esac
done

log() { echo "[selftest $(date +%T)] $*"; }
fail() {
    log "FAIL: $*" >&2
    exit 1
}
[ "$(id -u)" = 0 ] || fail "run as root (apt-get, munged, slurmd)"

work="$(mktemp -d /tmp/mergeplan-slurm-selftest.XXXXXX)"
chmod 755 "$work"
started_pids=()
cleanup() {
    local rc=$?
    # Only the daemons this script started, by their pids, newest first.
    for ((i = ${#started_pids[@]} - 1; i >= 0; i--)); do
        kill "${started_pids[i]}" 2>/dev/null || true
    done
    for p in "${started_pids[@]}"; do
        for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    done
    if [ "$keep" = 1 ] || [ "$rc" != 0 ]; then
        echo "[selftest] scratch directory kept: $work"
    else
        rm -rf "$work"
    fi
    exit "$rc"
}
trap cleanup EXIT

# ---- 1. a one-node Slurm ----
log "installing slurm-wlm and munge"
export DEBIAN_FRONTEND=noninteractive
if ! dpkg -s slurm-wlm munge >/dev/null 2>&1; then
    apt-get update -q >/dev/null
    apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null
fi
log "$(slurmctld -V)"

if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    log "munged is running already: using it"
else
    [ -s /etc/munge/munge.key ] || { mungekey --create && chown munge:munge /etc/munge/munge.key; }
    install -d -o munge -g munge -m 755 /run/munge
    # setpriv execs munged itself (no forked helper), so $! is munged's pid.
    setpriv --reuid=munge --regid=munge --init-groups /usr/sbin/munged -F \
        >"$work/munged.log" 2>&1 &
    started_pids+=($!)
    for _ in $(seq 50); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.2; done
    munge -n | unmunge >/dev/null || fail "munged did not start ($work/munged.log)"
    log "started munged (pid ${started_pids[-1]})"
fi

host="$(hostname -s)"
cpus="$(nproc)"
state="$work/slurm"
mkdir -p "$state/ctld" "$state/d"
export SLURM_CONF="$state/slurm.conf"
cat >"$SLURM_CONF" <<EOF
# A private one-node cluster for scripts/slurm-selftest.sh.
ClusterName=mergeplan-selftest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
SlurmUser=root
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/d
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/slurmctld.log
SlurmdLogFile=$state/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
# Finished jobs stay visible to scontrol for the whole test.
MinJobAge=3600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=selftest Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -i -f "$SLURM_CONF" >"$state/slurmctld.out" 2>&1 &
started_pids+=($!)
slurmd -D -N "$host" -f "$SLURM_CONF" >"$state/slurmd.out" 2>&1 &
started_pids+=($!)
node_state() { sinfo -h -N -o '%T' 2>/dev/null | head -n 1; }
for _ in $(seq 120); do
    case "$(node_state)" in idle*) break ;; down* | drain*) scontrol update nodename="$host" state=resume 2>/dev/null || true ;; esac
    sleep 0.5
done
[ "$(node_state)" = idle ] || fail "the node is not idle: $(sinfo -N 2>&1); see $state/*.log"
log "Slurm up: node $host, $cpus CPUs, partition selftest (slurmctld ${started_pids[-2]}, slurmd ${started_pids[-1]})"

# ---- 2. mergeplan and the study's configuration ----
if [ -z "$bin" ]; then
    log "cargo install --path crates/mergeplan-cli --locked (into $work/prefix)"
    (cd "$repo" && CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/target}" \
        cargo install --quiet --path crates/mergeplan-cli --locked --root "$work/prefix")
    export PATH="$work/prefix/bin:$PATH"
else
    mkdir -p "$work/prefix/bin"
    ln -s "$bin" "$work/prefix/bin/mergeplan"
    export PATH="$work/prefix/bin:$PATH"
fi
log "mergeplan on PATH: $(command -v mergeplan) ($(mergeplan --version))"
cd "$work"
mergeplan config >study.toml
study="$repo/scripts/slurm-study.sh"
compare="$repo/scripts/compare_runs.py"

# The state of job $1 (one line per array task), once it has left the queue.
wait_job() {
    local jid=$1 limit=${2:-900} t=0
    while [ -n "$(squeue -h -j "$jid" -o '%T' 2>/dev/null)" ]; do
        t=$((t + 1))
        [ "$t" -le "$limit" ] || fail "job $jid still queued after $limit s: $(squeue -j "$jid")"
        sleep 1
    done
    scontrol show job "$jid" -o | grep -o 'JobState=[A-Z_]*' | cut -d= -f2
}
last_job() { awk -v k="$2" '$1 == k { j = $2 } END { print j }' "$1/slurm-jobs.txt"; }
expect_states() { # what, expected state, states...
    local what=$1 want=$2
    shift 2
    [ $# -gt 0 ] || fail "$what: no job state"
    for s in "$@"; do [ "$s" = "$want" ] || fail "$what: state $s, expected $want (states: $*)"; done
    log "$what: $* "
}

# ---- 3. a CPU count the node cannot give ----
set +e
msg="$("$study" --out "$work/toobig" --shards 3 --cpus $((cpus + 1)) 2>&1)"
rc=$?
set -e
[ "$rc" = 2 ] && grep -q "at most $cpus" <<<"$msg" || fail "--cpus $((cpus + 1)) not refused (exit $rc): $msg"
[ ! -e "$work/toobig/study.sbatch" ] || fail "--cpus refusal wrote a study"
log "--cpus $((cpus + 1)) refused: $msg"

# ---- 4, 5. a dry-run and a real study, compared with one machine ----
run_study() { # name, trials, extra slurm-study options...
    local name=$1 trials=$2
    shift 2
    "$study" --config study.toml --out "$work/$name" --shards 3 --trials "$trials" --cpus 1 "$@"
}
check_study() { # name, one-machine directory
    local d="$work/$1"
    expect_states "$1: array tasks" COMPLETED $(wait_job "$(last_job "$d" array)")
    expect_states "$1: merge" COMPLETED $(wait_job "$(last_job "$d" merge)")
    python3 "$compare" "$d/all" "$2" || fail "$1: the cluster run differs from the one-machine run"
}

log "dry-run study: 3 shards x 20 trials"
run_study dry 20 --dry-run
mergeplan experiment --config study.toml --trials 20 --dry-run --no-progress --no-plots \
    --out "$work/one-dry" >/dev/null
check_study dry "$work/one-dry"

log "real study: 3 shards x 20 trials"
run_study real 20
mergeplan experiment --config study.toml --trials 20 --no-progress --no-plots \
    --out "$work/one-real" >/dev/null
check_study real "$work/one-real"

# ---- 6. a task cancelled mid-run, and its rerun ----
log "real study: 3 shards x 90 trials, shard 2 cancelled mid-run"
run_study cancel 90
c="$work/cancel"
jid="$(last_job "$c" array)"
mjid="$(last_job "$c" merge)"
rows() { if [ -f "$1" ]; then wc -l <"$1"; else echo 0; fi; }
t=0
while [ "$(rows "$c/shard-2/trials.csv")" -lt 3 ]; do
    t=$((t + 1))
    [ "$t" -le 3000 ] || fail "shard 2 wrote no trial in 600 s"
    [ -n "$(squeue -h -j "${jid}_1" 2>/dev/null)" ] || fail "shard 2 ended before it could be cancelled"
    sleep 0.2
done
scancel "${jid}_1"
log "cancelled array task ${jid}_1 (shard 2/3) with $(($(rows "$c/shard-2/trials.csv") - 1)) trial lines written"
states="$(wait_job "$jid")"
grep -qx CANCELLED <<<"$states" || fail "task ${jid}_1 not cancelled: $states"
log "array tasks: $(echo $states)"
expect_states "merge job $mjid after the cancellation" CANCELLED $(wait_job "$mjid" 120)
scontrol show job "$mjid" -o | grep -q 'Reason=DependencyNeverSatisfied' ||
    fail "merge job $mjid: $(scontrol show job "$mjid" -o | grep -o 'Reason=[^ ]*')"
[ ! -e "$c/all" ] || fail "the merge of the cancelled study wrote $c/all"
done2=$(($(rows "$c/shard-2/trials.csv") - 1))
[ "$done2" -lt 150 ] || fail "shard 2 holds all its 150 trials: cancelled too late"
set +e
msg="$(mergeplan combine "$c"/shard-* --out "$work/cancel-partial" --require-complete --no-plots 2>&1)"
rc=$?
set -e
[ "$rc" = 1 ] && grep -q "shard 2/3: $((150 - done2)) of 150 trials, in $c/shard-2" <<<"$msg" ||
    fail "merge --require-complete of the cancelled study (exit $rc): $msg"
[ ! -e "$work/cancel-partial" ] || fail "the failed merge wrote its output"
log "merge --require-complete refused: $msg"
"$study" --out "$c" --rerun 2
mergeplan experiment --config study.toml --trials 90 --no-progress --no-plots \
    --out "$work/one-cancel" >/dev/null
expect_states "rerun of shard 2" COMPLETED $(wait_job "$(last_job "$c" array)")
expect_states "merge after the rerun" COMPLETED $(wait_job "$(last_job "$c" merge)")
[ "$(grep -c '^== shard 2/3' "$c/logs/task-1.out")" = 2 ] ||
    fail "$c/logs/task-1.out does not hold both runs of shard 2 (--open-mode=append)"
grep -q "trials in this shard: $done2 already done" "$c/logs/task-1.out" ||
    fail "the rerun did not resume shard 2's $done2 trials: $(cat "$c/logs/task-1.out")"
python3 "$compare" "$c/all" "$work/one-cancel" ||
    fail "cancel: the cluster run differs from the one-machine run"

# ---- 7. a pending task cancelled and rerun while the study still runs ----
log "real study: 3 shards x 20 trials, $cpus CPUs per task, shard 3 cancelled while pending and rerun at once"
run_study pending 20 --cpus "$cpus"
p="$work/pending"
jid="$(last_job "$p" array)"
t=0
until [ "$(squeue -h -j "${jid}_0" -o '%T' 2>/dev/null)" = RUNNING ]; do
    t=$((t + 1))
    [ "$t" -le 600 ] || fail "task ${jid}_0 not running after 120 s: $(squeue -j "$jid")"
    sleep 0.2
done
[ "$(squeue -h -j "${jid}_2" -o '%T' 2>/dev/null)" = PENDING ] ||
    fail "task ${jid}_2 is not pending: $(squeue -r -j "$jid")"
scancel "${jid}_2"
msg="$("$study" --out "$p" --rerun 3)"
echo "$msg"
grep -q "afterok:[0-9]*,afterany:$jid" <<<"$msg" || fail "the rerun's merge does not wait for job $jid"
expect_states "first attempt's tasks" COMPLETED $(wait_job "$jid" | grep -vx CANCELLED)
expect_states "rerun of shard 3" COMPLETED $(wait_job "$(last_job "$p" array)")
expect_states "merge after the rerun" COMPLETED $(wait_job "$(last_job "$p" merge)")
python3 "$compare" "$p/all" "$work/one-real" ||
    fail "pending: the cluster run differs from the one-machine run"
log "all checks passed"

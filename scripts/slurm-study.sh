#!/usr/bin/env bash
# Runs a mergeplan study on a Slurm cluster: an array job of N tasks (task K - 1 runs shard
# K/N into OUT/shard-K, resuming whatever that directory already holds) and a merge job
# (OUT/all, `mergeplan combine --require-complete`) that runs once every task has succeeded.
# A task that fails or is cancelled makes Slurm cancel the merge job (--kill-on-invalid-dep)
# instead of leaving it pending forever; `--rerun K` then resubmits shard K and a new merge.
#
# New study:
#   scripts/slurm-study.sh --out DIR --shards N [--config FILE] [--trials T] [--cpus C]
#       [--time HH:MM:SS] [--bin PATH] [--sbatch-option OPT]... [--dry-run] [--print]
#       [-- EXTRA EXPERIMENT OPTIONS]
# Rerun shards (after a failed, cancelled or timed-out task; the merge follows):
#   scripts/slurm-study.sh --out DIR --rerun K[,K...]
#
#   --out DIR            the study's directory (absolute or relative; on a file system that
#                        every node mounts). Gets study.toml (a copy of the configuration),
#                        study.sbatch, merge.sbatch, logs/, slurm-jobs.txt, shard-K/, all/
#   --shards N           number of shards (array tasks)
#   --config FILE        the study's configuration (`mergeplan config > study.toml`, then
#                        edit); absent: the defaults, written by `mergeplan config`
#   --trials T           trials per strategy (else the configuration's experiment.trials)
#   --cpus C             CPUs per task, given to mergeplan as --threads; checked against the
#                        largest node `sinfo` shows. Default: 4, or fewer if no node has 4
#   --time T             time limit per task (default 04:00:00; a task that hits it is
#                        resumed by --rerun K)
#   --bin PATH           the mergeplan binary (default: `mergeplan` on PATH, e.g. from
#                        `cargo install --path crates/mergeplan-cli --locked`, else this
#                        repository's target/release/mergeplan); must be visible on the nodes
#   --sbatch-option OPT  an sbatch option in --name=value form (e.g. --partition=long),
#                        written as an #SBATCH line into both job scripts; repeatable
#   --dry-run            the tasks run `experiment --dry-run` (synthetic trials, seconds)
#   --print              print the two job scripts and submit nothing (writes nothing)
#
# Logs: OUT/logs/task-I.out for array task I (shard I + 1), appended to by every rerun;
# OUT/logs/merge.out. Job ids: OUT/slurm-jobs.txt.
set -euo pipefail

die() {
    echo "slurm-study.sh: $*" >&2
    exit 2
}
usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; }

out="" shards="" config="" trials="" cpus="" time_limit="04:00:00" bin="" rerun=""
dry_run=0 print=0
sbatch_options=() extra=()
while [ $# -gt 0 ]; do
    case "$1" in
    --out) out="${2:?--out needs a directory}"; shift 2 ;;
    --shards) shards="${2:?--shards needs a number}"; shift 2 ;;
    --config) config="${2:?--config needs a file}"; shift 2 ;;
    --trials) trials="${2:?--trials needs a number}"; shift 2 ;;
    --cpus) cpus="${2:?--cpus needs a number}"; shift 2 ;;
    --time) time_limit="${2:?--time needs a limit}"; shift 2 ;;
    --bin) bin="${2:?--bin needs a path}"; shift 2 ;;
    --sbatch-option) sbatch_options+=("${2:?--sbatch-option needs an option}"); shift 2 ;;
    --rerun) rerun="${2:?--rerun needs shard numbers}"; shift 2 ;;
    --dry-run) dry_run=1; shift ;;
    --print) print=1; shift ;;
    -h | --help) usage; exit 0 ;;
    --) shift; extra=("$@"); break ;;
    *) die "unknown option $1 (see --help)" ;;
    esac
done
[ -n "$out" ] || die "--out DIR is required (see --help)"
is_count() { [[ "$1" =~ ^[1-9][0-9]*$ ]]; }

# A path made absolute without requiring it to exist (the tasks run in other directories).
absolute() { case "$1" in /*) printf '%s\n' "$1" ;; *) printf '%s/%s\n' "$PWD" "$1" ;; esac; }
out="$(absolute "$out")"
out="${out%/}"
q() { printf '%q' "$1"; }

# ---- rerun ----
if [ -n "$rerun" ]; then
    [ -f "$out/study.sbatch" ] || die "$out/study.sbatch not found: --rerun needs a study submitted by this script"
    n="$(sed -n 's/^N=\([0-9]*\).*/\1/p' "$out/study.sbatch")"
    is_count "$n" || die "$out/study.sbatch has no N= line"
    # Array jobs of this study with tasks still queued or running, from slurm-jobs.txt.
    active_arrays=()
    active_tasks=" "
    while read -r kind jid _; do
        [ "$kind" = array ] || continue
        tasks="$(squeue -h -r -j "$jid" -o '%K' 2>/dev/null || true)"
        if [ -n "$tasks" ]; then
            active_arrays+=("$jid")
            active_tasks+="$(echo $tasks) "
        fi
    done < <(cat "$out/slurm-jobs.txt" 2>/dev/null || true)
    indices=()
    for k in ${rerun//,/ }; do
        is_count "$k" && [ "$k" -le "$n" ] || die "--rerun $k: shards are 1 ..= $n"
        case "$active_tasks" in
        *" $((k - 1)) "*) die "shard $k (array task $((k - 1))) is still queued or running (squeue -r -j ${active_arrays[*]}); let it end, or scancel it first" ;;
        esac
        indices+=("$((k - 1))")
    done
    # A merge still waiting for the old tasks would race the new one: cancel it.
    while read -r kind jid _; do
        [ "$kind" = merge ] || continue
        if [ "$(squeue -h -j "$jid" -o '%T' 2>/dev/null || true)" = PENDING ]; then
            scancel "$jid"
            echo "cancelled the pending merge job $jid (replaced by the one below)"
        fi
    done < <(cat "$out/slurm-jobs.txt" 2>/dev/null || true)
    list="$(IFS=,; echo "${indices[*]}")"
    jid="$(sbatch --parsable --array="$list" "$out/study.sbatch")"
    jid="${jid%%;*}"
    echo "array $jid rerun of shards $rerun ($(date -Is))" >>"$out/slurm-jobs.txt"
    dep="afterok:$jid"
    for a in "${active_arrays[@]}"; do dep+=",afterany:$a"; done
    mjid="$(sbatch --parsable --dependency="$dep" --kill-on-invalid-dep=yes "$out/merge.sbatch")"
    mjid="${mjid%%;*}"
    echo "merge $mjid after $dep ($(date -Is))" >>"$out/slurm-jobs.txt"
    echo "resubmitted shards $rerun as array job $jid (tasks $list), merge job $mjid ($dep)"
    echo "watch: squeue -j $jid,$mjid; result: $out/all/summary.md"
    exit 0
fi

# ---- new study ----
is_count "${shards:-x}" || die "--shards N is required, N >= 1"
[ -z "$trials" ] || is_count "$trials" || die "--trials $trials: a whole number >= 1"
[ -z "$cpus" ] || is_count "$cpus" || die "--cpus $cpus: a whole number >= 1"
for o in "${sbatch_options[@]}"; do
    [[ "$o" == --?*=* ]] || die "--sbatch-option $o: give it as --name=value"
done
if [ "$print" = 0 ] && [ -e "$out/study.sbatch" ]; then
    die "$out already holds a study (study.sbatch): rerun shards with --rerun K, or choose another --out"
fi

if [ -z "$bin" ]; then
    bin="$(command -v mergeplan || true)"
    repo_bin="$(cd "$(dirname "$0")/.." && pwd)/target/release/mergeplan"
    [ -n "$bin" ] || [ ! -x "$repo_bin" ] || bin="$repo_bin"
    [ -n "$bin" ] || die "no mergeplan binary: install it (cargo install --path crates/mergeplan-cli --locked), build it (cargo build --release -p mergeplan-cli), or pass --bin PATH"
fi
bin="$(absolute "$bin")"
if [ "$print" = 0 ]; then
    "$bin" --version >/dev/null || die "--bin $bin does not run"
    [ -z "$config" ] || [ -f "$config" ] || die "--config $config: no such file"
fi

if [ -z "$cpus" ] || [ "$print" = 0 ]; then
    part=()
    for o in "${sbatch_options[@]}"; do
        case "$o" in --partition=*) part=(-p "${o#--partition=}") ;; esac
    done
    largest="$(sinfo -h -N "${part[@]}" -o '%c' | tr -dc '0-9\n' | sort -n | tail -n 1)"
    is_count "${largest:-x}" || die "sinfo shows no node with CPUs${part[*]:+ in partition ${part[1]}}"
    if [ -z "$cpus" ]; then
        cpus=$((largest < 4 ? largest : 4))
    elif [ "$cpus" -gt "$largest" ]; then
        die "--cpus $cpus: the largest node${part[*]:+ of partition ${part[1]}} has $largest CPUs (sinfo -N -o %c), so the tasks would stay pending forever; ask for at most $largest"
    fi
fi

experiment_args="--config $(q "$out/study.toml")"
[ -z "$trials" ] || experiment_args+=" --trials $trials"
[ "$dry_run" = 0 ] || experiment_args+=" --dry-run"
for a in "${extra[@]}"; do experiment_args+=" $(q "$a")"; done
header_options=""
for o in "${sbatch_options[@]}"; do header_options+="#SBATCH $o"$'\n'; done

study_sbatch="#!/bin/bash
# A mergeplan study of $shards shards, written by scripts/slurm-study.sh: array task K - 1
# runs shard K/$shards into shard-K, resuming what is there. Rerun shard K with
# \`scripts/slurm-study.sh --out $(q "$out") --rerun K\` (or \`sbatch --array=\$((K - 1)) ...\`).
#SBATCH --job-name=mergeplan-study
#SBATCH --array=0-$((shards - 1))
#SBATCH --cpus-per-task=$cpus
#SBATCH --time=$time_limit
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=$out/logs/task-%a.out
${header_options}set -euo pipefail
# Literal, not SLURM_ARRAY_TASK_COUNT: a rerun of one shard is an array of one task.
N=$shards
K=\$((SLURM_ARRAY_TASK_ID + 1))
echo \"== shard \$K/\$N: job \$SLURM_JOB_ID (array task \$SLURM_ARRAY_TASK_ID) on \$(hostname), \$(date -Is)\"
# In the batch step itself, which holds the task's CPUs (an srun step would not inherit
# --cpus-per-task on Slurm 22.05).
exec $(q "$bin") experiment $experiment_args \\
    --out $(q "$out")/shard-\$K --shard \$K/\$N \\
    --threads \"\${SLURM_CPUS_PER_TASK:-1}\" --resume --no-progress
"
merge_sbatch="#!/bin/bash
# The merge of the study's shards, written by scripts/slurm-study.sh; it runs when every
# task has succeeded and fails (exit 1, nothing written) if a planned trial is missing.
#SBATCH --job-name=mergeplan-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --open-mode=append
#SBATCH --output=$out/logs/merge.out
${header_options}set -euo pipefail
echo \"== merge: job \$SLURM_JOB_ID on \$(hostname), \$(date -Is)\"
exec $(q "$bin") combine $(q "$out")/shard-* --out $(q "$out")/all --require-complete --force
"

if [ "$print" = 1 ]; then
    printf '# ---- %s\n%s# ---- %s\n%s' "$out/study.sbatch" "$study_sbatch" \
        "$out/merge.sbatch" "$merge_sbatch"
    exit 0
fi

# Slurm opens the --output file before the task starts: the logs directory must exist, or
# every task fails at launch without any output.
mkdir -p "$out/logs"
if [ -n "$config" ]; then
    cp "$config" "$out/study.toml"
else
    "$bin" config >"$out/study.toml"
fi
printf '%s' "$study_sbatch" >"$out/study.sbatch"
printf '%s' "$merge_sbatch" >"$out/merge.sbatch"
jid="$(sbatch --parsable "$out/study.sbatch")"
jid="${jid%%;*}"
echo "array $jid shards 1..$shards ($(date -Is))" >>"$out/slurm-jobs.txt"
mjid="$(sbatch --parsable --dependency="afterok:$jid" --kill-on-invalid-dep=yes "$out/merge.sbatch")"
mjid="${mjid%%;*}"
echo "merge $mjid after afterok:$jid ($(date -Is))" >>"$out/slurm-jobs.txt"
echo "submitted the study in $out: array job $jid ($shards tasks, $cpus CPUs each; shard K is task K - 1, log $out/logs/task-<K-1>.out), merge job $mjid (after every task has succeeded)"
echo "watch: squeue -j $jid,$mjid; result: $out/all/summary.md"
echo "a task failed or was cancelled (the merge is then cancelled too): scripts/slurm-study.sh --out $(q "$out") --rerun K"

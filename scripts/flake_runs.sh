#!/usr/bin/env bash
# Issue 13 item 18: N consecutive default test runs on a clean clone of HEAD with the machine loaded by
# busy loops, the load average logged at the start and end of every run.
#   scripts/flake_runs.sh [RUNS=5] [BUSY_LOOPS=3] [OUT=/tmp/flake]
# Uses the repository's .venv (install first: README step 1). Prints and appends to OUT/summary.txt.
set -u
runs=${1:-5}; loops=${2:-3}; out=${3:-/tmp/flake}
repo=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out" && rm -rf "$out/clone" && git clone -q "$repo" "$out/clone" || exit 2
cd "$out/clone" && . "$repo/.venv/bin/activate" && export PYTHONPATH=$PWD
pids=()
for _ in $(seq "$loops"); do python3 -c "while True: pass" & pids+=($!); done
trap 'kill "${pids[@]}" 2>/dev/null' EXIT
sleep 20
for i in $(seq "$runs"); do
  s=$(date +%s); l0=$(cut -d' ' -f1-3 /proc/loadavg)
  python -m pytest -q -p no:cacheprovider > "$out/run$i.log" 2>&1; rc=$?
  l1=$(cut -d' ' -f1-3 /proc/loadavg)
  echo "run $i rc=$rc wall=$(( $(date +%s) - s ))s load_start=$l0 load_end=$l1 $(tail -1 "$out/run$i.log")" \
    | tee -a "$out/summary.txt"
done

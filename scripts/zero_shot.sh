#!/usr/bin/env bash
# One set policy, trained on the 4/4/4 paper mission, flown on other fleets
# (docs/mission.md, "One policy, any fleet"): each run of $RUNS (default the 3M-step
# set runs of docs/results/teacher/) over 500 episodes of the paper mission with N UAVs,
# N mines and N targets for each N of $COUNTS, on the evaluation layouts, into
# <run>/zero-shot-<N>.json; the scripted pilot and (on $PLANNER_COUNTS) the planner on the
# same fleets into
# docs/results/teacher/baseline-<p>-zero-shot-<N>.json (tools/tests/results.rs reruns
# those of at most 16 UAVs, the planner's and the rest only with GLIDE_SLOW_RESULTS=1).
# Resumable: files already
# written are skipped (each is written atomically).
#   scripts/zero_shot.sh; then python3 scripts/doc_tables.py
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/runs.sh
glide=$(glide_binary)
COUNTS=${COUNTS:-2 6 8 16 32 64}
# The planner's A* for every UAV and step: 16 UAVs take about half a second an
# episode here, 32 more than it is worth; it flies these counts of $COUNTS only.
PLANNER_COUNTS=${PLANNER_COUNTS:-2 6 8 16}
RUNS=${RUNS:-$(ls -d docs/results/teacher/dglide-teacher-std0.5-set-3m-s*)}
eval_into() {
  local out=$1; shift
  [ -f "$out" ] || { "$glide" eval --preset paper-mission --episodes 500 "$@" --json "$out.tmp" > /dev/null \
    && mv "$out.tmp" "$out"; }
  echo "done $out"
}
for n in $COUNTS; do
  counts=(--uavs "$n" --mines "$n" --targets "$n")
  for dir in $RUNS; do
    eval_into "$dir/zero-shot-$n.json" --policy "$dir/policy.glpf" "${counts[@]}"
  done
  eval_into "docs/results/teacher/baseline-scripted-zero-shot-$n.json" --policy scripted "${counts[@]}"
  if [[ " $PLANNER_COUNTS " == *" $n "* ]]; then
    eval_into "docs/results/teacher/baseline-planner-zero-shot-$n.json" --policy planner "${counts[@]}"
  fi
done

#!/usr/bin/env bash
# Issue 27's evaluations of one set policy per run (docs/swarm.md): each run of $RUNS
# (default the set-policy runs, docs/results/swarm/dglide-set-*-s*/) over 500 episodes of the paper's scenario on each
# fleet of $SETTINGS, on the evaluation layouts (glide eval --run refuses any the run
# trained on), into <run>/eval-u<U>m<M>t<T>.json; the scripted pilot, random play and
# the planner (on fleets of at most $PLANNER_MAX UAVs) on the same
# fleets into docs/results/swarm/baseline-<p>-u<U>m<M>t<T>.json. $SETTINGS defaults to
# the paper's sweep (Figs 6-9: one count of 1 to 6, the others 4; the 16 fleets of
# docs/results/sweep-paper-1m/), 2 of each, the largest fleet trained on, 8 of each, and
# the fleets beyond it, 16, 32 and 64 of each. tools/tests/results.rs reruns the runs' and random
# play's files at every size, the scripted pilot's and the planner's of more than 16
# UAVs only with GLIDE_SLOW_RESULTS=1.
# Resumable: files already written are skipped (each is written atomically).
#   scripts/swarm_eval.sh; then python3 scripts/doc_tables.py and glide swarm-figure
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/runs.sh
glide=$(glide_binary)
sweep=""
for k in 1 2 3 4 5 6; do sweep+="$k,4,4 4,$k,4 4,4,$k "; done
SETTINGS=${SETTINGS:-$(echo $sweep | tr ' ' '\n' | sort -u | tr '\n' ' ') 2,2,2 8,8,8 16,16,16 32,32,32 64,64,64}
PLANNER_MAX=${PLANNER_MAX:-64}
RUNS=${RUNS:-$(ls -d docs/results/swarm/dglide-set-*-s*/ 2>/dev/null | sed 's:/$::')}
out_dir=docs/results/swarm
mkdir -p "$out_dir"
eval_into() {
  local out=$1; shift
  [ -f "$out" ] || { "$glide" eval --episodes 500 "$@" --json "$out.tmp" > /dev/null \
    && mv "$out.tmp" "$out"; }
  echo "done $out"
}
for setting in $SETTINGS; do
  IFS=, read -r u m t <<< "$setting"
  counts=(--uavs "$u" --mines "$m" --targets "$t")
  tag="u${u}m${m}t${t}"
  for dir in $RUNS; do
    eval_into "$dir/eval-$tag.json" --run "$dir" --policy "$dir/policy.glpf" "${counts[@]}"
  done
  for p in scripted random; do
    eval_into "$out_dir/baseline-$p-$tag.json" --preset paper --policy "$p" "${counts[@]}"
  done
  if [ "$u" -le "$PLANNER_MAX" ]; then
    eval_into "$out_dir/baseline-planner-$tag.json" --preset paper --policy planner "${counts[@]}"
  fi
done

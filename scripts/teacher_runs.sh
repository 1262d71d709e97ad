#!/usr/bin/env bash
# The teacher runs of docs/mission.md: the ablations of configs/mission/teacher/
# (1M steps each, seeds 1 and 2; each file one change), then the main runs of
# configs/mission/dglide-teacher.toml (seeds 1-3), every policy evaluated over 500
# episodes on layouts disjoint from training over perfect links, the main runs and
# the planner also over the failing link (reports and broadcasts each dropped with
# probability 0.3 and delayed 2 steps). Resumable: rerun after a crash or Ctrl-C
# (finished runs are skipped, interrupted ones continue). Two runs train side by
# side, one thread each.
#   scripts/teacher_runs.sh         then: python3 scripts/teacher_table.py runs/teacher
# ABLATIONS="c10 none" MAIN_SEEDS="1" narrow it; ABLATIONS="" skips the ablations.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/runs.sh
JOBS=${JOBS:-2}
RUNS=${RUNS:-runs/teacher}
ABLATIONS=${ABLATIONS-$(ls configs/mission/teacher | sed 's/\.toml$//')}
MAIN_SEEDS=${MAIN_SEEDS:-1 2 3}
glide=$(glide_binary)
mkdir -p "$RUNS"
export -f train_and_eval
export glide RUNS
{
  for seed in $MAIN_SEEDS; do echo "dglide-teacher-s$seed configs/mission/dglide-teacher.toml $seed"; done
  for a in $ABLATIONS; do
    for seed in 1 2; do echo "teacher-$a-s$seed configs/mission/teacher/$a.toml $seed"; done
  done
} | xargs -P "$JOBS" -L 1 bash -c 'train_and_eval "$0" "$1" "$2"'

# The failing link, for the main runs and the planner (written atomically).
lossy=(--report-drop 0.3 --broadcast-drop 0.3 --report-delay 2 --broadcast-delay 2)
for seed in $MAIN_SEEDS; do
  dir="$RUNS/dglide-teacher-s$seed"
  out="$dir/eval-drop0.3-delay2.json"
  [ -f "$out" ] || { "$glide" eval --run "$dir" --policy "$dir/policy.glpf" --episodes 500 \
    "${lossy[@]}" --json "$out.tmp" > /dev/null && mv "$out.tmp" "$out"; }
done
for p in planner scripted random; do
  out="$RUNS/baseline-$p.json"
  [ -f "$out" ] || { "$glide" eval --preset paper-mission --policy "$p" --episodes 500 \
    --json "$out.tmp" > /dev/null && mv "$out.tmp" "$out"; }
  out="$RUNS/baseline-$p-drop0.3-delay2.json"
  [ -f "$out" ] || { "$glide" eval --preset paper-mission --policy "$p" --episodes 500 \
    "${lossy[@]}" --json "$out.tmp" > /dev/null && mv "$out.tmp" "$out"; }
done
runs=()
for seed in $MAIN_SEEDS; do runs+=("$RUNS/dglide-teacher-s$seed"); done
"$glide" plot "${runs[@]}" --by-seed --out "$RUNS/learning-teacher.png"
echo "all teacher runs evaluated; python3 scripts/teacher_table.py $RUNS"

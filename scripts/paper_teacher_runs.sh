#!/usr/bin/env bash
# The taught paper-scenario runs of docs/training.md: each of $CONFIGS (default
# configs/dglide-scripted-teacher-3m.toml, D-GLIDE taught by the scripted pilot for 3M
# steps, dglide-scripted-teacher-floor-6m.toml, its weight then lowered to a floor, and
# dglide-scripted-teacher-floor-3m.toml, the same in 3M steps: the main job's)
# with seeds 1-3, each policy evaluated over 500 episodes on layouts disjoint from
# training, then the learning curves.
# Resumable: rerun after a crash or Ctrl-C (finished runs are skipped, interrupted
# ones continue). Two runs train side by side, one thread each.
#   scripts/paper_teacher_runs.sh; copy runs/paper-teacher/ to docs/results/paper-teacher/
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/runs.sh
JOBS=${JOBS:-2}
RUNS=${RUNS:-runs/paper-teacher}
SEEDS=${SEEDS-1 2 3}
CONFIGS=${CONFIGS-dglide-scripted-teacher-3m dglide-scripted-teacher-floor-6m dglide-scripted-teacher-floor-3m}
glide=$(glide_binary)
mkdir -p "$RUNS"
export -f train_and_eval
export glide RUNS
for c in $CONFIGS; do
  for seed in $SEEDS; do echo "$c-s$seed configs/$c.toml $seed"; done
done | xargs -P "$JOBS" -L 1 bash -c 'train_and_eval "$0" "$1" "$2"'
for c in $CONFIGS; do
  runs=()
  for seed in $SEEDS; do runs+=("$RUNS/$c-s$seed"); done
  "$glide" plot "${runs[@]}" --by-seed --out "$RUNS/learning-$c.png"
done
echo "all taught paper runs evaluated"

#!/usr/bin/env bash
# The teacher runs of docs/mission.md: the main runs of each of $MAIN (default:
# configs/mission/dglide-teacher-3m.toml, dglide-teacher-std0.5-3m.toml and
# dglide-teacher-lossy-3m.toml; 3M steps, seeds 1-3), then the ablations of
# configs/mission/teacher/ (1M steps each, seeds 1 and 2; each file one change), every
# policy evaluated over 500 episodes on layouts disjoint from training over perfect
# links, the main runs and the baselines also over the failing link (reports and
# broadcasts each dropped with probability 0.3 and delayed 2 steps). With DECAY=1, also
# the runs of configs/mission/dglide-teacher.toml (10M steps, the teacher's weight
# falling to 0 over the first 6M; seeds 1-3). Resumable: rerun after a crash or Ctrl-C
# (finished runs are skipped, interrupted ones continue). Two runs train side by side,
# one thread each.
#   scripts/teacher_runs.sh; copy runs/teacher/ to docs/results/teacher/, then python3 scripts/doc_tables.py
# ABLATIONS="c10 none" MAIN_SEEDS="1" MAIN="dglide-teacher-3m" narrow it; ABLATIONS="" or
# MAIN_SEEDS="" skips them.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/runs.sh
JOBS=${JOBS:-2}
RUNS=${RUNS:-runs/teacher}
ABLATIONS=${ABLATIONS-$(ls configs/mission/teacher | sed 's/\.toml$//')}
MAIN_SEEDS=${MAIN_SEEDS-1 2 3}
MAIN=${MAIN-dglide-teacher-3m dglide-teacher-std0.5-3m dglide-teacher-lossy-3m}
glide=$(glide_binary)
mkdir -p "$RUNS"
export -f train_and_eval
export glide RUNS
{
  for m in $MAIN; do
    for seed in $MAIN_SEEDS; do echo "$m-s$seed configs/mission/$m.toml $seed"; done
  done
  for a in $ABLATIONS; do
    for seed in 1 2; do echo "teacher-$a-s$seed configs/mission/teacher/$a.toml $seed"; done
  done
  if [ "${DECAY:-0}" = 1 ]; then
    for seed in 1 2 3; do echo "dglide-teacher-s$seed configs/mission/dglide-teacher.toml $seed"; done
  fi
} | xargs -P "$JOBS" -L 1 bash -c 'train_and_eval "$0" "$1" "$2"'

# The failing link, for the main runs and the baselines (written atomically).
lossy=(--report-drop 0.3 --broadcast-drop 0.3 --report-delay 2 --broadcast-delay 2)
for m in $MAIN; do
  for seed in $MAIN_SEEDS; do
    dir="$RUNS/$m-s$seed"
    out="$dir/eval-drop0.3-delay2.json"
    [ -f "$out" ] || { "$glide" eval --run "$dir" --policy "$dir/policy.glpf" --episodes 500 \
      "${lossy[@]}" --json "$out.tmp" > /dev/null && mv "$out.tmp" "$out"; }
  done
done
for p in planner scripted random; do
  out="$RUNS/baseline-$p.json"
  [ -f "$out" ] || { "$glide" eval --preset paper-mission --policy "$p" --episodes 500 \
    --json "$out.tmp" > /dev/null && mv "$out.tmp" "$out"; }
  out="$RUNS/baseline-$p-drop0.3-delay2.json"
  [ -f "$out" ] || { "$glide" eval --preset paper-mission --policy "$p" --episodes 500 \
    "${lossy[@]}" --json "$out.tmp" > /dev/null && mv "$out.tmp" "$out"; }
done
for m in $MAIN; do
  runs=()
  for seed in $MAIN_SEEDS; do runs+=("$RUNS/$m-s$seed"); done
  if [ ${#runs[@]} -gt 0 ]; then
    "$glide" plot "${runs[@]}" --by-seed --out "$RUNS/learning-$m.png"
  fi
done
echo "all teacher runs evaluated; python3 scripts/doc_tables.py writes docs/mission.md's tables from docs/results/teacher/"

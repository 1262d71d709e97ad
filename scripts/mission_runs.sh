#!/usr/bin/env bash
# The mission runs of docs/mission.md: D-GLIDE (shared actor) on the paper
# mission with the default exploration noise (configs/mission/dglide.toml), then
# D-GLIDE and C-GLIDE with quiet exploration (*-quiet.toml: return to base,
# batteries, cylinder threat, 4/4/4, 3M steps), D-GLIDE also trained over lossy
# links (30% drops, 2 steps of delay on both), seeds 1-2; every policy and the baselines evaluated
# over 500 episodes on layouts disjoint from training, and the D-GLIDE policies
# also at report and broadcast drop rates 0, 10%, 30% and delays 0, 2 steps.
# Resumable: rerun after a crash or Ctrl-C. Two runs train side by side, in the
# order of RUNLIST (config:seed; default all six, seed 1 of each first).
#   scripts/mission_runs.sh            then: python3 scripts/mission_table.py runs/mission
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/runs.sh
JOBS=${JOBS:-2}
SEEDS=${SEEDS:-1 2}
RUNS=${RUNS:-runs/mission}
glide=$(glide_binary)
mkdir -p "$RUNS"
export -f train_and_eval
export glide RUNS
RUNLIST=${RUNLIST:-dglide:1 dglide:2 dglide-quiet:1 cglide-quiet:1 dglide-lossy-quiet:1 dglide-quiet:2 cglide-quiet:2 dglide-lossy-quiet:2}
for run in $RUNLIST; do
  a=${run%%:*} seed=${run##*:}
  echo "mission-$a-s$seed configs/mission/$a.toml $seed"
done | xargs -P "$JOBS" -L 1 bash -c 'train_and_eval "$0" "$1" "$2"'

# The baselines, on the same layouts (written last, atomically).
for p in planner scripted random; do
  out="$RUNS/baseline-$p.json"
  [ -f "$out" ] || { "$glide" eval --preset paper-mission --policy "$p" --episodes 500 \
    --json "$out.tmp" > /dev/null && mv "$out.tmp" "$out"; }
done

# The link grid: each D-GLIDE policy at drops 0/10/30% and delays 0/2 (both links).
for a in dglide dglide-quiet dglide-lossy-quiet; do
  for seed in $SEEDS; do
    dir="$RUNS/mission-$a-s$seed"
    [ -f "$dir/eval.json" ] || continue
    for drop in 0 0.1 0.3; do
      for delay in 0 2; do
        out="$dir/eval-drop$drop-delay$delay.json"
        [ -f "$out" ] && continue
        "$glide" eval --run "$dir" --policy "$dir/policy.glpf" --episodes 500 \
          --report-drop "$drop" --broadcast-drop "$drop" \
          --report-delay "$delay" --broadcast-delay "$delay" \
          --json "$out.tmp" > /dev/null && mv "$out.tmp" "$out"
      done
    done
  done
done
runs=()
for a in dglide dglide-quiet cglide-quiet dglide-lossy-quiet; do
  for seed in $SEEDS; do [ -f "$RUNS/mission-$a-s$seed/eval.json" ] && runs+=("$RUNS/mission-$a-s$seed"); done
done
"$glide" plot "${runs[@]}" --by-seed --out "$RUNS/learning-mission.png"
echo "all mission runs evaluated; python3 scripts/mission_table.py $RUNS"

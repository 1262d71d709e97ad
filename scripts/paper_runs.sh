#!/usr/bin/env bash
# The 25M-step runs of docs/training.md: C-GLIDE and D-GLIDE with the default
# configuration (configs/cglide-25m.toml, configs/dglide-25m.toml), seeds 1-3, on
# the paper's 4/4/4 scenario; each evaluated over 500 episodes on layouts disjoint
# from training; then the learning curves with the seeds' spread. Resumable: rerun
# after a crash or Ctrl-C. Two runs train side by side (JOBS=2), one thread each.
#   scripts/paper_runs.sh [cglide|dglide ...]
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/runs.sh
JOBS=${JOBS:-2}
SEEDS=${SEEDS:-1 2 3}
RUNS=${RUNS:-runs}
glide=$(glide_binary)
algs=("$@")
[ ${#algs[@]} -gt 0 ] || algs=(dglide cglide)
mkdir -p "$RUNS"
export -f train_and_eval
export glide RUNS
for a in "${algs[@]}"; do
  for seed in $SEEDS; do echo "$a-25m-s$seed configs/$a-25m.toml $seed"; done
done | xargs -P "$JOBS" -L 1 bash -c 'train_and_eval "$0" "$1" "$2"'
runs=()
for a in "${algs[@]}"; do for seed in $SEEDS; do runs+=("$RUNS/$a-25m-s$seed"); done; done
"$glide" plot "${runs[@]}" --by-seed --out "$RUNS/learning-25m.png"

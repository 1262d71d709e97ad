#!/usr/bin/env bash
# The D-GLIDE ablations of docs/training.md: every config in configs/ablations/
# (or those named as arguments) trained with seeds 1 and 2, then evaluated over
# 500 episodes on layouts disjoint from training. Resumable: rerun after a crash
# or Ctrl-C and finished runs are skipped, interrupted ones continue.
#   JOBS=2 SEEDS="1 2" scripts/ablations.sh [setting ...]; then scripts/ablation_table.py
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/runs.sh
JOBS=${JOBS:-2}
SEEDS=${SEEDS:-1 2}
RUNS=${RUNS:-runs}
glide=$(glide_binary)
settings=("$@")
[ ${#settings[@]} -gt 0 ] || settings=($(ls configs/ablations | sed 's/\.toml$//'))
mkdir -p "$RUNS"
export -f train_and_eval
export glide RUNS
for s in "${settings[@]}"; do
  for seed in $SEEDS; do echo "abl-$s-s$seed configs/ablations/$s.toml $seed"; done
done | xargs -P "$JOBS" -L 1 bash -c 'train_and_eval "$0" "$1" "$2"'

#!/usr/bin/env bash
# The D-GLIDE ablations of docs/training.md: every config in configs/ablations/
# (or those named as arguments) trained with seeds 1 and 2, then evaluated over
# 500 episodes on layouts disjoint from training. Resumable: rerun after a crash
# or Ctrl-C and finished runs are skipped, interrupted ones continue.
#   JOBS=2 SEEDS="1 2" scripts/ablations.sh [setting ...]
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-2}
SEEDS=${SEEDS:-1 2}
RUNS=${RUNS:-runs}
# GLIDE=<binary> runs a fixed build (e.g. a copy, while the tree changes).
if [ -z "${GLIDE:-}" ]; then
  cargo build --release -p glide-trainer --bin glide
  glide=target/release/glide
else
  glide=$GLIDE
fi
settings=("$@")
[ ${#settings[@]} -gt 0 ] || settings=($(ls configs/ablations | sed 's/\.toml$//'))
jobs=()
for s in "${settings[@]}"; do
  for seed in $SEEDS; do jobs+=("$s $seed"); done
done
one() {
  local s=$1 seed=$2 name="abl-$1-s$2"
  local dir="$RUNS/$name"
  if [ ! -f "$dir/eval.json" ]; then
    local resume=""
    [ -f "$dir/checkpoint.bin" ] && resume="--resume"
    # A directory without a checkpoint holds nothing to keep: start over.
    [ -z "$resume" ] && rm -rf "$dir"
    "$glide" train --config "configs/ablations/$s.toml" --name "$name" --seed "$seed" \
      --threads 1 --runs-dir "$RUNS" --quiet $resume > "$RUNS/$name.log" 2>&1
    "$glide" eval --policy "$dir/policy.glpf" --run "$dir" --episodes 500 \
      --json "$dir/eval.json.tmp" >> "$RUNS/$name.log" 2>&1
    mv "$dir/eval.json.tmp" "$dir/eval.json"
  fi
  echo "done $name"
}
export -f one
export glide RUNS
mkdir -p "$RUNS"
printf '%s\n' "${jobs[@]}" | xargs -P "$JOBS" -L 1 bash -c 'one $0 $1'

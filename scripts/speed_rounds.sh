#!/usr/bin/env bash
# The side-by-side speed rounds of docs/training.md ("Speed"): on one code path of this
# CPU, $ROUNDS interleaved rounds of: the GEMM probe; glide bench-train on C-GLIDE,
# D-GLIDE with an actor per UAV, and D-GLIDE with a shared actor; the RLtools anchor's C
# and D; the Stable-Baselines3 anchor's C and D; the probe again. One line per
# measurement, "RESULT <round> <what> <json>", on stdout; then
# `python3 scripts/speed_table.py LOG` gives the medians.
#   ISA=avx2|avx512 (the path: GLIDE_ISA, OPENBLAS_CORETYPE=Haswell|SkylakeX, and for
#     torch on the AVX2 path ATEN_CPU_CAPABILITY=avx2)
#   RLTOOLS: the RLtools anchor directory, built (../shared/anchors/rltools/README.md)
#   SB3: the Stable-Baselines3 anchor directory (../shared/anchors/sb3)
#   PY: a Python with numpy, torch, stable-baselines3 and gymnasium
#   GLIDE: the glide binary (default: a fresh release build)
# Measure with nothing else running: this prints the CPU, and each anchor reports CPU
# contention.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/runs.sh
ISA=${ISA:?ISA=avx2 or avx512}
ROUNDS=${ROUNDS:-3}
RLTOOLS=${RLTOOLS:?the built RLtools anchor directory}
SB3=${SB3:?the Stable-Baselines3 anchor directory}
PY=${PY:?a python with numpy, torch and stable-baselines3}
glide=$(glide_binary)
case $ISA in
  avx2) core=Haswell; torch_env=(ATEN_CPU_CAPABILITY=avx2 MKL_ENABLE_INSTRUCTIONS=AVX2) ;;
  avx512) core=SkylakeX; torch_env=() ;;
  *) echo "ISA must be avx2 or avx512, not $ISA" >&2; exit 2 ;;
esac
flags=$(grep -m1 '^flags' /proc/cpuinfo || true)
has512=no; [[ $flags == *avx512f* ]] && has512=yes
echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | xargs), $(nproc) cores, avx512f: $has512; path $ISA"
result() { echo "RESULT $1 $2 $3"; }
probe() { OPENBLAS_CORETYPE=$core OPENBLAS_NUM_THREADS=2 "$PY" scripts/gemm_probe.py; }
bench_glide() {
  GLIDE_ISA=$ISA "$glide" bench-train --architecture "$1" --updates 5 |
    awk '/training throughput/ {sps=$3; g=$(NF-1)} /per update of/ {for(i=1;i<=NF;i++) if($i=="update") u=$(i+1)}
         END {printf "{\"sps\": %s, \"update_s\": %s, \"update_gflops\": %s}\n", sps, u, g}'
}
for r in $(seq "$ROUNDS"); do
  result "$r" probe-before "$(probe)"
  for arch in cglide dglide dglide-shared; do result "$r" "glide-$arch" "$(bench_glide $arch)"; done
  for v in "" _D; do
    result "$r" "rltools${v:-_C}" "$(cd "$RLTOOLS" && OPENBLAS_CORETYPE=$core OPENBLAS_NUM_THREADS=2 \
      ./bench_openblas_fastmath$v --iters 10 --warmup 1 --threads 2 | tail -n 1)"
  done
  for v in C D; do
    result "$r" "sb3_$v" "$(cd "$SB3" && env ${torch_env[@]+"${torch_env[@]}"} "$PY" bench.py \
      --variant $v --vec dummy --threads 2 --iters 10 | tail -n 1)"
  done
  result "$r" probe-after "$(probe)"
done

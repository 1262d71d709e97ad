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
ISA=${ISA:?ISA=avx2 or avx512}
ROUNDS=${ROUNDS:-3}
RLTOOLS=${RLTOOLS:?the built RLtools anchor directory}
SB3=${SB3:?the Stable-Baselines3 anchor directory}
PY=${PY:?a python with numpy, torch and stable-baselines3}
case $ISA in
  avx2) core=Haswell; torch_env=(ATEN_CPU_CAPABILITY=avx2 MKL_ENABLE_INSTRUCTIONS=AVX2) ;;
  avx512) core=SkylakeX; torch_env=() ;;
  *) echo "ISA must be avx2 or avx512, not $ISA" >&2; exit 2 ;;
esac
flags=$(grep -m1 '^flags' /proc/cpuinfo || true)
has512=no; [[ $flags == *avx512f* ]] && has512=yes
if [ "$ISA" = avx512 ] && [ "$has512" = no ]; then
  echo "this CPU has no AVX-512 (no avx512f in /proc/cpuinfo): run ISA=avx2" >&2; exit 2
fi
# The caller's relative paths, made absolute before moving to the repository.
RLTOOLS=$(cd "$RLTOOLS" && pwd); SB3=$(cd "$SB3" && pwd)
if [[ $PY == */* ]]; then PY="$(cd "$(dirname "$PY")" && pwd)/$(basename "$PY")"; fi
if [[ ${GLIDE:-} == */* ]]; then GLIDE="$(cd "$(dirname "$GLIDE")" && pwd)/$(basename "$GLIDE")"; fi
cd "$(dirname "$0")/.."
. scripts/lib/runs.sh
glide=$(glide_binary)
echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | xargs), $(nproc) cores, avx512f: $has512; path $ISA"
# measure ROUND NAME COMMAND...: one line "RESULT ROUND NAME JSON", or stop, saying
# what failed (a failed run must not leave a gap that the medians skip).
measure() {
  local round=$1 name=$2 out
  shift 2
  if ! out=$("$@") || ! [[ $out =~ \"(sps|probe_gflops)\":\ [0-9] ]]; then
    echo "speed_rounds: $name in round $round failed or printed no figure: ${out:-nothing}" >&2
    exit 1
  fi
  echo "RESULT $round $name $out"
}
probe() { OPENBLAS_CORETYPE=$core OPENBLAS_NUM_THREADS=2 "$PY" scripts/gemm_probe.py; }
bench_glide() {
  GLIDE_ISA=$ISA "$glide" bench-train --architecture "$1" --updates 5 |
    awk '/training throughput/ {sps=$3; g=$(NF-1)}
         /per update of/ {for(i=1;i<NF;i++) if($i=="update" && $(i+2)=="s,") u=$(i+1)}
         END {printf "{\"sps\": %s, \"update_s\": %s, \"update_gflops\": %s}\n", sps, u, g}'
}
rltools() {
  (cd "$RLTOOLS" && OPENBLAS_CORETYPE=$core OPENBLAS_NUM_THREADS=2 \
    "./bench_openblas_fastmath$1" --iters 10 --warmup 1 --threads 2 | tail -n 1)
}
sb3() {
  (cd "$SB3" && env ${torch_env[@]+"${torch_env[@]}"} "$PY" bench.py \
    --variant "$1" --vec dummy --threads 2 --iters 10 | tail -n 1)
}
for r in $(seq "$ROUNDS"); do
  measure "$r" probe-before probe
  for arch in cglide dglide dglide-shared; do measure "$r" "glide-$arch" bench_glide $arch; done
  measure "$r" rltools_C rltools ""
  measure "$r" rltools_D rltools _D
  measure "$r" sb3_C sb3 C
  measure "$r" sb3_D sb3 D
  measure "$r" probe-after probe
done

#!/usr/bin/env bash
# Issue 16's GPU measurements in one call, most wanted first: `bash .device/run.sh bash bench/gpu_session.sh COMMIT
# [SECONDS]` with carry [".cache-cuda", ".cache-mjw", ".whl", ".device/run.sh"] (the caches: bench/cuda_cache.py
# for our variants and for MuJoCo Warp, so the call measures instead of compiling; .whl: MuJoCo Warp's wheels).
# gpu_fused.sh (about half the call), then the variant fastest at 4096 envs against MuJoCo Warp (gpu_versus.sh),
# then its Nsight Compute summary (gpu_ncu.sh), then the pipeline's per-stage profile at 4096 envs. Under $OUT: fused.txt (every variant's bench lines), the compare
# results JSON, ncu.csv and stalls.csv; session.log is stdout.
set -uo pipefail
commit=${1:?usage: gpu_session.sh COMMIT [SECONDS]}
seconds=${2:-570}
out=${OUT:-/tmp/out}
mkdir -p "$out"
deadline=$((SECONDS + seconds))
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
source bench/gpu_cache.sh
{
  rm -rf /tmp/fused && mkdir -p /tmp/fused
  OUT=/tmp/fused bash bench/gpu_fused.sh $((seconds * 45 / 100))
  cat /tmp/fused/*.txt > "$out/fused.txt" 2>/dev/null
  flags=$(cat /tmp/fused/best 2>/dev/null || echo "--fused --lanes 8")
  left=$((deadline - SECONDS))
  OUT=/tmp/versus bash bench/gpu_versus.sh "$commit" "$flags" $((left * 55 / 100))
  cp /tmp/versus/*.json "$out/" 2>/dev/null
  left=$((deadline - SECONDS - 5))
  case "$flags" in
    *--fused*) [ "$left" -gt 40 ] && OUT=/tmp/ncu bash bench/gpu_ncu.sh "$flags" 4096 $((left / 2)) \
                 && cp /tmp/ncu/ncu.csv /tmp/ncu/stalls.csv "$out/" 2>/dev/null ;;
    *) echo "the pipeline was fastest: no fused kernel to profile" ;;
  esac
  left=$((deadline - SECONDS - 5))  # where the pipeline's time goes, stage by stage, at 4096 envs
  [ "$left" -gt 30 ] && timeout "$left" python3 train.py bench physics --device cuda --envs 4096 --contacts --seconds 1 --profile
} 2>&1 | tee "$out/session.log"

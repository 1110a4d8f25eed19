#!/usr/bin/env bash
# The fused control step against the pipeline's launches on one GPU, in one call: `bash .device/run.sh bash
# bench/gpu_fused.sh [SECONDS]` (no carry beyond .device/run.sh). Humanoid standing on flat ground, contacts on,
# h = 1/240 s, 1 to 16384 envs: the pipeline, the fused kernel with a thread per env, and with a warp per env
# (--lanes 32). Writes $OUT/pipeline.txt, $OUT/fused.txt and $OUT/lanes32.txt (a bench JSON line per env count),
# a table to stdout.
set -uo pipefail
seconds=${1:-300}
out=${OUT:-/tmp/out}
mkdir -p "$out"
export PYTHONPATH="$PWD:$PYTHONPATH"
nvidia-smi --query-gpu=name,memory.total,clocks.sm --format=csv | tee "$out/gpu.txt"
# one bench per env count, so that a call cut short keeps the rows it finished; the first of each variant compiles
for variant in pipeline fused lanes32; do
  case $variant in pipeline) flag= ;; fused) flag=--fused ;; lanes32) flag="--fused --lanes 32" ;; esac
  limit=$((seconds / 5))  # the first compiles the variant's kernels
  for envs in 1 64 1024 4096 16384; do
    timeout "$limit" python3 train.py bench physics --device cuda --envs "$envs" --contacts --seconds 1 $flag \
      --json | grep '^{' | tee -a "$out/$variant.txt" | python3 -c "
import json, sys
for run in json.loads(sys.stdin.read())['runs'].values():
    print(sys.argv[1], run['envs'], round(run['env_substeps_per_s']), 'substeps/s', run['contacts_per_env'], 'contacts')" "$variant"
    limit=$((seconds / 20))
  done
done

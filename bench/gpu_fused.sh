#!/usr/bin/env bash
# The fused control step against the pipeline's launches on one GPU, in one call: `bash .device/run.sh bash
# bench/gpu_fused.sh [SECONDS]` (no carry beyond .device/run.sh). Humanoid standing on flat ground, contacts on,
# h = 1/240 s, 1 to 16384 envs. Writes $OUT/pipeline.txt and $OUT/fused.txt (bench JSON), a table to stdout.
set -uo pipefail
seconds=${1:-300}
out=${OUT:-/tmp/out}
mkdir -p "$out"
export PYTHONPATH="$PWD:$PYTHONPATH"
nvidia-smi --query-gpu=name,memory.total,clocks.sm --format=csv | tee "$out/gpu.txt"
for variant in pipeline fused; do
  flag=$([ "$variant" = fused ] && echo --fused)
  timeout $((seconds / 2)) python3 train.py bench physics --device cuda --envs 1 64 1024 4096 16384 --contacts \
    --seconds 1 $flag --json | grep '^{' > "$out/$variant.txt"
  python3 -c "
import json, sys
for run in json.loads(open(sys.argv[1]).read())['runs'].values():
    print(sys.argv[2], run['envs'], round(run['env_substeps_per_s']), 'substeps/s', run['contacts_per_env'], 'contacts')" \
    "$out/$variant.txt" "$variant"
done

#!/usr/bin/env bash
# One GPU call's measurements, run as `bash .device/run.sh bash bench/gpu_window.sh COMMIT` with carry
# [".whl", ".before", ".device/run.sh"] (.whl: MuJoCo Warp's wheels, bench/mujoco_warp.py says which;
# .before: `git archive 50fd47a | tar -x -C .before`). Writes everything under $OUT:
#   compare.json   ours now and before against MuJoCo Warp, 1-16384 envs, contacts off and on
#   profile_*.txt  the per-stage profile at 4096 envs, standing and fallen
#   train.log, metrics.jsonl   training throughput at 4096 envs (train's own log)
set -uo pipefail
commit=${1:?usage: gpu_window.sh COMMIT}
out=${OUT:-/tmp/out}
mkdir -p "$out"
python3 -m pip install -q --no-index --no-deps --target /tmp/site .whl/*.whl
export PYTHONPATH="$PWD:$PYTHONPATH"
nvidia-smi --query-gpu=name,memory.total,clocks.sm --format=csv | tee "$out/gpu.txt"

# The kernel cache first: one small bench compiles every physics kernel of this tree.
python3 train.py bench physics --device cuda --envs 64 --contacts --seconds 0.2 > /dev/null

timeout 330 python3 -m bench.compare --engines warp-regail mujoco_warp warp-regail-before \
  --before .before --before-commit 50fd47a --commit "$commit" \
  --envs 1 64 1024 4096 16384 --contacts off on --seconds 1 --timeout 150 --budget 310
cp bench/results/*.json "$out/" 2>/dev/null

for state in standing fallen; do
  timeout 40 python3 train.py bench physics --device cuda --envs 4096 --contacts --profile \
    --state "$state" --json > "$out/profile_$state.txt"
  grep -v '^{' "$out/profile_$state.txt" | tail -n 12
done

timeout -s INT 150 python3 train.py train --device cuda --envs 4096 --run-dir runs/gpu --no-usd \
  > "$out/train.log" 2>&1
cp runs/gpu/metrics.jsonl runs/gpu/config.yaml "$out/" 2>/dev/null
grep -iE "samples/s|simulation|learner" "$out/train.log" | tail -n 5

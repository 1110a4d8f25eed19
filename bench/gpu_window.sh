#!/usr/bin/env bash
# One GPU call's measurements, run as `bash .device/run.sh bash bench/gpu_window.sh COMMIT SECONDS` with carry
# [".whl", ".before", ".device/run.sh"] (.whl: MuJoCo Warp's wheels, bench/mujoco_warp.py says which;
# .before: `git archive 50fd47a | tar -x -C .before`). Most wanted first, as the call may be cut short.
# Writes under $OUT: train.log and metrics.jsonl (training throughput at 4096 envs, train's own log;
# it also fills the kernel cache), the compare results JSON (ours now and before against MuJoCo Warp,
# contacts on first), profile_standing.txt and profile_fallen.txt (per-stage time at 4096 envs).
set -uo pipefail
commit=${1:?usage: gpu_window.sh COMMIT [SECONDS]}
seconds=${2:-420}  # what the call may take: a quarter trains, half compares, the rest profiles
out=${OUT:-/tmp/out}
mkdir -p "$out"
python3 -m pip install -q --no-index --no-deps --target /tmp/site .whl/*.whl
export PYTHONPATH="$PWD:$PYTHONPATH"
nvidia-smi --query-gpu=name,memory.total,clocks.sm --format=csv | tee "$out/gpu.txt"

timeout -s INT $((seconds / 4)) python3 train.py train --device cuda --envs 4096 --run-dir runs/gpu --no-usd \
  > "$out/train.log" 2>&1
cp runs/gpu/metrics.jsonl runs/gpu/config.yaml "$out/" 2>/dev/null
python3 - "$out/metrics.jsonl" <<'PY'
import json, sys
for row in map(json.loads, open(sys.argv[1])):
    print({k: round(row[k], 3) for k in ("iteration", "samples_per_s", "simulation_s", "learner_s", "episode_seconds") if k in row})
PY

timeout $((seconds / 2 + 10)) python3 -m bench.compare --engines warp-regail mujoco_warp warp-regail-before \
  --before .before --before-commit 50fd47a --commit "$commit" \
  --envs 1 64 1024 4096 16384 --contacts on off --seconds 1 --timeout $((seconds / 5)) --budget $((seconds / 2))

for state in standing fallen; do
  timeout $((seconds / 14)) python3 train.py bench physics --device cuda --envs 4096 --contacts --profile \
    --state "$state" --json > "$out/profile_$state.txt"
  grep -v '^{' "$out/profile_$state.txt" | tail -n 12
done

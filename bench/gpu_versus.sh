#!/usr/bin/env bash
# Ours in one mode against MuJoCo Warp on one GPU, in one call: `bash .device/run.sh bash bench/gpu_versus.sh
# COMMIT "FLAGS" [SECONDS]` with carry [".whl", ".cache-cuda", ".cache-mjw", ".device/run.sh"] (.whl: MuJoCo Warp's wheels, bench/mujoco_warp.py
# says which). FLAGS are the bench flags of our rows (e.g. "--fused --lanes 32", the best of gpu_fused.sh). Our
# humanoid and MuJoCo Warp's on the same MJCF, h = 1/240 s, flat-ground contacts, 1 to 16384 envs; writes the
# results JSON under $OUT (bench/compare.py), a table last.
set -uo pipefail
commit=${1:?usage: gpu_versus.sh COMMIT FLAGS [SECONDS]}
flags=${2-}
seconds=${3:-420}
out=${OUT:-/tmp/out}
mkdir -p "$out"
python3 -m pip install -q --no-index --no-deps --target /tmp/site .whl/*.whl
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
source bench/gpu_cache.sh  # with carry .cache-cuda / .cache-mjw: kernels compiled ahead (bench/cuda_cache.py)
nvidia-smi --query-gpu=name,memory.total,clocks.sm --format=csv | tee "$out/gpu.txt"
timeout "$seconds" python3 -m bench.compare --engines warp-regail mujoco_warp --flags="$flags" --commit "$commit" \
  --envs 1 64 1024 4096 16384 --contacts on --seconds 1 --timeout $((seconds / 2 - 5)) --budget $((seconds - 10))

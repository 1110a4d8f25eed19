#!/usr/bin/env bash
# Ours in one mode against MuJoCo Warp on one GPU, in one call: `bash .device/run.sh bash bench/gpu_versus.sh
# COMMIT "FLAGS" [SECONDS]` with carry [".whl", ".cache-cuda", ".cache-mjw", ".device/run.sh"] (.whl: MuJoCo Warp's wheels, bench/mujoco_warp.py
# says which). FLAGS are the bench flags of our rows (e.g. "--fused --lanes 32", the best of gpu_fused.sh). Our
# humanoid and MuJoCo Warp's on the same MJCF, h = 1/240 s, flat-ground contacts, 1 to 16384 envs; writes the
# results JSON under $OUT (bench/compare.py), a table last. CONTACTS (default "on"): "off on" also times both
# engines without contacts; BEFORE=COMMIT adds the rows of that commit's code in .before (carry it: `git archive
# COMMIT | tar -x -C .before`, or gpu_prepare.sh's BEFORE), in the same call, for a before/after on one card.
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
read -ra contacts <<< "${CONTACTS:-on}"
engines=(warp-regail ${BEFORE:+warp-regail-before} mujoco_warp)  # ours first: a call cut short keeps the before/after
timeout "$seconds" python3 -m bench.compare --engines "${engines[@]}" --flags="$flags" --commit "$commit" \
  ${BEFORE:+--before .before --before-commit "$BEFORE"} --envs 1 64 1024 4096 16384 --contacts "${contacts[@]}" \
  --seconds 1 --timeout $((seconds / ${#engines[@]} - 5)) --budget $((seconds - 10))

#!/usr/bin/env bash
# The test suite's cuda cases in one GPU call, run as `bash .device/run.sh bash bench/gpu_tests.sh [SECONDS] [PYTEST ARGS]`
# with carry [".whl-suite", ".device/run.sh"] (.whl-suite: the wheels the GPU image lacks: mujoco and mujoco-core,
# the physics oracle, pytest, pluggy, iniconfig, packaging and usd-core). Writes under $OUT: tests.log (pytest's report as it
# runs, so a call cut short still brings back what passed) and cuda.xml (JUnit, once pytest ends).
set -uo pipefail
seconds=${1:-540}
shift || true
out=${OUT:-/tmp/out}
mkdir -p "$out"
python3 -m pip install -q --no-index --no-deps --target /tmp/site .whl-suite/*.whl
nvidia-smi --query-gpu=name,memory.total --format=csv | tee "$out/gpu.txt"
# the repository's own package, not run.sh's installed copy: pytest imports warp_regail from the root like CI does
export PYTHONPATH="$PWD:$PYTHONPATH"
source bench/gpu_cache.sh  # with carry .cache-cuda: the simulator's kernels compiled ahead
timeout -s INT "$seconds" python3 -m pytest -q -rfE -k cuda -p no:cacheprovider --durations=15 \
  --junitxml "$out/cuda.xml" "$@" tests 2>&1 | tee "$out/tests.log"

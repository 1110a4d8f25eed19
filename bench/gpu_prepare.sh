#!/usr/bin/env bash
# What the GPU scripts (bench/gpu_*.sh) need, made on a machine without a GPU, in the project root:
#     bash bench/gpu_prepare.sh DEVICE_WARP [WARP_VERSION]
# DEVICE_WARP: the device tool's Warp stager (it splits Warp's wheel into .device/ parts and writes .device/run.sh);
# WARP_VERSION: the GPU machine's (default 1.19.0). Then, all ignored by git: .whl (MuJoCo Warp's wheels, for
# gpu_versus/gpu_window), .whl-suite (the test suite's, for gpu_tests), .cache-cuda (our CUDA kernels compiled ahead
# with that Warp: the bench variants of gpu_fused.sh and the training env of gpu_segment.sh) and .cache-mjw (MuJoCo
# Warp's), so a call measures instead of compiling; with BEFORE=COMMIT also .before, that commit's code for the
# before rows of gpu_window.sh. Rebuild .cache-cuda after any kernel change: a changed module compiles on the GPU.
set -euo pipefail
tool=${1:?usage: bash bench/gpu_prepare.sh DEVICE_WARP [WARP_VERSION]}
version=${2:-1.19.0}
if [ ! -d .git ]; then echo "gpu_prepare: run me in the project root" >&2; exit 2; fi
"$tool" "$version"
# A staging call carries the tree and one part, at most 64 MiB: parts smaller than the stager's where the tree has grown
tree=$(git ls-files -z | xargs -0 du -cb | tail -n 1 | cut -f1)
part=$(( (64 << 20) - tree - (1 << 20) ))
if [ "$part" -lt $((50 << 20)) ] && ls .device/wheels/warp_lang-*.whl >/dev/null 2>&1; then
  rm -f .device/warp-part-*
  (cd .device && split -b "$part" -d wheels/warp_lang-*.whl warp-part-)
  echo "gpu_prepare: Warp staged in $(ls .device/warp-part-* | wc -l) parts of at most $((part >> 20)) MiB (the tree is $((tree >> 20)) MiB)"
fi
for ignored in /.whl/ /.whl-suite/ /.cache-cuda/ /.cache-mjw/ /.before/ /gpu_runs/; do
  grep -qx "$ignored" .git/info/exclude || echo "$ignored" >> .git/info/exclude
done
# cp312 wheels for the GPU machine's Python; one version of each, as its pip installs them all with --no-deps
download=(python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp
          --platform manylinux_2_28_x86_64 --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 --platform any)
mujoco=(mujoco==4.1.0 mujoco-core==4.1.0)
# .whl also holds pytest's, so that one call can run gpu_versus.sh and then the suite's tests that need no usd-core
"${download[@]}" -d .whl "${mujoco[@]}" mujoco-studio==4.1.0 mujoco-studio-wasm==4.1.0 mujoco-warp==4.1.0 glfw pyopengl websockets \
  pytest pluggy iniconfig packaging
"${download[@]}" -d .whl-suite "${mujoco[@]}" pytest pluggy iniconfig packaging usd-core
# the GPU machine's Warp and MuJoCo Warp for this machine's Python: module names hash their sources per Warp version
warp=/tmp/gpu-prepare-warp-$version mjw=/tmp/gpu-prepare-mujoco-warp
rm -rf "$warp" "$mjw" .cache-cuda .cache-mjw
python3 -m zipfile -e .device/wheels/warp_lang-"$version"-*.whl "$warp"
python -m pip install -q --no-deps --target "$mjw" "${mujoco[@]}" mujoco-warp==4.1.0
variants=(--variant= --variant=--fused "--variant=--fused --lanes 8" "--variant=--fused --lanes 32"
          "--variant=--fused --env-minor" "--variant=--fused --lanes 8 --max-registers 128"
          "--variant=--fused --lanes 8 --max-registers 168")
OMP_NUM_THREADS=1 PYTHONPATH="$warp:$PWD" python -m bench.cuda_cache --out .cache-cuda "${variants[@]}" \
  --train configs/humanoid_walk.yaml > /tmp/gpu-prepare-cuda.log 2>&1 &
OMP_NUM_THREADS=1 PYTHONPATH="$mjw:$warp:$PWD" python -m bench.cuda_cache --out .cache-mjw --mujoco-warp \
  > /tmp/gpu-prepare-mjw.log 2>&1 &
wait -n && wait -n || { echo "gpu_prepare: a kernel cache failed (/tmp/gpu-prepare-*.log)" >&2; exit 1; }
find .cache-cuda .cache-mjw -name "*.cu" -delete  # the sources: the GPU loads the CUBIN
if [ -n "${BEFORE:-}" ]; then
  rm -rf .before && mkdir .before
  git archive "$BEFORE" setup.py train.py warp_regail kernels characters configs bench | tar -x -C .before
fi
du -sh .whl .whl-suite .cache-cuda .cache-mjw ${BEFORE:+.before}

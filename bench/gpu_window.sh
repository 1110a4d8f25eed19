#!/usr/bin/env bash
# One GPU call's measurements, run as `bash .device/run.sh bash bench/gpu_window.sh COMMIT [SECONDS]` with carry
# [".whl", ".before", ".device/run.sh"] (.whl: MuJoCo Warp's wheels, bench/mujoco_warp.py says which;
# .before: `git archive 50fd47a | tar -x -C .before`). Most wanted first, as the call may be cut short.
# Writes under $OUT: pgs.txt (standing and fallen: the PGS one thread vs a block per env, env-major vs env-minor
# arrays; first, as it also fills the kernel cache), the compare results JSON (ours
# now and before against MuJoCo Warp, contacts on), fused.txt (the fused control step, standing), profile_standing.txt and profile_fallen.txt (per-stage
# time at 4096 envs), step_profile.txt (where a training env step's time goes). Training throughput is
# gpu_segment.sh's, whose checkpoints come back too.
# QUICK=1 times only the default PGS (block, env-major), compares without commit 50fd47a and profiles standing only.
set -uo pipefail
commit=${1:?usage: gpu_window.sh COMMIT [SECONDS]}
seconds=${2:-560}  # what the call may take: a sixth per engine compared, the rest times the PGS and profiles
out=${OUT:-/tmp/out}
mkdir -p "$out"
python3 -m pip install -q --no-index --no-deps --target /tmp/site .whl/*.whl
export PYTHONPATH="$PWD:$PYTHONPATH"
source bench/gpu_cache.sh  # with carry .cache-cuda / .cache-mjw: kernels compiled ahead (bench/cuda_cache.py)
nvidia-smi --query-gpu=name,memory.total,clocks.sm --format=csv | tee "$out/gpu.txt"

summary="
import json, sys
for run in json.loads(sys.stdin.read())['runs'].values():
    print('fused' if run.get('fused') else run['pgs'], 'env-minor' if run['env_minor'] else 'env-major', run['state'],
          run['envs'], round(run['env_substeps_per_s']), 'substeps/s', run['contacts_per_env'], 'contacts')"
limit=$((seconds / 7 > 120 ? seconds / 7 : 120))  # the first run compiles every kernel, however short the call
variants=("--pgs block" "--pgs block --env-minor" "--pgs thread")
[ "${QUICK:-0}" = 1 ] && variants=("--pgs block")  # QUICK=1: the CUDA default alone, for a call with little device time
for variant in "${variants[@]}"; do
  for state in standing fallen; do
    timeout "$limit" python3 train.py bench physics --device cuda --envs 1024 4096 16384 --state "$state" --contacts \
      --seconds 1 $variant --json | grep '^{' | tee -a "$out/pgs.txt" | python3 -c "$summary"
    limit=$((seconds / 14 > 30 ? seconds / 14 : 30))  # 1024, 4096 and 16384 envs, each captured and timed for 1 s
  done
done

# ours in the faster memory order of the standing runs at 4096 envs above
order=$(python3 - "$out/pgs.txt" <<'PY'
import json, sys
runs = [run for line in open(sys.argv[1]) for run in json.loads(line)["runs"].values()
        if run["envs"] == 4096 and run["state"] == "standing" and run["pgs"] == "block"]
print("--env-minor" if runs and max(runs, key=lambda run: run["env_substeps_per_s"])["env_minor"] else "")
PY
)
engines=(warp-regail mujoco_warp warp-regail-before)
[ "${QUICK:-0}" = 1 ] && engines=(warp-regail mujoco_warp)
timeout $((seconds / 6 * ${#engines[@]} + 10)) python3 -m bench.compare --engines "${engines[@]}" --flags="$order" \
  --before .before --before-commit 50fd47a --commit "$commit" \
  --envs 1 64 1024 4096 16384 --contacts on --seconds 1 --timeout $((seconds / 6)) --budget $((seconds / 6 * ${#engines[@]}))

# the fused control step (Simulator(fused=True): one kernel per control step, a thread per env), standing; it compiles first
timeout $((seconds / 4 > 150 ? seconds / 4 : 150)) python3 train.py bench physics --device cuda --envs 1 64 1024 4096 16384 \
  --contacts --seconds 1 --fused --json | grep '^{' | tee "$out/fused.txt" | python3 -c "$summary"

states=(standing fallen)
[ "${QUICK:-0}" = 1 ] && states=(standing)
for state in "${states[@]}"; do
  timeout $((seconds / 14)) python3 train.py bench physics --device cuda --envs 4096 --contacts --profile \
    --state "$state" --json > "$out/profile_$state.txt"
  grep -v '^{' "$out/profile_$state.txt" | tail -n 14
done
[ "${QUICK:-0}" = 1 ] && exit 0
timeout $((seconds / 10)) python3 -m bench.step_profile --envs 4096 --steps 16 > "$out/step_profile.txt" 2>&1
grep -A6 "ms per control step" "$out/step_profile.txt"

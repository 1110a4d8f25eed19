#!/usr/bin/env bash
# One GPU call of the walk's training, run as `bash .device/run.sh bash bench/gpu_segment.sh SECONDS [PROFILE]`
# with carry [".device/run.sh", ".cache-cuda", "gpu_runs/walk"] (.cache-cuda: bench/cuda_cache.py --train's kernels; the run
# once a segment has come back; at 4096 envs its 56 MB and the tree are more than a call carries, so a call before, on
# the same warm machine, carries the largest parts and runs `bash bench/gpu_segment.sh stage`). PROFILE=1 first
# times the physics with each PGS kernel and memory order at 4096 and 16384 envs (a new run with PGS=auto takes the fastest;
# this also fills the kernel cache), then the env step at 4096 envs (bench/step_profile.py). Then it trains
# for SECONDS (SIGINT: the iteration ends, the checkpoint is written), resuming gpu_runs/walk where it
# exists, and returns the run's checkpoint parts (each under 16 MB) and config.yaml under $OUT/walk (copy them to
# gpu_runs/walk for the next call) and logs.tar.gz (metrics.jsonl, train.log, profile.txt: the PGS timings and the env
# step profile) under $OUT: 8 files, the device tool's most.
# DEVICE and ENVS (default cuda, 4096) override the device and the new run's envs, e.g. for a CPU trial;
# PGS (default auto) the new run's env.pgs, e.g. thread if the block PGS measured slower (with PROFILE=1 and PGS
# auto, the fastest of the timed PGS kernels and memory orders); ENV_MINOR (default false) its env.env_minor; OVERRIDES (default
# none) more key=value settings of a new run (or of a resumed one from this call on), e.g. OVERRIDES="networks.action_std=0.15" or "env.lanes=8" (the fused step); CONFIG (default
# train.py's) the new run's config file, e.g. one with stages. EVAL=N then evaluates the run on N envs (train.py eval, into
# logs.tar.gz's eval.txt).
set -uo pipefail
run=gpu_runs/walk
staged=/tmp/checkpoint-parts  # what an earlier call of this machine carried of the run: the machine keeps /tmp while warm
if [ "${1:-}" = stage ]; then  # at 4096 envs the checkpoint (56 MB) and the tree are more than one call carries
  mkdir -p "$staged" && cp "$run"/* "$staged/" && ls "$staged"
  exit
fi
seconds=${1:?usage: gpu_segment.sh SECONDS [PROFILE] | gpu_segment.sh stage}
profile=${2:-0}
out=${OUT:-/tmp/out}
device=${DEVICE:-cuda}
envs=${ENVS:-4096}
pgs=${PGS:-auto}
env_minor=${ENV_MINOR:-false}
config=(${CONFIG:+--config "$CONFIG"})
read -ra overrides <<< "${OVERRIDES:-}"
mkdir -p "$out/walk"
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
source bench/gpu_cache.sh  # with carry .cache-cuda (bench/cuda_cache.py --train): the env's kernels compiled ahead
nvidia-smi --query-gpu=name,memory.total,clocks.sm --format=csv,noheader 2>/dev/null

rm -f /tmp/profile.txt /tmp/eval.txt && touch /tmp/profile.txt
if [ "$profile" = 1 ]; then
  rm -f /tmp/pgs.txt
  for variant in "--pgs block" "--pgs block --env-minor" "--pgs thread"; do  # the first also compiles the kernels
    timeout 150 python3 train.py bench physics --device cuda --envs 4096 16384 --contacts --seconds 1 $variant \
      --json | grep '^{' >> /tmp/pgs.txt
  done
  fastest=$(python3 - /tmp/pgs.txt <<'PY'
import json, sys
runs = [run for line in open(sys.argv[1]) for run in json.loads(line)["runs"].values()]
for run in runs:
    print(run["pgs"], "env-minor" if run["env_minor"] else "env-major", run["envs"], round(run["env_substeps_per_s"]),
          "substeps/s", file=sys.stderr)
best = max((run for run in runs if run["envs"] == 4096), key=lambda run: run["env_substeps_per_s"])
print(best["pgs"], str(best["env_minor"]).lower())
PY
  2>>/tmp/profile.txt)
  if [ "$pgs" = auto ] && [ -n "$fastest" ]; then
    read -r pgs env_minor <<< "$fastest"
    echo "for a new run: env.pgs=$pgs env.env_minor=$env_minor (the fastest at 4096 envs)" >> /tmp/profile.txt
  fi
  timeout 120 python3 -m bench.step_profile --envs 4096 --steps 16 > /tmp/step_profile.txt 2>&1
  grep -A12 "ms per control step" /tmp/step_profile.txt >> /tmp/profile.txt
  cat /tmp/profile.txt
fi

[ -d "$staged" ] && mkdir -p "$run" && cp -n "$staged"/* "$run/"  # the parts staged by `gpu_segment.sh stage`
if [ -f "$run/checkpoint.pt" ]; then
  chmod -R u+w "$run"  # files that came back through the device tool are read-only
  start=(--resume "$run" "${overrides[@]}")  # OVERRIDES change a resumed run from here on, as a stage would
else
  start=("${config[@]}" --envs "$envs" --run-dir "$run" "env.pgs=$pgs" "env.env_minor=$env_minor" "${overrides[@]}")
fi
timeout -s INT "$seconds" python3 train.py train --device "$device" "${start[@]}" --no-usd > /tmp/train.log 2>&1
cp "$run"/checkpoint*.pt "$run/config.yaml" "$out/walk/"
if [ -n "${EVAL:-}" ]; then  # EVAL=N: the policy as trained so far, N envs of 10-s episodes (eval's Fig. 8 measure)
  timeout 240 python3 train.py eval --run-dir "$run" --envs "$EVAL" --device "$device" --json 2>&1 | tail -n 40 > /tmp/eval.txt
  cat /tmp/eval.txt
fi
# one archive of the logs: the checkpoint's parts and config take 7 of the 8 files a call returns
cp "$run/metrics.jsonl" /tmp/train.log /tmp/profile.txt /tmp/eval.txt "$out/" 2>/dev/null
tar czf "$out/logs.tar.gz" -C "$out" --remove-files $(cd "$out" && ls metrics.jsonl train.log profile.txt eval.txt 2>/dev/null)
ls -la "$out/walk"
tail -n 3 /tmp/train.log
python3 - "$run/metrics.jsonl" <<'PY'
import json, sys
keys = ("iteration", "samples", "samples_per_s", "simulation_s", "learner_s", "ppo_s", "gail_s", "episode_seconds", "fall_rate", "disc_reward",
        "r_v", "ppo/approx_kl", "ppo/learning_rate", "ppo/explained_variance", "gail/expert_accuracy", "gail/agent_accuracy")
for row in list(map(json.loads, open(sys.argv[1])))[-8:]:  # the rest is in logs.tar.gz
    print({k: float(f"{row[k]:.4g}") for k in keys if k in row})  # 4 significant digits: the rate is ~1e-5
PY

#!/usr/bin/env bash
# The fused control step against the pipeline's launches on one GPU, in one call: `bash .device/run.sh bash
# bench/gpu_fused.sh [SECONDS]` (no carry beyond .device/run.sh). Humanoid standing on flat ground, contacts on,
# h = 1/240 s. Variants: the pipeline; the fused kernel with a thread per env (fused; fusedminor with env-minor
# arrays); with a warp per env (lanes32, its PGS the block one); with 8, 4 or 16 lanes per env, 32 // lanes envs
# to a warp (lanes8, lanes4, lanes16: one compiled kernel); lanes8r128 and lanes8r168 (registers capped at 128 or 168:
# 16 or 12 warps an SM holds instead of 8, with spills). 4096 envs of each first, fused ones first (a simulator records, so compiles, the
# pipeline's kernels too; a whole control step in one kernel may compile for minutes), then 1, 16384, 64 and
# 1024; every run stops at the call's deadline. Writes $OUT/<variant>.txt (a bench JSON line per run), $OUT/best (the
# flags of the fastest at the first env count), a table to
# stdout. DEVICE=cpu FIRST=1 runs the same on the CPU (a check of the script).
set -uo pipefail
seconds=${1:-540}
out=${OUT:-/tmp/out}
mkdir -p "$out"
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
source bench/gpu_cache.sh  # with carry .cache-cuda / .cache-mjw: kernels compiled ahead (bench/cuda_cache.py)
nvidia-smi --query-gpu=name,memory.total,clocks.sm --format=csv | tee "$out/gpu.txt"
deadline=$((SECONDS + seconds))
declare -A flags=([pipeline]="" [fused]="--fused" [lanes32]="--fused --lanes 32" [lanes8]="--fused --lanes 8"
                  [lanes4]="--fused --lanes 4" [lanes16]="--fused --lanes 16" [lanes8r128]="--fused --lanes 8 --max-registers 128"
                  [lanes8r168]="--fused --lanes 8 --max-registers 168"
                  [fusedminor]="--fused --env-minor")
run() {  # variant envs cap: one bench, cut at the cap or at the deadline
  local left=$((deadline - SECONDS)); local limit=$(($3 < left ? $3 : left))
  [ "$limit" -le 5 ] && { echo "$1 $2: skipped, the call's time is spent"; return; }
  timeout "$limit" python3 train.py bench physics --device "${DEVICE:-cuda}" --envs "$2" --contacts --seconds 1 ${flags[$1]} \
    --json | grep '^{' | tee -a "$out/$1.txt" | python3 -c "
import json, sys
text = sys.stdin.read()
if not text:
    sys.exit(1)
for run in json.loads(text)['runs'].values():
    print(sys.argv[1], run['envs'], round(run['env_substeps_per_s']), 'substeps/s', run['contacts_per_env'], 'contacts')" "$1" \
    || echo "$1 $2: no result within ${limit} s"
}
for variant in lanes8 fused pipeline lanes32 lanes8r128 lanes8r168 fusedminor lanes4 lanes16; do run "$variant" "${FIRST:-4096}" $((seconds / 3)); done
for envs in 1 16384 64 1024; do
  for variant in lanes8 fused pipeline lanes32; do run "$variant" "$envs" 25; done
done
# the fastest variant at the first env count, for gpu_session.sh: its name and bench flags in $out/best
best=$(for variant in "${!flags[@]}"; do
  [ -s "$out/$variant.txt" ] && python3 -c "
import json, sys
rates = [run['env_substeps_per_s'] for line in open(sys.argv[1]) for run in json.loads(line)['runs'].values()
         if run['envs'] == int(sys.argv[2])]
print(max(rates), sys.argv[3]) if rates else None" "$out/$variant.txt" "${FIRST:-4096}" "$variant"
done | sort -g | tail -1 | cut -d' ' -f2)
[ -n "$best" ] && { echo "fastest at ${FIRST:-4096} envs: $best (${flags[$best]})"; echo "${flags[$best]}" > "$out/best"; }

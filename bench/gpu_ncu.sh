#!/usr/bin/env bash
# Nsight Compute summary of the fused control step on one GPU: `bash .device/run.sh bash bench/gpu_ncu.sh "FLAGS"
# [ENVS] [SECONDS]` (FLAGS: bench physics flags of a fused variant, e.g. "--fused --lanes 8"; humanoid standing on
# flat ground, contacts on, h = 1/240 s). One control-step launch is profiled (ncu replays it per section):
# occupancy and its limiters, registers, shared memory, the warp stall reasons, DRAM bytes and the fp32
# instructions it executed. Writes $OUT/ncu.csv and stalls.csv (ncu's raw pages) and prints per env-substep numbers
# (bench/ncu_summary.py) and the fraction of fp32 peak (FFMA as 2 flops).
set -uo pipefail
flags=${1:?usage: gpu_ncu.sh FLAGS [ENVS] [SECONDS]}
envs=${2:-4096}
seconds=${3:-300}
out=${OUT:-/tmp/out}
mkdir -p "$out"
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
source bench/gpu_cache.sh  # with carry .cache-cuda / .cache-mjw: kernels compiled ahead (bench/cuda_cache.py)
ncu=$(command -v ncu || ls /usr/local/cuda*/bin/ncu 2>/dev/null | head -1)
[ -n "$ncu" ] || { echo "gpu_ncu: no ncu on this machine" >&2; exit 2; }
nvidia-smi --query-gpu=name,clocks.max.sm --format=csv,noheader | tee "$out/gpu.txt"
# sections for occupancy, launch, stall and memory figures; metrics for the byte and fp32 instruction counts
sections=(--section SpeedOfLight --section Occupancy --section LaunchStats --section WarpStateStats
          --section MemoryWorkloadAnalysis --section ComputeWorkloadAnalysis)
metrics=dram__bytes_read.sum,dram__bytes_write.sum,gpu__time_duration.sum
metrics+=,smsp__sass_thread_inst_executed_op_ffma_pred_on.sum,smsp__sass_thread_inst_executed_op_fadd_pred_on.sum
metrics+=,smsp__sass_thread_inst_executed_op_fmul_pred_on.sum
profile() {  # output metrics...: one control-step launch under ncu
  timeout "$seconds" "$ncu" --kernel-name regex:control_step --launch-skip 2 --launch-count 1 "${@:2}" --csv \
    python3 train.py bench physics --device cuda --envs "$envs" --contacts --seconds 0.2 $flags > "$out/$1.csv" 2> "$out/$1.err"
  echo "ncu $1: exit $? ($(wc -l < "$out/$1.csv") lines)"; tail -2 "$out/$1.err"
}
profile ncu "${sections[@]}" --metrics "$metrics"
# the stall reasons in a pass of their own, named as this ncu lists them (a name it does not know fails the pass)
stalls=$("$ncu" --query-metrics 2>/dev/null | grep -oE '^smsp__average_warp_latency_issue_stalled_[a-z_]+' | sort -u | sed 's/$/.ratio/' | paste -sd, -)
[ -n "$stalls" ] && profile stalls --metrics "$stalls"
python3 -m bench.ncu_summary "$out/ncu.csv" $( [ -s "$out/stalls.csv" ] && echo --stalls "$out/stalls.csv") --envs "$envs" --substeps 8

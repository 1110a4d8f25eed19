"""The Nsight Compute figures README reports for one kernel, out of `ncu --csv` (bench/gpu_ncu.sh):

    python -m bench.ncu_summary ncu.csv --envs 4096 --substeps 8

Occupancy and what limits it, registers, shared memory, the top warp stall reasons, DRAM bytes and fp32
flops per env-substep (FFMA counted as 2), and the fraction of fp32 peak (SMs × 128 fp32 lanes × 2 × the
measured SM clock, Hopper's 128 fp32 units per SM) the kernel reaches over its duration.
"""

from __future__ import annotations

import argparse
import csv
import json

FP32_LANES_PER_SM = 128  # Hopper (sm_90): 4 sub-partitions × 32 fp32 units
SHOWN = ["Registers Per Thread", "Block Size", "Grid Size", "Achieved Occupancy", "Theoretical Occupancy",
         "Block Limit Registers", "Block Limit Shared Mem", "Block Limit Warps", "Static Shared Memory Per Block",
         "Dynamic Shared Memory Per Block", "Duration", "DRAM Throughput", "Memory Throughput", "Compute (SM) Throughput",
         "L1/TEX Hit Rate", "L2 Hit Rate", "Executed Ipc Active", "Issue Slots Busy", "Warp Cycles Per Issued Instruction"]


def number(text: str) -> float:
    return float(text.replace(",", ""))


def read(path: str) -> dict:
    """{metric name: (value, unit)} of the first kernel in an `ncu --csv` report."""
    metrics, kernel = {}, None
    with open(path) as handle:
        lines = [line for line in handle if line.startswith('"')]  # ncu's own log lines come first
    for row in csv.DictReader(lines):
        kernel = kernel or row["ID"]
        if row["ID"] != kernel:
            break
        metrics[row["Metric Name"]] = (row["Metric Value"], row["Metric Unit"])
        metrics.setdefault("kernel", (row["Kernel Name"], ""))
    if not metrics:
        raise SystemExit(f"ncu_summary: no kernel rows in {path}")
    return metrics


def summary(metrics: dict, envs: int, substeps: int) -> dict:
    def value(name):
        return number(metrics[name][0]) if name in metrics else None

    seconds = value("gpu__time_duration.sum") * 1e-9  # ns
    env_substeps = envs * substeps
    flops = 2 * value("smsp__sass_thread_inst_executed_op_ffma_pred_on.sum") + value(
        "smsp__sass_thread_inst_executed_op_fadd_pred_on.sum") + value("smsp__sass_thread_inst_executed_op_fmul_pred_on.sum")
    clock = value("SM Frequency")  # ncu reports it in cycle/nsecond (GHz) or cycle/usecond
    unit = metrics.get("SM Frequency", ("", ""))[1]
    hertz = clock * (1e9 if "nsecond" in unit else 1e6 if "usecond" in unit else 1.0) if clock else None
    sms = value("# SMs")
    peak = sms * FP32_LANES_PER_SM * 2 * hertz if sms and hertz else None
    stalls = sorted(((number(v), k.removeprefix("smsp__average_warp_latency_issue_stalled_").removesuffix(".ratio"))
                     for k, (v, _) in metrics.items() if k.startswith("smsp__average_warp_latency_issue_stalled_")),
                    reverse=True)
    result = {name: " ".join(metrics[name]).strip() for name in SHOWN if name in metrics}
    result.update({
        "kernel": metrics["kernel"][0][:60],
        "env_substeps_per_s": env_substeps / seconds,
        "dram_bytes_per_env_substep": (value("dram__bytes_read.sum") + value("dram__bytes_write.sum")) / env_substeps,
        "fp32_flops_per_env_substep": flops / env_substeps,
        "fp32_flops_per_s": flops / seconds,
        "fraction_of_fp32_peak": flops / seconds / peak if peak else None,
        "top_stalls": [f"{name} {ratio:.2f}" for ratio, name in stalls[:6]],
    })
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("csv")
    parser.add_argument("--stalls", help="a second ncu csv of the same kernel with the stall metrics")
    parser.add_argument("--envs", type=int, required=True)
    parser.add_argument("--substeps", type=int, required=True)
    args = parser.parse_args()
    metrics = read(args.csv)
    if args.stalls:
        metrics.update({k: v for k, v in read(args.stalls).items() if k != "kernel"})
    result = summary(metrics, args.envs, args.substeps)
    for key, item in result.items():
        print(f"{key:36s} {item}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()

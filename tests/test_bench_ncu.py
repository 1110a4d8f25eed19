"""bench/ncu_summary.py's reading of an `ncu --csv` page (no profiler runs): per env-substep figures and the
fraction of fp32 peak, from a page written here with round numbers."""

import csv
import io

import pytest

from bench.ncu_summary import read, summary

HEADER = ["ID", "Process ID", "Process Name", "Host Name", "Kernel Name", "Context", "Stream", "Block Size", "Grid Size",
          "Device", "CC", "Section Name", "Metric Name", "Metric Unit", "Metric Value"]


def page(path, metrics: dict, kernel="control_step_ab_cuda_kernel_forward", first_id="0"):
    out = io.StringIO()
    writer = csv.writer(out, quoting=csv.QUOTE_ALL)
    writer.writerow(HEADER)
    for name, (unit, value) in metrics.items():
        writer.writerow([first_id, "1", "python3", "h", kernel, "1", "7", "(32, 1, 1)", "(1024, 1, 1)", "0", "9.0", "s", name,
                         unit, value])
    writer.writerow([str(int(first_id) + 1), "1", "python3", "h", "other_kernel", "1", "7", "(32, 1, 1)", "(1, 1, 1)", "0",
                     "9.0", "s", "gpu__time_duration.sum", "nsecond", "1"])
    path.write_text("==PROF== Connected to process 1\n" + out.getvalue())
    return str(path)


METRICS = {"SM Frequency": ("cycle/nsecond", "2.00"), "# SMs": ("SM", "100"), "Registers Per Thread": ("register/thread", "255"),
           "gpu__time_duration.sum": ("nsecond", "1,000,000"), "dram__bytes_read.sum": ("byte", "6,000"),
           "dram__bytes_write.sum": ("byte", "2,000"),
           "smsp__sass_thread_inst_executed_op_ffma_pred_on.sum": ("inst", "1,000,000"),
           "smsp__sass_thread_inst_executed_op_fadd_pred_on.sum": ("inst", "300,000"),
           "smsp__sass_thread_inst_executed_op_fmul_pred_on.sum": ("inst", "100,000"),
           "smsp__average_warp_latency_issue_stalled_long_scoreboard.ratio": ("", "7.5"),
           "smsp__average_warp_latency_issue_stalled_barrier.ratio": ("", "2.5")}


def test_per_env_substep_figures_and_peak_fraction(tmp_path):
    result = summary(read(page(tmp_path / "ncu.csv", METRICS)), envs=10, substeps=4)
    assert result["env_substeps_per_s"] == pytest.approx(40 / 1e-3)
    assert result["dram_bytes_per_env_substep"] == pytest.approx(8000 / 40)
    assert result["fp32_flops_per_env_substep"] == pytest.approx(2.4e6 / 40)  # FFMA counts twice
    # peak: 100 SMs x 128 fp32 lanes x 2 flops x 2 GHz
    assert result["fraction_of_fp32_peak"] == pytest.approx(2.4e6 / 1e-3 / (100 * 128 * 2 * 2e9))
    assert result["top_stalls"] == ["long_scoreboard 7.50", "barrier 2.50"]
    assert result["Registers Per Thread"] == "255 register/thread"


def test_reads_only_the_first_kernel(tmp_path):
    metrics = read(page(tmp_path / "ncu.csv", METRICS))
    assert metrics["gpu__time_duration.sum"][0] == "1,000,000"
    assert metrics["kernel"][0].startswith("control_step")


def test_a_page_without_kernel_rows_is_an_error(tmp_path):
    path = tmp_path / "empty.csv"
    path.write_text("==PROF== Disconnected\n")
    with pytest.raises(SystemExit, match="no kernel rows"):
        read(str(path))

"""bench/compare.py's bookkeeping: ratios against MuJoCo Warp, the table, merging results files (no benches run)."""

import json
import subprocess
import sys

from bench.compare import ROOT, table, with_ratios


def row(engine, envs, contacts, rate):
    return {"engine": engine, "envs": envs, "contacts": contacts, "substeps_per_s": rate, "device_name": "Test GPU",
            "command": "", "commit": "abc"}


ROWS = [row("warp-regail", 64, True, 300.0), row("mujoco_warp", 64, True, 600.0), row("warp-regail-before", 64, True, 150.0),
        row("warp-regail", 1, False, 10.0)]


def test_ratios_on_our_rows_only():
    rows = with_ratios([dict(r) for r in ROWS])
    by_engine = {(r["engine"], r["envs"]): r for r in rows}
    assert by_engine["warp-regail", 64]["ratio_vs_mujoco_warp"] == 0.5
    assert by_engine["warp-regail-before", 64]["ratio_vs_mujoco_warp"] == 0.25
    assert by_engine["warp-regail", 1]["ratio_vs_mujoco_warp"] is None
    assert "ratio_vs_mujoco_warp" not in by_engine["mujoco_warp", 64]
    assert [(r["contacts"], r["envs"]) for r in rows] == [(False, 1), (True, 64), (True, 64), (True, 64)]


def test_table_has_a_line_per_point():
    lines = table(with_ratios([dict(r) for r in ROWS])).splitlines()
    assert len(lines) == 2 + 2
    assert lines[-1] == "| flat | 64 | 300 | 150 | 600 | 0.5 | 0.25 |"


def test_merge_only(tmp_path):
    first, second, out = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "out.json"
    first.write_text(json.dumps(ROWS[:2]))
    second.write_text(json.dumps([row("warp-regail", 64, True, 450.0)]))  # a later run of the same point replaces it
    subprocess.run([sys.executable, "-m", "bench.compare", "--engines", "--merge", str(first), str(second), "--out", str(out)],
                   cwd=ROOT, check=True, capture_output=True)
    rows = json.loads(out.read_text())
    assert len(rows) == 2
    assert [r["ratio_vs_mujoco_warp"] for r in rows if r["engine"] == "warp-regail"] == [0.75]

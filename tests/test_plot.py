"""train.py plot: learning curves of a hand-written metrics.jsonl."""

import json
import math

import numpy as np

from test_cli import train


def write_metrics(run_dir, fall_rate):
    """Ten iterations of the scalars Runner.iterate logs (a subset), the fall rate given per row."""
    run_dir.mkdir()
    with open(run_dir / "metrics.jsonl", "w") as file:
        for i, falls in enumerate(fall_rate):
            row = {"iteration": i + 1, "samples": 1024 * (i + 1), "episode_seconds": 0.5 + 0.3 * i, "fall_rate": falls,
                   "disc_reward": 0.7 - 0.02 * i, "gail/expert_accuracy": 0.5 + 0.04 * i, "gail/agent_accuracy": 0.6,
                   "r_v": 0.1 * i, "r_v_p5": 0.0, "ppo/approx_kl": 0.01 * (1 + i % 3), "ppo/learning_rate": 3e-4,
                   "samples_per_s": 180.0 + i}
            file.write(json.dumps(row) + "\n")


def pixels(path):
    from matplotlib.image import imread

    return imread(str(path))


def test_plot_draws_the_logged_curves_and_only_those(tmp_path):
    falling, standing = tmp_path / "falling", tmp_path / "standing"
    write_metrics(falling, [1.0 - 0.1 * i for i in range(10)])
    write_metrics(standing, [0.0] * 10)
    reports = {}
    for run_dir in (falling, standing):
        result = train("plot", "--run-dir", str(run_dir), "--out", str(run_dir / "curves.png"), "--json")
        assert result.returncode == 0, result.stderr
        reports[run_dir.name] = json.loads(result.stdout.strip().splitlines()[-1])
    a, b = pixels(falling / "curves.png"), pixels(standing / "curves.png")
    assert a.shape == b.shape and a.shape[0] > 200  # same layout: the files differ only in the fall-rate curve
    assert np.abs(a - b).max() > 0.5 and 0 < (np.abs(a - b).sum(-1) > 0).mean() < 0.1  # that panel's pixels, not the image
    report = reports["falling"]
    assert report["runs"] == [{"run_dir": str(falling), "iterations": 10, "samples": 10240}]
    # panels for the keys present only: no value loss, explained variance, clip fraction, |Δg| or gains in these files
    assert len(report["panels"]) == 8 and not any("value" in title or "gains" in title for title in report["panels"])


def test_plot_compares_runs_on_the_same_axes_and_smooths_trailing(tmp_path):
    from warp_regail.tools.plot import moving_average

    assert moving_average([1.0, 3.0, 5.0, 7.0], 2) == [1.0, 2.0, 4.0, 6.0]  # no look-ahead: the first is itself
    falling, standing, copy = tmp_path / "falling", tmp_path / "standing", tmp_path / "copy"
    write_metrics(falling, [1.0 - 0.1 * i for i in range(10)])
    standing.mkdir(), copy.mkdir()  # second runs of the same name as the first: the legends read the same
    write_metrics(standing / "falling", [0.0] * 10)
    write_metrics(copy / "falling", [1.0 - 0.1 * i for i in range(10)])
    images = {}
    for name, runs in (("both", (falling, standing / "falling")), ("same", (falling, copy / "falling"))):
        result = train("plot", "--run-dir", *map(str, runs), "--out", str(tmp_path / f"{name}.png"), "--smooth", "3", "--json")
        assert result.returncode == 0, result.stderr
        report = json.loads(result.stdout.strip().splitlines()[-1])
        assert [run["run_dir"] for run in report["runs"]] == list(map(str, runs)) and report["smooth"] == 3
        images[name] = pixels(tmp_path / f"{name}.png")
    # the second run is drawn in its own colour: where it differs from the first, in the fall-rate panel only
    difference = (np.abs(images["both"] - images["same"]).sum(-1) > 0).mean()
    assert images["both"].shape == images["same"].shape and 0 < difference < 0.1
    result = train("plot", "--run-dir", str(falling), str(tmp_path / "nothing"), "--out", str(tmp_path / "c.png"))
    assert result.returncode == 1 and "nothing: no metrics.jsonl" in result.stderr
    result = train("plot", "--run-dir", str(falling), str(falling), "--out", str(tmp_path / "c.png"))
    assert result.returncode == 1 and "given twice" in result.stderr
    result = train("plot", "--run-dir", str(falling), "--out", str(tmp_path / "c.png"), "--smooth", "0")
    assert result.returncode != 0 and "--smooth" in result.stderr and not (tmp_path / "c.png").exists()


def test_plot_errors_are_one_line(tmp_path):
    result = train("plot", "--run-dir", str(tmp_path / "nothing"), "--out", str(tmp_path / "c.png"))
    assert result.returncode == 1 and "no metrics.jsonl" in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "metrics.jsonl").write_text('{"samples": 1, "r_v": 0.1}\n{"samples": 2, "r_v"\n')
    result = train("plot", "--run-dir", str(broken), "--out", str(tmp_path / "c.png"))
    assert result.returncode == 1 and "metrics.jsonl:2" in result.stderr and not (tmp_path / "c.png").exists()
    (broken / "metrics.jsonl").write_text('{"samples": 1, "nothing": ' + str(math.pi) + '}\n')
    result = train("plot", "--run-dir", str(broken), "--out", str(tmp_path / "c.png"))
    assert result.returncode == 1 and "any of the plotted scalars" in result.stderr


def test_an_iteration_without_episodes_leaves_a_gap_not_a_dead_curve():
    """Iterations where no episode ended log NaN episode scalars; the smoothed curve after one stays finite."""
    from warp_regail.tools.plot import moving_average, series

    rows = [{"samples": 1024 * (i + 1), "episode_seconds": float("nan") if i == 3 else float(i)} for i in range(8)]
    samples, values = series(rows, "episode_seconds")
    assert samples == [1024 * (i + 1) for i in range(8) if i != 3]
    smoothed = moving_average(values, 3)
    assert all(math.isfinite(v) for v in smoothed) and smoothed[-1] == 6.0  # the mean of 5, 6, 7

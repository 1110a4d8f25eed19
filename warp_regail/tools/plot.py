"""Learning curves of one run or several side by side: the scalars of `metrics.jsonl` (one JSON object
per iteration, written by `Runner.log`) against env samples, one panel per quantity and one colour per
run, drawn with matplotlib's Agg backend."""

from __future__ import annotations

import json
import math
import os

from ..errors import InputError

# (title, y scale, keys): a panel is drawn when the file has one of its keys.
PANELS = (
    ("completed episode length (s)", "linear", ("episode_seconds",)),
    ("fall rate (falls / completed episodes)", "linear", ("fall_rate",)),
    ("discriminator reward r_D", "linear", ("disc_reward",)),
    ("discriminator accuracy", "linear", ("gail/expert_accuracy", "gail/agent_accuracy")),
    ("speed reward r_v", "linear", ("r_v", "r_v_p5")),
    ("PPO approx KL", "log", ("ppo/approx_kl",)),
    ("PPO clip fraction", "linear", ("ppo/clip_fraction",)),
    ("policy learning rate", "log", ("ppo/learning_rate",)),
    ("value loss", "linear", ("ppo/value_loss",)),
    ("explained variance", "linear", ("ppo/explained_variance",)),
    ("|Δg| velocity (m/s)", "linear", ("goal_deviation_m_s",)),
    ("leg gains / max", "linear", ("leg_kp_fraction", "leg_kd_fraction")),
    ("samples / s", "linear", ("samples_per_s",)),
)
COLUMNS = 4


def read_metrics(run_dir: str) -> list:
    """The rows of `run_dir`/metrics.jsonl; a missing, empty or malformed file is a one-line InputError."""
    path = os.path.join(run_dir, "metrics.jsonl")
    if not os.path.isfile(path):
        raise InputError(f"{run_dir}: no metrics.jsonl there (not a training run directory?)")
    rows = []
    with open(path) as file:
        for number, line in enumerate(file, 1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError as error:
                raise InputError(f"{path}:{number}: not a JSON object ({error.msg})") from None
            if not isinstance(row, dict) or not isinstance(row.get("samples"), (int, float)):
                raise InputError(f"{path}:{number}: a metrics row is a JSON object with a number 'samples'")
            rows.append(row)
    if not rows:
        raise InputError(f"{path}: no rows yet (the run has not finished an iteration)")
    return rows


def moving_average(values: list, window: int) -> list:
    """The mean of each value and up to window − 1 before it (a trailing window: no look-ahead)."""
    sums = [0.0]
    for value in values:
        sums.append(sums[-1] + value)
    return [(sums[i + 1] - sums[max(0, i + 1 - window)]) / min(window, i + 1) for i in range(len(values))]


def series(rows: list, key: str) -> tuple:
    """Samples and values of `key` over the rows that logged a finite number for it: an iteration with no
    completed episode logs NaN episode scalars, which a trailing mean would carry to every later point."""
    points = [(row["samples"], row[key]) for row in rows if isinstance(row.get(key), (int, float)) and math.isfinite(row[key])]
    return [s for s, _ in points], [v for _, v in points]


def plot(run_dirs: list, out: str, smooth: int = 1) -> dict:
    """Write the learning curves of `run_dirs` to `out` (PNG, or any format matplotlib knows by extension),
    each curve the trailing mean of `smooth` iterations."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot
    from matplotlib.backend_bases import FigureCanvasBase

    if smooth < 1:
        raise InputError(f"--smooth {smooth}: must be at least 1 (iterations)")
    twice = sorted({d for d in run_dirs if run_dirs.count(d) > 1})
    if twice:
        raise InputError(f"--run-dir {twice[0]} given twice")
    runs = {run_dir: read_metrics(run_dir) for run_dir in run_dirs}
    names = {run_dir: os.path.basename(os.path.normpath(run_dir)) for run_dir in run_dirs}
    directory = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(directory):
        raise InputError(f"{out}: the directory {directory} does not exist")
    formats = FigureCanvasBase.get_supported_filetypes()
    if os.path.splitext(out)[1][1:].lower() not in formats:  # matplotlib would raise, or add .png to a bare name
        raise InputError(f"{out}: must end in an image format matplotlib writes ({', '.join('.' + f for f in sorted(formats))})")
    logged = lambda key: any(key in row for rows in runs.values() for row in rows)
    panels = [(title, scale, [key for key in keys if logged(key)]) for title, scale, keys in PANELS]
    panels = [panel for panel in panels if panel[2]]
    if not panels:
        raise InputError(f"{' '.join(run_dirs)}: no metrics.jsonl has any of the plotted scalars "
                         f"(known: {', '.join(key for _, _, keys in PANELS for key in keys)})")
    lines = math.ceil(len(panels) / COLUMNS)
    figure, axes = pyplot.subplots(lines, COLUMNS, figsize=(4.0 * COLUMNS, 2.8 * lines), squeeze=False)
    for axis, (title, scale, keys) in zip(axes.flat, panels):
        for colour, (run_dir, rows) in enumerate(runs.items()):
            for style, key in zip(("-", "--", ":"), keys):
                samples, values = series(rows, key)
                label = key.split("/")[-1] if len(runs) == 1 else names[run_dir] + (f" {key.split('/')[-1]}" if len(keys) > 1 else "")
                axis.plot(samples, moving_average(values, smooth), style, color=f"C{colour}",
                          label=label)
        axis.set_title(title, fontsize=10)
        axis.set_yscale(scale)
        axis.set_xlabel("samples", fontsize=8)
        axis.tick_params(labelsize=8)
        axis.grid(alpha=0.3)
        if len(keys) > 1 or len(runs) > 1:
            axis.legend(fontsize=7)
    for axis in list(axes.flat)[len(panels):]:
        axis.set_visible(False)
    figure.suptitle("\n".join(f"{names[d]}: {rows[-1]['samples']:.0f} samples, {len(rows)} iterations" for d, rows in runs.items())
                    + (f" (trailing mean of {smooth} iterations)" if smooth > 1 else ""))
    figure.tight_layout()
    figure.savefig(out, dpi=80)
    pyplot.close(figure)
    return {"out": out, "panels": [title for title, _, _ in panels], "smooth": smooth,
            "runs": [{"run_dir": d, "iterations": len(rows), "samples": rows[-1]["samples"]} for d, rows in runs.items()]}

"""Learning curves of a run: the scalars of `metrics.jsonl` (one JSON object per iteration, written
by `Runner.log`) against env samples, one panel per quantity, drawn with matplotlib's Agg backend."""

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


def plot(run_dir: str, out: str) -> dict:
    """Write the run's learning curves to `out` (PNG, or any format matplotlib knows by extension)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot
    from matplotlib.backend_bases import FigureCanvasBase

    rows = read_metrics(run_dir)
    directory = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(directory):
        raise InputError(f"{out}: the directory {directory} does not exist")
    formats = FigureCanvasBase.get_supported_filetypes()
    if os.path.splitext(out)[1][1:].lower() not in formats:  # matplotlib would raise, or add .png to a bare name
        raise InputError(f"{out}: must end in an image format matplotlib writes ({', '.join('.' + f for f in sorted(formats))})")
    panels = [(title, scale, [key for key in keys if any(key in row for row in rows)]) for title, scale, keys in PANELS]
    panels = [panel for panel in panels if panel[2]]
    if not panels:
        raise InputError(f"{run_dir}/metrics.jsonl: none of the plotted scalars is there "
                         f"(known: {', '.join(key for _, _, keys in PANELS for key in keys)})")
    lines = math.ceil(len(panels) / COLUMNS)
    figure, axes = pyplot.subplots(lines, COLUMNS, figsize=(4.0 * COLUMNS, 2.8 * lines), squeeze=False)
    for axis, (title, scale, keys) in zip(axes.flat, panels):
        for key in keys:
            points = [(row["samples"], row[key]) for row in rows if isinstance(row.get(key), (int, float))]
            axis.plot([s for s, _ in points], [v for _, v in points], label=key.split("/")[-1])
        axis.set_title(title, fontsize=10)
        axis.set_yscale(scale)
        axis.set_xlabel("samples", fontsize=8)
        axis.tick_params(labelsize=8)
        axis.grid(alpha=0.3)
        if len(keys) > 1:
            axis.legend(fontsize=8)
    for axis in list(axes.flat)[len(panels):]:
        axis.set_visible(False)
    figure.suptitle(f"{os.path.basename(os.path.normpath(run_dir))}: {rows[-1]['samples']:.0f} samples, {len(rows)} iterations")
    figure.tight_layout()
    figure.savefig(out, dpi=80)
    pyplot.close(figure)
    return {"run_dir": run_dir, "out": out, "iterations": len(rows), "samples": rows[-1]["samples"],
            "panels": [title for title, _, _ in panels]}

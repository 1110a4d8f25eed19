"""Shipping what a run learned: a small directory that `play` and `eval` load offline on the CPU,
with the policy, its critic and their observation normalisers (policy.pt: no optimiser,
discriminator or replay), the run's resolved config set to the CPU, and a README naming its source."""

from __future__ import annotations

import os

from ..config import save_config
from ..errors import InputError
from ..learn.checkpoint import load_checkpoint, save_checkpoint
from ..runner import CHECKPOINT, POLICY
from .play import load_run

FILES = (POLICY, "config.yaml", "README.md")


def ship(run_dir: str, out: str) -> dict:
    if not os.path.exists(os.path.join(run_dir, CHECKPOINT)):
        raise InputError(f"{run_dir}: not a training run directory ({CHECKPOINT} is missing)")
    if os.path.isdir(out) and set(os.listdir(out)) - set(FILES):
        raise InputError(f"{out}: exists and holds other files than a shipped policy's ({', '.join(FILES)}); choose a new directory")
    config, _, actor_critic = load_run(run_dir, 1, device="cpu")  # a run trained on a GPU ships from a CPU machine too
    extra = load_checkpoint(os.path.join(run_dir, CHECKPOINT), {}, restore_rng=False)
    commit = extra.get("commit") or "unknown"  # checkpoints before the runner recorded its commit have none
    os.makedirs(out, exist_ok=True)
    source = {"run": os.path.basename(os.path.normpath(run_dir)), "commit": commit, "samples": extra["samples"],
              "iteration": extra["iteration"]}
    save_checkpoint(os.path.join(out, POLICY), {"actor_critic": actor_critic}, {**source, "config": extra["config"]})
    save_config(config, os.path.join(out, "config.yaml"))
    name = os.path.basename(os.path.normpath(out))
    with open(os.path.join(out, "README.md"), "w") as file:
        file.write(f"# {name}\n\n"
                   f"Shipped from run `{source['run']}` at commit `{commit}` after {extra['samples']} samples "
                   f"({extra['iteration']} iterations) by `python train.py ship`.\n\n"
                   f"- `{POLICY}`: the policy, its critic and their observation normalisers (no optimiser, discriminator or replay)\n"
                   f"- `config.yaml`: the run's resolved config ({config.character}, task {config.task.name}), on the CPU\n\n"
                   f"    python train.py eval --run-dir {out}\n"
                   f"    python train.py play --run-dir {out} --goals configs/goals_demo.json --seconds 10 --out {name}.usd\n")
    size = sum(os.path.getsize(os.path.join(out, f)) for f in FILES)
    return {"run_dir": run_dir, "out": out, **source, "bytes": size}

"""How far from symmetric the matrix the PGS sweeps is (A = J G⁻¹ Jᵀ on the unsymmetric step matrix G, after
the servo condensation): ‖A − Aᵀ‖_F / ‖A‖_F over the solves of a stress-like drive (random targets and gains
from {0, uniform, max}, flat ground, 120 Hz), sampled every 10th control step. Issue 16 asks whether the
symmetric H~ metric would do for the constraint solve; this is the size of what it would drop.

    python -m bench.delassus_asymmetry [--envs 32] [--steps 150]
"""

from __future__ import annotations

import argparse

import numpy as np

from warp_regail import load_character
from warp_regail.sim.simulator import Simulator
from warp_regail.tools.stress import lift_clear_of_ground


def asymmetry(name: str, envs: int, steps: int, seed: int = 0) -> np.ndarray:
    """‖A − Aᵀ‖/‖A‖ of every env's last solve (at least 2 rows), every 10th control step."""
    character = load_character(name)
    sim = Simulator(character, envs, device="cpu", timestep=1.0 / 120.0, substeps=4, contacts=True)
    lift_clear_of_ground(sim, np.tile(character.rest_q(), (envs, 1)), 0.02)
    rng = np.random.default_rng(seed)
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    shape = (envs, character.num_dofs)
    ratios = []
    for step in range(steps):
        pick = rng.integers(0, 3, shape)
        scale = np.where(pick == 0, 0.0, np.where(pick == 1, rng.uniform(0.0, 1.0, shape), 1.0))
        sim.set_targets(rng.uniform(lower, upper, shape), scale * character.dof_array("stiffness_max"),
                        scale * character.dof_array("damping_max"))
        sim.step()
        if step % 10 == 9:
            packed, counts = sim.delassus.numpy(), sim.row_count.numpy()
            for env, rows in enumerate(counts):
                if rows >= 2:
                    a = packed[env, :rows * rows].reshape(rows, rows).T.astype(np.float64)  # packed by columns
                    ratios.append(np.linalg.norm(a - a.T) / np.linalg.norm(a))
    return np.array(ratios)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", type=int, default=32)
    parser.add_argument("--steps", type=int, default=150)
    args = parser.parse_args()
    for name in ("humanoid", "quadruped"):
        r = asymmetry(name, args.envs, args.steps)
        print(f"{name}: ||A - A^T|| / ||A|| median {np.median(r):.2e}, p95 {np.percentile(r, 95):.2e}, "
              f"max {r.max():.2e} over {r.size} solves")


if __name__ == "__main__":
    main()

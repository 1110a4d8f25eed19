"""Physics throughput: env-substeps/s and env-control-steps/s of the Simulator, and on CPU MuJoCo's
mj_step rate for the same model and step in the same run (single thread, MuJoCo's implicit
integrator, contacts as ours; see `mujoco_rate`).

    python bench/physics.py --character humanoid --device cpu --envs 1 16 256 [--contacts [--terrain perlin]]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import warp as wp

from warp_regail import load_character
from warp_regail.sim.simulator import Simulator
from warp_regail.sim.terrain import Terrain, TerrainConfig


def mujoco_rate(character, timestep: float, seconds: float, contacts: bool = False) -> float:
    """mj_step/s, one thread, same file and h; MuJoCo's `implicit` integrator (our θ = 1 relative),
    limits off, contacts as ours (off, or the file's floor), its position servos at random targets."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(character.path)
    model.opt.timestep = timestep
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICIT
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_LIMIT
    if not contacts:  # with contacts, the file's floor plane and its geoms collide as in ours
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        data.ctrl[:] = rng.uniform(-0.5, 0.5, model.nu)
        for _ in range(100):
            mujoco.mj_step(model, data)
        steps += 100
    return steps / (time.perf_counter() - start)


def bench_physics(character, device: str | None = None, envs: int = 1, seconds: float = 2.0, timestep: float = 1.0 / 240.0,
                  substeps: int = 8, contacts: bool = False, terrain: str = "flat", block_dim: int | None = None) -> dict:
    """Steady-state rates with servos at random targets and gains inside their ranges, gravity on;
    with `contacts` the character starts standing on the ground (plane, or a Perlin heightfield).
    `block_dim` is the Simulator's (None: its default for the device)."""
    if isinstance(character, str):
        character = load_character(character)
    field = Terrain(TerrainConfig(kind="perlin"), envs, device) if contacts and terrain == "perlin" else None
    simulator = Simulator(character, envs, device=device, timestep=timestep, substeps=substeps, contacts=contacts, terrain=field,
                          block_dim=block_dim)
    if field is not None:
        q = np.tile(character.rest_q(), (envs, 1))
        q[:, 2] += field.surface(np.zeros((envs, 3)))[0] + 0.05
        simulator.set_state(q, np.zeros((envs, character.nv)))
    device = simulator.device
    rng = np.random.default_rng(0)
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    shape = (envs, character.num_dofs)
    controls = [(rng.uniform(lower, upper, shape), rng.uniform(0, 1, shape) * character.dof_array("stiffness_max"),
                 rng.uniform(0, 1, shape) * character.dof_array("damping_max")) for _ in range(8)]
    for control in controls[:3]:  # compile, load, capture the graph
        simulator.set_targets(*control)
        simulator.step()
    wp.synchronize_device(device)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        simulator.set_targets(*controls[steps % len(controls)])
        simulator.step()
        steps += 1
        if steps % 10 == 0:
            wp.synchronize_device(device)
    wp.synchronize_device(device)
    elapsed = time.perf_counter() - start
    result = {
        "character": character.name,
        "device": device,
        "device_name": wp.get_device(device).name,
        "envs": envs,
        "block_dim": simulator.block_dim,
        "timestep_s": timestep,
        "substeps": substeps,
        "control_steps": steps,
        "seconds": elapsed,
        "env_substeps_per_s": envs * substeps * steps / elapsed,
        "env_control_steps_per_s": envs * steps / elapsed,
        "contacts": contacts,
        "terrain": terrain if contacts else "none",
    }
    if not wp.get_device(device).is_cuda:
        result["mujoco_steps_per_s"] = mujoco_rate(character, timestep, min(seconds, 2.0), contacts)
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--character", default="humanoid")
    parser.add_argument("--device", default=None)
    parser.add_argument("--envs", type=int, nargs="+", default=[1, 16, 256])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--contacts", action="store_true")
    parser.add_argument("--terrain", choices=["flat", "perlin"], default="flat")
    parser.add_argument("--block-dim", type=int, default=None)
    args = parser.parse_args()
    for envs in args.envs:
        print(json.dumps(bench_physics(args.character, args.device, envs, args.seconds, contacts=args.contacts, terrain=args.terrain,
                                       block_dim=args.block_dim)))


if __name__ == "__main__":
    main()

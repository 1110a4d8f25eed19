"""Physics throughput: env-substeps/s and env-control-steps/s of the Simulator, and on CPU MuJoCo's
mj_step rate for the same model and step in the same run (single thread, MuJoCo's implicit
integrator, contacts as ours; see `mujoco_rate`). `profile` adds the time per pipeline stage (one
stage per kernel of pipeline.py): Warp's kernel activity timing on CUDA, each launch timed on CPU.
The `fallen` state drops the characters from random poses and lets them settle a second as ragdolls
before timing: lying characters carry many more contact rows than standing ones.

    python -m warp_regail.tools.bench --character humanoid --device cpu --envs 1 16 256 [--contacts [--terrain perlin]]
        [--state fallen] [--profile] [--pgs thread|block] [--env-minor] [--fused [--threads N] [--lanes L] [--max-registers R]]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import warp as wp

from warp_regail import load_character
from warp_regail.sim.simulator import PGS_VARIANTS, Simulator
from warp_regail.sim.terrain import Terrain, TerrainConfig
from warp_regail.tools.stress import lift_clear_of_ground
from warp_regail.tools.validate import random_states

SETTLE_SECONDS = 1.0  # fallen state: ragdoll time on the ground before timing
FALL_CLEARANCE = 0.05  # m: the lowest ground slot of a random pose starts this high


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


def stage_profile(simulator, control_steps: int) -> dict:
    """{stage: {"launches", "us_per_substep", "share"}} over `control_steps` replays of the recorded
    control step (not its graph: each kernel is timed alone). A stage is a kernel of the pipeline; its
    launches per substep are summed (joint_limit_rows and the solve run twice per substep)."""
    launches = simulator.control_step_launches
    if wp.get_device(simulator.device).is_cuda:
        wp.timing_begin(cuda_filter=wp.TIMING_KERNEL)
        for _ in range(control_steps):
            for launch in launches:
                launch.launch()
        activities = wp.timing_end()
        if len(activities) != control_steps * len(launches):
            raise RuntimeError(f"{len(activities)} kernel activities for {control_steps * len(launches)} launches")
        elapsed = [activity.elapsed * 1e-3 for activity in activities]
    else:
        elapsed = []
        for _ in range(control_steps):
            for launch in launches:
                start = time.perf_counter()
                launch.launch()  # CPU launches return when the kernel is done
                elapsed.append(time.perf_counter() - start)
    stages = {}
    for launch, seconds in zip(launches * control_steps, elapsed):
        stage = stages.setdefault(launch.kernel.key, {"launches": 0, "seconds": 0.0})
        stage["launches"] += 1
        stage["seconds"] += seconds
    substeps = control_steps * simulator.substeps
    total = sum(stage["seconds"] for stage in stages.values())
    return {name: {"launches": stage["launches"] / substeps, "us_per_substep": 1e6 * stage["seconds"] / substeps,
                   "share": stage["seconds"] / total} for name, stage in stages.items()}


def profile_table(profile: dict) -> str:
    """The stage profile as a text table, the slowest stage first."""
    lines = [f"{'stage':<28}{'launches':>9}{'us/substep':>12}{'share':>8}"]
    for name, stage in sorted(profile.items(), key=lambda item: -item[1]["us_per_substep"]):
        lines.append(f"{name:<28}{stage['launches']:>9.3g}{stage['us_per_substep']:>12.1f}{100 * stage['share']:>7.1f}%")
    lines.append(f"{'total':<28}{sum(s['launches'] for s in profile.values()):>9.3g}"
                 f"{sum(s['us_per_substep'] for s in profile.values()):>12.1f}{100.0:>7.1f}%")
    return "\n".join(lines)


def fall(simulator, rng, field):
    """Random poses (angles inside the limits, any root orientation) a little above the ground, dropped
    and settled SETTLE_SECONDS with the servos off."""
    character, envs = simulator.character, simulator.num_envs
    q, _ = random_states(character, rng, envs)
    if field is not None:
        q[:, 2] += field.surface(q[:, :3])[0]
    lift_clear_of_ground(simulator, q, FALL_CLEARANCE)
    shape = (envs, character.num_dofs)
    simulator.set_targets(np.zeros(shape), np.zeros(shape), np.zeros(shape))
    for _ in range(round(SETTLE_SECONDS / (simulator.timestep * simulator.substeps))):
        simulator.step()


def bench_physics(character, device: str | None = None, envs: int = 1, seconds: float = 2.0, timestep: float = 1.0 / 240.0,
                  substeps: int = 8, contacts: bool = False, terrain: str = "flat", block_dim: int | None = None,
                  state: str = "standing", profile: bool = False, pgs: str | None = None, env_minor: bool = False,
                  fused: bool = False, threads: int = 1, lanes: int | None = None, max_registers: int | None = None) -> dict:
    """Steady-state rates with servos at random targets and gains inside their ranges, gravity on;
    with `contacts` the character starts standing on the ground (plane, or a Perlin heightfield), or
    with `state` "fallen" lying on it after a fall (see `fall`), servos off. `block_dim`, `pgs`, `env_minor`, `fused`, `threads`, `lanes` and `max_registers` are the
    Simulator's (block_dim None: its default for the device); `profile` adds "profile" (stage_profile) over a
    tenth of the timed steps."""
    if isinstance(character, str):
        character = load_character(character)
    if state not in ("standing", "fallen"):
        raise ValueError(f"state must be 'standing' or 'fallen', got {state!r}")
    if state == "fallen" and not contacts:
        raise ValueError("the fallen state needs contacts")
    field = Terrain(TerrainConfig(kind="perlin"), envs, device) if contacts and terrain == "perlin" else None
    simulator = Simulator(character, envs, device=device, timestep=timestep, substeps=substeps, contacts=contacts, terrain=field,
                          block_dim=block_dim, pgs=pgs, env_minor=env_minor, fused=fused,
                          threads=threads, lanes=lanes, max_registers=max_registers)
    rng = np.random.default_rng(0)
    if state == "fallen":
        fall(simulator, rng, field)
    elif field is not None:
        q = np.tile(character.rest_q(), (envs, 1))
        q[:, 2] += field.surface(np.zeros((envs, 3)))[0] + 0.05
        simulator.set_state(q, np.zeros((envs, character.nv)))
    device = simulator.device
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    shape = (envs, character.num_dofs)
    gain = 1.0 if state == "standing" else 0.0  # fallen characters stay ragdolls: servos at random gains kick them up
    controls = [(rng.uniform(lower, upper, shape), gain * rng.uniform(0, 1, shape) * character.dof_array("stiffness_max"),
                 gain * rng.uniform(0, 1, shape) * character.dof_array("damping_max")) for _ in range(8)]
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
        "pgs": simulator.pgs,
        "env_minor": simulator.env_minor,
        "fused": simulator.fused,
        "threads": simulator.threads,
        "lanes": simulator.lanes,
        "envs_per_block": simulator.envs_per_block,
        "max_registers": simulator.max_registers,
        "timestep_s": timestep,
        "substeps": substeps,
        "control_steps": steps,
        "seconds": elapsed,
        "env_substeps_per_s": envs * substeps * steps / elapsed,
        "env_control_steps_per_s": envs * steps / elapsed,
        "contacts": contacts,
        "terrain": terrain if contacts else "none",
        "state": state,
    }
    if contacts:
        result["contacts_per_env"] = float(simulator.contact_count.numpy().mean())  # 3 rows each, at the last substep
    if profile:
        result["profile"] = stage_profile(simulator, max(1, steps // 10))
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
    parser.add_argument("--state", choices=["standing", "fallen"], default="standing")
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--pgs", choices=PGS_VARIANTS, default=None)
    parser.add_argument("--env-minor", action="store_true")
    parser.add_argument("--fused", action="store_true")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--lanes", type=int, default=None)
    parser.add_argument("--max-registers", type=int, default=None)
    args = parser.parse_args()
    for envs in args.envs:
        result = bench_physics(args.character, args.device, envs, args.seconds, contacts=args.contacts or args.state == "fallen",
                               terrain=args.terrain, block_dim=args.block_dim, state=args.state, profile=args.profile,
                               pgs=args.pgs, env_minor=args.env_minor, fused=args.fused,
                               threads=args.threads, lanes=args.lanes, max_registers=args.max_registers)
        if args.profile:
            print(profile_table(result["profile"]))
        print(json.dumps(result))


if __name__ == "__main__":
    main()

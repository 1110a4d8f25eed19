"""A character's stress test before training: random servo targets and gains (0 and max among them)
on flat or Perlin ground, optionally with cubes thrown at it; envs that go non-finite are detected,
reset and counted, never propagated."""

from __future__ import annotations

import numpy as np
import torch
import warp as wp

from ..assets.reader import load_character
from ..sim.projectiles import throw_at
from ..sim.simulator import PGS_ITERATIONS, Simulator
from ..sim.terrain import Terrain, TerrainConfig

THROW_INTERVAL = 30  # control steps between throws (1 s at 30 Hz)
THROW_DISTANCE = 1.5  # m from the aimed-at link
THROW_SPEED = (3.0, 8.0)  # m/s
CUBE_SIZE = (0.1, 0.3)  # m, edge
CUBE_MASS = (1.0, 10.0)  # kg


def random_throw(sim, rng):
    """A cube per env at a random link, from a random side, slightly above it."""
    envs = sim.num_envs
    throw_at(sim, rng.integers(0, sim.character.num_links, envs), rng.uniform(0.0, 2.0 * np.pi, envs), rng.uniform(0.1, 0.5, envs),
             THROW_DISTANCE, rng.uniform(*THROW_SPEED, envs), rng.uniform(*CUBE_SIZE, envs), rng.uniform(*CUBE_MASS, envs),
             spin=rng.normal(0.0, 3.0, (envs, 3)))


def lift_clear_of_ground(sim, q, clearance: float):
    """Raise each env's root (q, modified in place) so that its lowest ground slot is `clearance` (m) clear,
    and set that state at rest."""
    envs = sim.num_envs
    sim.set_state(q, np.zeros((envs, sim.character.nv)))
    sim.collide()
    distance = sim.contact_distance("ground").cpu().numpy()
    lowest = distance.argmin(axis=1)
    rise = sim.slot_normal.numpy()[np.arange(envs), sim.slots.ranges["ground"].start + lowest, 2]  # distance gained per metre up
    q[:, 2] += (clearance - distance[np.arange(envs), lowest]) / rise
    sim.set_state(q, np.zeros((envs, sim.character.nv)))


def stress(character_name_or_path: str, envs: int, steps: int, terrain: str = "flat", device: str | None = None,
           seed: int = 0, projectiles: bool = False, pgs_iterations: int = PGS_ITERATIONS, physics_hz: float = 240.0,
           fused: bool = False) -> dict:
    """`steps` control steps of 1/30 s, each round(physics_hz / 30) substeps of h = 1 / physics_hz; `fused`: the
    Simulator's fused control step."""
    character = load_character(character_name_or_path)
    field = Terrain(TerrainConfig(kind=terrain, seed=seed), envs, device)
    sim = Simulator(character, envs, device, contacts=True, terrain=field if terrain == "perlin" else None,
                    projectiles=int(projectiles), pgs_iterations=pgs_iterations, timestep=1.0 / physics_hz,
                    substeps=max(1, round(physics_hz / 30.0)), fused=fused)
    rng = np.random.default_rng(seed)
    rest = np.tile(character.rest_q(), (envs, 1))
    rest[:, 2] += field.surface(np.zeros((envs, 3)))[0]
    lift_clear_of_ground(sim, rest, 0.02)  # on a hill one foot is below the height under the root
    start_q = torch.tensor(rest, dtype=torch.float32, device=sim.q.device)
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    kp_max, kd_max = character.dof_array("stiffness_max"), character.dof_array("damping_max")
    shape = (envs, character.num_dofs)
    deepest = {kind: 0.0 for kind in sim.slots.ranges}
    nonfinite, worst_limit, worst_torque, throws = 0, 0.0, 0.0, 0
    torque_limit = torch.tensor(character.dof_array("torque_limit"), dtype=torch.float32, device=sim.q.device)
    if wp.get_device(sim.device).is_cuda:  # torch on Warp's stream: reads and resets are ordered with the kernels
        torch.cuda.set_stream(wp.stream_to_torch(wp.get_stream(sim.device)))
    for step in range(steps):
        if projectiles and step % THROW_INTERVAL == 0:
            random_throw(sim, rng)
            throws += envs
        # Gains drawn from {0, uniform, max} so that the extremes are exercised as often as the middle.
        pick = rng.integers(0, 3, shape)
        scale = np.where(pick == 0, 0.0, np.where(pick == 1, rng.uniform(0.0, 1.0, shape), 1.0))
        sim.set_targets(rng.uniform(lower, upper, shape), scale * kp_max, scale * kd_max)
        sim.step()
        bad = ~(torch.isfinite(sim.q).all(dim=1) & torch.isfinite(sim.qd).all(dim=1)
                & torch.isfinite(sim.projectile_transform).all(dim=(1, 2)) & torch.isfinite(sim.projectile_velocity).all(dim=(1, 2)))
        count = int(bad.sum().item())
        if count:
            nonfinite += count
            sim.q[bad] = start_q[bad]
            sim.qd[bad] = 0.0
            sim.projectile_active[bad] = 0
            sim.reset_envs(bad.to(torch.int32))
        good = (~bad).cpu().numpy()
        distances = sim.slot_deepest.numpy()[good]  # every substep's deepest, one host copy per step, split by slot kind
        sim.clear_deepest()
        for kind, slots in sim.slots.ranges.items():
            distance = distances[:, slots]
            deepest[kind] = max(deepest[kind], float(-distance.min()) if distance.size else 0.0)
        angles = sim.q.cpu().numpy()[good, 7:]
        if angles.size:
            worst_limit = max(worst_limit, float(np.maximum(lower - angles, angles - upper).max()))
            # the servo torque applied over each control step's last substep, against its limit
            worst_torque = max(worst_torque, float((sim.applied_torque[~bad].abs() / torque_limit).max()))
    return {"character": character.name, "envs": envs, "control_steps": steps, "env_steps": envs * steps,
            "terrain": terrain, "device": sim.device, "physics_hz": physics_hz, "pgs_iterations": pgs_iterations, "fused": fused, "cubes_thrown": throws, "nonfinite_envs": nonfinite,
            "worst_penetration_m": max(max(deepest.values()), 0.0),
            **{f"worst_{kind}_penetration_m": max(value, 0.0) for kind, value in deepest.items()},
            "worst_limit_violation_rad": max(worst_limit, 0.0), "worst_torque_ratio": worst_torque,
            "contact_capacity": sim.contact_slot.shape[1],
            "contact_overflow": int(sim.contact_overflow.numpy().sum())}  # a running count over every substep

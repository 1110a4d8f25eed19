"""Throwing the simulator's cubes at the character (the paper's projectile comparison, §6.2)."""

from __future__ import annotations

import numpy as np

BACK_OFF_M = 0.25  # how far a start that overlaps the character moves back, per try
BACK_OFF_STEPS = 12


def clear_of_ground(sim, points: np.ndarray, clearance: np.ndarray) -> np.ndarray:
    """Points (num_envs, 3) raised until they are `clearance` (m) above the terrain or the ground plane:
    a cube must not start inside the ground (on hills the start beside a low link can be underground)."""
    if sim.terrain is not None:
        height, _ = sim.terrain.surface(points)
        return np.concatenate([points[:, :2], np.maximum(points[:, 2], height + clearance)[:, None]], axis=1)
    normal = np.asarray(sim.ground_normal, dtype=np.float64)
    gap = points @ normal - sim.ground_offset
    return points + np.maximum(clearance - gap, 0.0)[:, None] * normal


def throw_at(sim, link, heading, elevation, distance, speed, size, mass, spin=None):
    """Throw one cube per env at a link: from `distance` (m) away along the world heading (rad) and
    elevation (rad) seen from the link's origin, at `speed` (m/s) on the ballistic path that reaches it;
    edge `size` (m), `mass` (kg), angular velocity `spin` (num_envs, 3) rad/s. Every argument but `sim`
    is a scalar or one value per env. A start inside the ground is raised above it, one that overlaps
    the character (a limb in the way) moves back along the line of sight."""
    envs = sim.num_envs
    per_env = lambda value: np.broadcast_to(np.asarray(value, dtype=np.float64), (envs,))
    link, heading, elevation = per_env(link).astype(int), per_env(heading), per_env(elevation)
    if np.any(link < 0) or np.any(link >= sim.character.num_links):
        raise ValueError(f"link index out of range 0..{sim.character.num_links - 1}: {link}")
    aim = sim.link_transform.cpu().numpy()[np.arange(envs), link, :3].astype(np.float64)
    direction = np.stack([np.cos(elevation) * np.cos(heading), np.cos(elevation) * np.sin(heading), np.sin(elevation)], axis=1)
    offset = per_env(distance).copy()
    spin = np.zeros((envs, 3)) if spin is None else np.asarray(spin, dtype=np.float64).reshape(envs, 3)
    for _ in range(BACK_OFF_STEPS):
        start = clear_of_ground(sim, aim + offset[:, None] * direction, 0.5 * np.sqrt(3.0) * per_env(size) + sim.contact_margin)
        flight = (np.linalg.norm(aim - start, axis=1) / per_env(speed))[:, None]
        velocity = (aim - start) / flight - 0.5 * np.asarray(sim.gravity, dtype=np.float64) * flight
        sim.set_projectiles(start[:, None], velocity[:, None], per_env(size)[:, None], per_env(mass)[:, None],
                            angular_velocity=spin[:, None])
        sim.collide()
        overlapping = sim.contact_distance("projectile").min(dim=1).values.cpu().numpy() < sim.contact_margin
        if not overlapping.any():
            return
        offset[overlapping] += BACK_OFF_M
    raise ValueError(f"no start clear of the character within {BACK_OFF_STEPS * BACK_OFF_M} m behind the requested one "
                     f"for envs {np.flatnonzero(overlapping).tolist()}")

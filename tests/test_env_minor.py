"""Simulator(env_minor=True): the per-env arrays stored with the env index fastest step exactly as env-major ones."""

import numpy as np
import pytest
import warp as wp

from warp_regail import load_character
from warp_regail.sim.model import per_env_zeros
from warp_regail.sim.projectiles import throw_at
from warp_regail.sim.simulator import Simulator
from warp_regail.sim.terrain import Terrain, TerrainConfig
from warp_regail.tools.stress import lift_clear_of_ground


def test_per_env_zeros_puts_the_env_index_fastest(device):
    array = per_env_zeros((5, 3, 2), wp.vec3, device, env_minor=True)
    assert array.shape == (5, 3, 2)
    assert array.strides == (12, 12 * 5 * 2, 12 * 5)
    assert per_env_zeros((5, 3), float, device).strides == (12, 4)


@pytest.mark.parametrize("name, pgs", [("humanoid", "thread"), ("quadruped", "thread"), ("humanoid", "block")])
def test_env_minor_steps_bitwise_as_env_major(device, name, pgs):
    """Random poses dropped on Perlin ground at random targets and full gains (servo and joint-limit rows), a cube
    thrown at each character's torso, with either PGS kernel: after one and after five control steps q, qd, the
    applied torques, the constraint impulses and the contacts are the same bits in both layouts (on CUDA, after one
    step, within float rounding and the impulses within 1 % of the largest), and every env touched the ground."""
    character = load_character(name)
    envs, rng = 3, np.random.default_rng(1)
    q = np.tile(character.rest_q(), (envs, 1))
    q[:, 7:] = rng.uniform(character.dof_array("lower"), character.dof_array("upper"), (envs, character.num_dofs))
    target = rng.uniform(character.dof_array("lower"), character.dof_array("upper"), (envs, character.num_dofs))
    gains = [np.tile(character.dof_array(gain), (envs, 1)) for gain in ("stiffness_max", "damping_max")]
    results = []
    for env_minor in (False, True):
        terrain = Terrain(TerrainConfig(kind="perlin"), envs, device)
        sim = Simulator(character, envs, device, contacts=True, terrain=terrain, projectiles=1, pgs=pgs,
                        env_minor=env_minor)
        assert (sim.state.qd.strides[0] == 4) == env_minor and (sim.row_active.strides[0] == 4) == env_minor
        q_start = q.copy()
        q_start[:, 2] += terrain.surface(q_start[:, :3])[0]
        lift_clear_of_ground(sim, q_start, -0.005)
        throw_at(sim, link=1, heading=0.5, elevation=0.2, distance=0.5, speed=5.0, size=0.2, mass=3.0)
        sim.set_targets(target, *gains)
        sim.step()
        first = snapshot(sim)
        for _ in range(4):
            sim.step()
        assert sim.contact_count.numpy().min() > 0
        results.append((first, snapshot(sim)))
    (first_major, last_major), (first_minor, last_minor) = results
    for key, major in first_major.items():
        minor = first_minor[key]
        assert np.all(np.isfinite(major))
        if device == "cpu":
            assert np.array_equal(major, minor)
        elif key == "row_impulse":  # row impulses: PGS splits a contact's impulse over its rows as rounding leads it (measured 6e-4)
            np.testing.assert_allclose(minor, major, atol=1e-2 * np.abs(major).max())
        else:  # each thread order inlines its own copy of a stage, which NVRTC may contract into FMAs differently
            np.testing.assert_allclose(minor, major, rtol=1e-3, atol=1e-4)
    for key, major in last_major.items():  # on CUDA five contact-rich steps grow those roundings
        assert np.all(np.isfinite(last_minor[key]))  # (measured after five: 2.5e-2 rad/s in one quadruped's qd)
        assert device != "cpu" or np.array_equal(major, last_minor[key])


def snapshot(sim) -> dict:
    """What the two layouts must agree on: q, qd, the applied torques, the constraint impulses and the contacts."""
    return {"q": sim.q.cpu().numpy(), "qd": sim.qd.cpu().numpy(), "applied_torque": sim.applied_torque.cpu().numpy(),
            "row_impulse": sim.row_impulse.numpy(), "contact_slot": sim.contact_slot.numpy(),
            "cube": sim.projectile_transform.cpu().numpy()}

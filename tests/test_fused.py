"""Simulator(fused=True): the control step as one kernel (sim/fused.py) steps as the recorded pipeline does."""

import numpy as np
import pytest
import warp as wp
from conftest import cpu_block_lanes

from warp_regail import load_character
from warp_regail.sim.projectiles import throw_at
from warp_regail.sim.simulator import Simulator
from warp_regail.sim.terrain import Terrain, TerrainConfig
from warp_regail.tools.stress import lift_clear_of_ground


def dropped(character, envs, device, fused, env_minor, threads=1, rng_seed=1, lanes=None, pgs="thread"):
    """Random poses inside the limits, just touching Perlin ground, a cube thrown at the torso, random targets at
    full gains (servo, joint-limit and contact rows in every solve)."""
    rng = np.random.default_rng(rng_seed)
    q = np.tile(character.rest_q(), (envs, 1))
    q[:, 7:] = rng.uniform(character.dof_array("lower"), character.dof_array("upper"), (envs, character.num_dofs))
    qd = rng.normal(0.0, 0.5, (envs, character.nv))
    target = rng.uniform(character.dof_array("lower"), character.dof_array("upper"), (envs, character.num_dofs))
    gains = [np.tile(character.dof_array(gain), (envs, 1)) for gain in ("stiffness_max", "damping_max")]
    terrain = Terrain(TerrainConfig(kind="perlin"), envs, device)
    sim = Simulator(character, envs, device, timestep=1.0 / 120.0, substeps=4, contacts=True, terrain=terrain,
                    projectiles=1, env_minor=env_minor, pgs=pgs, fused=fused, threads=threads, lanes=lanes,
                    block_dim=1 if lanes and not wp.get_device(device).is_cuda else None)
    q[:, 2] += terrain.surface(q[:, :3])[0]
    lift_clear_of_ground(sim, q, -0.005)
    sim.set_state(q, qd)
    throw_at(sim, link=1, heading=0.5, elevation=0.2, distance=0.5, speed=5.0, size=0.2, mass=3.0)
    sim.set_targets(target, *gains)
    return sim


def step_results(sim, steps):
    for _ in range(steps):
        sim.step()
    return {"q": sim.q.cpu().numpy(), "qd": sim.qd.cpu().numpy(), "applied_torque": sim.applied_torque.cpu().numpy(),
            "row_impulse": sim.row_impulse.numpy(), "contact_count": sim.contact_count.numpy(),
            "cube": sim.projectile_transform.cpu().numpy()}


@pytest.mark.parametrize("name, env_minor, lanes, pgs", [("humanoid", False, None, "thread"), ("quadruped", True, None, "thread"),
                                                         ("humanoid", False, 4, "thread"), ("quadruped", False, 32, "block"),
                                                         ("humanoid", False, 64, "thread")])
def test_fused_control_step_steps_as_the_pipeline(device, name, env_minor, lanes, pgs):
    """From random states with contacts, joint limits and a cube: on the CPU five control steps of the fused kernel
    (its 3 envs split over 2 threads, without lanes) are the same bits as the pipeline's launches; on CUDA, where the compiler
    may contract the inlined arithmetic differently, one control step agrees to 1e-4 of the largest |q|, |qd|
    (both with the thread PGS). Every env is in contact, so the solve's every kind of row ran. With `lanes`, the
    lanes of the fused kernel run as Warp's CPU fibers (a stage that read another lane's output before the
    barrier would read stale values): 4 lanes, 8 envs to a block, of which 5 have no env (they only meet the
    barriers); 32 lanes, a block per env, with the block PGS (its lanes share each row's residual updates); 64,
    more lanes than the solve's stages spread over (constraints.ROW_LANES)."""
    character = load_character(name)
    cuda = wp.get_device(device).is_cuda
    # Warp's CPU blocks share one arena (Simulator refuses threads with lanes)
    steps, threads = (1, 1) if cuda else (5, 1 if lanes else 2)
    reference = step_results(dropped(character, 3, device, False, env_minor), steps)
    with cpu_block_lanes(lanes or 1):
        fused = step_results(dropped(character, 3, device, True, env_minor, threads, lanes=lanes, pgs=pgs), steps)
    assert reference["contact_count"].min() > 0
    for key in reference:
        assert np.all(np.isfinite(reference[key])), key
        if cuda:
            if key in ("q", "qd"):
                scale = np.abs(reference[key]).max()
                assert np.abs(fused[key] - reference[key]).max() <= 1e-4 * scale, key
        else:
            assert np.array_equal(fused[key], reference[key]), key



def test_threads_need_the_fused_step_on_the_cpu(device):
    with pytest.raises(ValueError, match="threads=2 needs fused=True"):
        Simulator(load_character("humanoid"), 4, device, threads=2)


def test_lanes_do_not_run_on_cpu_threads():
    with pytest.raises(ValueError, match="threads=2 with lanes=4: Warp's CPU blocks share one shared-memory arena"):
        Simulator(load_character("humanoid"), 4, "cpu", fused=True, threads=2, lanes=4)


def test_max_registers_need_the_fused_step(device):
    with pytest.raises(ValueError, match="max_registers=128 needs fused=True and 16 <= max_registers <= 255"):
        Simulator(load_character("humanoid"), 4, device, max_registers=128)


@pytest.mark.parametrize("fused, lanes", [(False, 32), (True, 0), (True, 2048)])
def test_lanes_need_the_fused_step_and_a_block_size(device, fused, lanes):
    with pytest.raises(ValueError, match=f"lanes={lanes} needs fused=True and 1 <= lanes <= 1024"):
        Simulator(load_character("humanoid"), 4, device, fused=fused, lanes=lanes)

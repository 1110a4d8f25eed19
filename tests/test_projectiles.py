"""Projectile cubes: free rigid bodies thrown at the character (the paper's §6.2 comparison)."""

import math
import os

import numpy as np
import pytest

from conftest import DATA
from warp_regail import load_character
from warp_regail.sim.projectiles import throw_at
from warp_regail.assets.rotations import quat_to_matrix
from warp_regail.sim.simulator import Simulator

G = 9.81
SPINNING_CUBE_PENETRATION_M = 0.015  # measured 1.18 cm: a cube edge against a limb is not a slot


def character_momentum(character, sim) -> np.ndarray:
    """Σ m v_com over the links, (num_envs, 3), from the simulator's link poses and velocities."""
    pose = sim.link_transform.cpu().numpy().astype(np.float64)
    linear = sim.link_linear_velocity.cpu().numpy().astype(np.float64)
    angular = sim.link_angular_velocity.cpu().numpy().astype(np.float64)
    total = np.zeros((sim.num_envs, 3))
    for i, link in enumerate(character.links):
        quat_wxyz = np.concatenate([pose[:, i, 6:7], pose[:, i, 3:6]], axis=1)
        arm = np.einsum("nij,j->ni", quat_to_matrix(quat_wxyz), link.com)
        total += link.mass * (linear[:, i] + np.cross(angular[:, i], arm))
    return total


def chest_centre(character, sim) -> np.ndarray:
    """World centre of the chest capsule of env 0."""
    shape = next(s for s in character.shapes if s.name == "chest")
    pose = sim.link_transform.cpu().numpy()[0].astype(np.float64)
    rotation = quat_to_matrix(np.concatenate([pose[shape.link, 6:7], pose[shape.link, 3:6]]))
    return pose[shape.link, :3] + rotation @ shape.pos


def test_cube_thrown_at_the_chest_conserves_linear_momentum(device):
    character = load_character("humanoid")
    sim = Simulator(character, 1, device, contacts=True, gravity=False, projectiles=1)
    q = character.rest_q()[None].copy()
    q[0, 2] += 1.0  # in the air: no ground contact
    sim.set_state(q, np.zeros((1, character.nv)))
    kp, kd = character.dof_array("stiffness_max"), character.dof_array("damping_max")
    sim.set_targets(np.zeros((1, character.num_dofs)), 0.5 * kp[None], 0.5 * kd[None])
    mass, speed = 5.0, 5.0
    start = chest_centre(character, sim) + [0.6, 0.0, 0.0]  # in front of the chest (the character faces +x)
    sim.set_projectiles(start[None, None], [[[-speed, 0.0, 0.0]]], [[0.2]], [[mass]])
    initial = np.array([-mass * speed, 0.0, 0.0])
    worst_error, deepest = 0.0, 0.0
    for _ in range(20):
        sim.step()
        cube = mass * sim.projectile_velocity.cpu().numpy()[0, 0, :3].astype(np.float64)
        total = character_momentum(character, sim)[0] + cube
        worst_error = max(worst_error, np.linalg.norm(total - initial) / np.linalg.norm(initial))
        deepest = max(deepest, -float(sim.contact_distance("projectile").min()))
    hit = character_momentum(character, sim)[0]
    print(f"momentum error {worst_error:.2e}, character {hit}, deepest {deepest:.4f} m")
    assert -hit[0] >= 0.5 * mass * speed  # the cube hit: the character took most of its momentum
    assert worst_error <= 0.01
    assert deepest <= 0.02


def cube_scene(device, theta_deg=0.0, friction=1.0, height=0.0):
    """A cube on a plane tilted by theta about y (downhill towards +x), face down; the box character parked far away."""
    character = load_character(os.path.join(DATA, "box.xml"))
    theta = math.radians(theta_deg)
    normal = np.array([math.sin(theta), 0.0, math.cos(theta)])
    sim = Simulator(character, 1, device, contacts=True, ground_normal=normal, friction=friction, projectiles=1)
    q = character.rest_q()[None].copy()
    q[0, 0:3] = [0.0, 5.0, 1.0]  # far from the cube; it settles on its own
    sim.set_state(q, np.zeros((1, character.nv)))
    size = 0.2
    sim.set_projectiles((normal * (size / 2 + height))[None, None], np.zeros((1, 1, 3)), [[size]], [[2.0]])
    tilt = np.array([0.0, math.sin(theta / 2), 0.0, math.cos(theta / 2)])  # x, y, z, w: face down on the slope
    sim.projectile_transform[0, 0, 3:] = sim.projectile_transform.new_tensor(tilt)
    return sim, normal, size


def test_cube_dropped_on_the_ground_settles_without_drift(device):
    sim, _, size = cube_scene(device, height=0.3)
    path, deepest = [], 0.0
    for step in range(300):
        sim.step()
        path.append(sim.projectile_transform.cpu().numpy()[0, 0, :3].astype(np.float64))
        if step >= 30:
            deepest = max(deepest, -float(sim.contact_distance("projectile").min()))
    path = np.array(path)
    assert deepest <= 0.005
    assert np.abs(path[-1, 2] - size / 2) <= 0.005
    assert np.linalg.norm(path[-1] - path[60]) <= 1e-3  # resting from 2 s to 10 s, no drift


@pytest.mark.parametrize("theta_deg, friction", [(40.0, 0.5), (20.0, 0.5)])
def test_cube_on_an_incline_sticks_or_slides_as_coulomb_says(device, theta_deg, friction):
    sim, normal, _ = cube_scene(device, theta_deg, friction)
    downhill = np.array([math.cos(math.radians(theta_deg)), 0.0, -math.sin(math.radians(theta_deg))])
    travel = []
    for _ in range(30):
        sim.step()
        travel.append(float(sim.projectile_transform.cpu().numpy()[0, 0, :3] @ downhill))
    theta = math.radians(theta_deg)
    expected = G * (math.sin(theta) - friction * math.cos(theta))
    if expected <= 0.0:
        assert abs(travel[-1] - travel[0]) <= 1e-3
        return
    # Fit s = s0 + v0 t + a t²/2 over the second half second (contact established).
    t = np.arange(1, 31) / 30.0
    a = 2.0 * np.polyfit(t[15:], travel[15:], 2)[0]
    assert abs(a - expected) <= 0.05 * expected


def test_projectile_input_errors():
    with pytest.raises(ValueError, match="contacts"):
        Simulator("humanoid", 1, "cpu", projectiles=1)
    sim = Simulator(load_character(os.path.join(DATA, "box.xml")), 2, "cpu", contacts=True, projectiles=1)
    with pytest.raises(ValueError, match="shape"):
        sim.set_projectiles(np.zeros((1, 1, 3)), np.zeros((2, 1, 3)), np.ones((2, 1)), np.ones((2, 1)))
    with pytest.raises(ValueError, match="> 0"):
        sim.set_projectiles(np.zeros((2, 1, 3)), np.zeros((2, 1, 3)), np.zeros((2, 1)), np.ones((2, 1)))


def test_throws_start_above_the_terrain_on_a_path_through_the_link(device):
    from warp_regail.sim.terrain import Terrain, TerrainConfig

    character = load_character("humanoid")
    envs = 16
    terrain = Terrain(TerrainConfig(kind="perlin", seed=3), envs, device)
    sim = Simulator(character, envs, device, contacts=True, terrain=terrain, projectiles=1)
    q = np.tile(character.rest_q(), (envs, 1))
    q[:, 2] += terrain.surface(np.zeros((envs, 3)))[0]
    sim.set_state(q, np.zeros((envs, character.nv)))
    foot, size, speed = character.link_index("right_foot"), 0.3, 6.0
    throw_at(sim, foot, np.linspace(0.0, 2.0 * np.pi, envs, endpoint=False), 0.0, 1.5, speed, size, 2.0)
    start = sim.projectile_transform.cpu().numpy()[:, 0, :3].astype(np.float64)
    velocity = sim.projectile_velocity.cpu().numpy()[:, 0, :3].astype(np.float64)
    height, _ = terrain.surface(start)
    assert np.all(start[:, 2] - height >= 0.5 * math.sqrt(3.0) * size - 1e-4)  # no corner underground, whatever the spin
    aim = sim.link_transform.cpu().numpy()[:, foot, :3].astype(np.float64)
    flight = np.linalg.norm(aim - start, axis=1, keepdims=True) / speed
    reached = start + velocity * flight + 0.5 * np.asarray(character.gravity) * flight ** 2
    assert np.abs(reached - aim).max() <= 1e-4


def test_a_throw_that_starts_inside_the_character_backs_off(device):
    character = load_character("humanoid")
    sim = Simulator(character, 2, device, contacts=True, gravity=False, projectiles=1)
    q = np.tile(character.rest_q(), (2, 1))
    q[:, 2] += 1.0
    sim.set_state(q, np.zeros((2, character.nv)))
    torso = character.link_index("torso")
    throw_at(sim, torso, [0.0, 1.5], 0.0, 0.05, 4.0, 0.2, 3.0)  # 5 cm from the torso's origin: inside the body
    sim.collide()
    assert float(sim.contact_distance("projectile").min()) >= sim.contact_margin
    start = sim.projectile_transform.cpu().numpy()[:, 0, :3].astype(np.float64)
    aim = sim.link_transform.cpu().numpy()[:, torso, :3].astype(np.float64)
    assert np.all(np.linalg.norm(start - aim, axis=1) > 0.25)


def test_spinning_cubes_thrown_at_the_legs_stay_out_of_them(device):
    """A cube spinning at 40 rad/s brings a corner, an edge or a tilting face into a limb away from the
    limb's closest point within one substep. 32 throws at the shins and thighs of a floating humanoid at
    max gains, every substep checked, bounded at 1.5 cm (this scenario reads 1.2 cm with or without the
    corner and capsule-point slots; the stress runs are where those slots mattered)."""
    character = load_character("humanoid")
    envs = 32
    sim = Simulator(character, envs, device, contacts=True, gravity=False, projectiles=1)
    q = np.tile(character.rest_q(), (envs, 1))
    q[:, 2] += 1.0
    sim.set_state(q, np.zeros((envs, character.nv)))
    kp, kd = character.dof_array("stiffness_max"), character.dof_array("damping_max")
    sim.set_targets(np.zeros((envs, character.num_dofs)), np.tile(kp, (envs, 1)), np.tile(kd, (envs, 1)))
    rng = np.random.default_rng(3)
    legs = [i for i, link in enumerate(character.links) if "shin" in link.name or "thigh" in link.name]
    spin = rng.normal(size=(envs, 3))
    spin *= 40.0 / np.linalg.norm(spin, axis=1, keepdims=True)
    throw_at(sim, np.array(legs * envs)[:envs], rng.uniform(0.0, 2.0 * np.pi, envs), rng.uniform(-0.3, 0.3, envs), 0.6, 8.0,
             0.3, 3.0, spin=spin)
    sim.clear_deepest()
    for _ in range(15):
        sim.step()
    deepest = -float(sim.deepest_contact_distance("projectile").min())
    print(f"spinning cubes into the legs: deepest {deepest:.4f} m")
    assert deepest <= SPINNING_CUBE_PENETRATION_M

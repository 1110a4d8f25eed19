"""Contacts and terrain: behavioural tests (MuJoCo's soft contacts are not an equality oracle)."""

import math
import os

import numpy as np
import pytest

from conftest import DATA
from warp_regail import load_character
from warp_regail.simulator import Simulator
from warp_regail.terrain import Terrain, TerrainConfig

BOX = os.path.join(DATA, "box.xml")
G = 9.81
RESTING_PENETRATION_M = 0.005
FOOT_PENETRATION_M = 0.01
JOINT_JITTER_RAD_S = 0.1  # documented: standing still under max gains, no joint moves faster than this


def box_on_plane(device, theta_deg=0.0, friction=1.0, terrain=None, height=0.0):
    """The box resting on a plane tilted by theta about y (downhill towards +x), its face on the plane."""
    character = load_character(BOX)
    theta = math.radians(theta_deg)
    normal = np.array([math.sin(theta), 0.0, math.cos(theta)])
    sim = Simulator(character, 1, device, contacts=True, ground_normal=normal, friction=friction, terrain=terrain)
    q = character.rest_q()[None].copy()
    q[0, 3:7] = [math.cos(theta / 2), 0.0, math.sin(theta / 2), 0.0]
    q[0, 0:3] = normal * (0.02 + height)
    sim.set_state(q, np.zeros((1, character.nv)))
    return sim


def run(sim, steps):
    path = []
    for _ in range(steps):
        sim.step()
        path.append(sim.q.cpu().numpy()[0].copy())
    return np.array(path)


def test_box_rests_on_plane_and_flat_heightfield_alike(device):
    plane = run(box_on_plane(device), 300)  # 10 s
    flat = Terrain(TerrainConfig(kind="flat"), 1, device)
    field_sim = box_on_plane(device, terrain=flat)
    field = run(field_sim, 300)
    assert np.abs(plane - field).max() <= 1e-5
    assert -field_sim.contact_distance('ground').min() <= RESTING_PENETRATION_M
    assert np.abs(plane[-1, :3] - plane[30, :3]).max() <= 1e-3  # no drift after it settled


@pytest.mark.parametrize("theta_deg,friction", [(20.0, 0.5), (35.0, 0.5), (45.0, 0.5), (30.0, 1.0)])
def test_box_on_incline_sticks_below_friction_angle_and_slides_at_coulomb_rate(device, theta_deg, friction):
    theta = math.radians(theta_deg)
    path = run(box_on_plane(device, theta_deg, friction), 60)
    moved = np.linalg.norm(path[:, :3] - path[0, :3], axis=1)
    if math.tan(theta) < friction:
        assert moved[-1] < 0.005  # 2 s: at most creep of the soft contact
    else:
        t = np.arange(1, 61) / 30.0
        acceleration = 2.0 * np.polyfit(t[20:], moved[20:], 2)[0]
        expected = G * (math.sin(theta) - friction * math.cos(theta))
        assert abs(acceleration - expected) <= 0.05 * expected


def test_dropped_box_gains_no_energy_and_settles(device):
    character = load_character(BOX)
    sim = Simulator(character, 1, device, contacts=True)
    rng = np.random.default_rng(0)
    q = character.rest_q()[None].copy()
    quat = rng.normal(size=4)
    q[0, 3:7] = quat / np.linalg.norm(quat)
    q[0, 2] = 0.5
    qd = np.zeros((1, character.nv))
    qd[0, 3:6] = rng.normal(0.0, 2.0, 3)
    sim.set_state(q, qd)
    inertia = character.links[0].inertia

    def energy():
        state, velocity = sim.q.cpu().numpy()[0], sim.qd.cpu().numpy()[0]
        return 0.5 * velocity[:3] @ velocity[:3] + 0.5 * velocity[3:6] @ inertia @ velocity[3:6] + G * state[2]

    start, energies = energy(), []
    for _ in range(120):
        sim.step()
        energies.append(energy())
    assert max(energies) <= start * 1.01
    assert np.linalg.norm(sim.qd.cpu().numpy()[0]) < 0.02  # restitution-free impacts settle within 4 s


def humanoid_standing(device, slope_deg):
    """The humanoid holding its rest pose (ankles flat on the slope) at kp_max, kd_max, facing uphill."""
    character = load_character("humanoid")
    theta = math.radians(slope_deg)
    sim = Simulator(character, 1, device, contacts=True, ground_normal=(-math.sin(theta), 0.0, math.cos(theta)))
    target = np.zeros((1, character.num_dofs))
    names = [name for joint in character.joints for name in joint.dof_names]
    for side in ("right", "left"):
        target[0, names.index(f"{side}_ankle_y")] = -theta  # toes up by the slope: soles flat on it
    q = character.rest_q()[None].copy()
    q[0, 7:] = target[0]
    q[0, 2] += 0.02
    sim.set_state(q, np.zeros((1, character.nv)))
    sim.set_targets(target, character.dof_array("stiffness_max")[None], character.dof_array("damping_max")[None])
    return character, sim


@pytest.mark.parametrize("slope_deg", [0.0, 15.0])
def test_humanoid_holds_rest_pose_under_max_gains_on_flat_and_sloped_ground(device, slope_deg):
    character, sim = humanoid_standing(device, slope_deg)
    run(sim, 30)  # 1 s to land
    settled = sim.q.cpu().numpy()[0, 2]
    worst_penetration, speeds = 0.0, []
    for _ in range(270):  # 9 more seconds
        sim.step()
        worst_penetration = max(worst_penetration, -float(sim.contact_distance('ground').min()))
        speeds.append(np.abs(sim.qd.cpu().numpy()[0, 6:]).max())
    height = sim.q.cpu().numpy()[0, 2]
    assert abs(height - settled) <= 0.05 * settled
    assert worst_penetration <= FOOT_PENETRATION_M
    assert max(speeds[-60:]) <= JOINT_JITTER_RAD_S


@pytest.mark.parametrize("name", ["humanoid", "quadruped"])
def test_ragdolls_settle_on_perlin_terrain(name, device):
    character = load_character(name)
    terrain = Terrain(TerrainConfig(kind="perlin", seed=4), 4, device)
    sim = Simulator(character, 4, device, contacts=True, terrain=terrain)
    rng = np.random.default_rng(1)
    q = np.tile(character.rest_q(), (4, 1))
    q[:, 2] += terrain.surface(np.zeros((4, 3)))[0] + 0.3
    quat = rng.normal(size=(4, 4)) * [3.0, 1.0, 1.0, 1.0]
    q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    sim.set_state(q, np.zeros((4, character.nv)))
    zero = np.zeros((4, character.num_dofs))
    sim.set_targets(zero, zero, zero)  # kp = kd = 0: a ragdoll
    worst, speed = 0.0, []
    for _ in range(150):
        sim.step()
        worst = max(worst, -float(sim.contact_distance('ground').min()))
        speed.append(np.abs(sim.qd.cpu().numpy()).max(axis=1))
    speed = np.array(speed)
    print(f"{name} ragdoll: deepest {worst:.4f} m, fastest DOF after 1 s {speed[30]}, after 5 s {speed[-1]}")
    assert np.all(np.isfinite(sim.q.cpu().numpy()))
    assert worst <= 0.02
    assert np.all(speed[-1] < 0.5 * speed[30])  # coming to rest, not gaining energy


def leg_overlap(character, sim):
    """Deepest interpenetration (m) between the leg links at the simulator's current poses."""
    import warp as wp

    from warp_regail.contacts import ContactSlots
    from warp_regail.kernels import contacts as kernels

    slots = ContactSlots.from_character(character, sim.device, self_collision=True)
    outputs = [wp.zeros((1, slots.num_pairs), dtype=wp.vec3, device=sim.device) for _ in range(3)]
    outputs.append(wp.zeros((1, slots.num_pairs), dtype=float, device=sim.device))
    wp.launch(kernels.pair_contacts, dim=(1, slots.num_pairs),
              inputs=[sim.state.link_transform, slots.pair_link_a, slots.pair_link_b, slots.segment_start, slots.segment_end,
                      slots.segment_radius, slots.shape_kind, slots.shape_transform, slots.shape_size, 0],
              outputs=outputs, device=sim.device)
    legs = {character.link_index(n) for n in ("right_thigh", "right_shin", "right_foot", "left_thigh", "left_shin", "left_foot")}
    a, b = slots.pair_link_a.numpy(), slots.pair_link_b.numpy()
    mask = np.array([x in legs and y in legs for x, y in zip(a, b)])
    return -float(outputs[3].numpy()[0, mask].min())


@pytest.mark.parametrize("self_collision", [True, False])
def test_crossing_legs_do_not_interpenetrate_with_self_collision(device, self_collision):
    character = load_character("humanoid")
    sim = Simulator(character, 1, device, contacts=True, gravity=False, self_collision=self_collision)
    q = character.rest_q()[None].copy()
    q[0, 2] += 0.5
    sim.set_state(q, np.zeros((1, character.nv)))
    names = [name for joint in character.joints for name in joint.dof_names]
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    target = np.zeros((1, character.num_dofs))
    target[0, names.index("right_hip_x")] = upper[names.index("right_hip_x")]  # both legs adduct across the midline
    target[0, names.index("left_hip_x")] = lower[names.index("left_hip_x")]
    sim.set_targets(target, character.dof_array("stiffness_max")[None], character.dof_array("damping_max")[None])
    worst = 0.0
    for _ in range(30):
        sim.step()
        worst = max(worst, leg_overlap(character, sim))
    if self_collision:
        assert worst <= 0.01
    else:
        assert worst > 0.02  # the same drive without self-collision crosses the legs

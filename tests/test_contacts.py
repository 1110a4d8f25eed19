"""Contacts and terrain: behavioural tests (MuJoCo's soft contacts are not an equality oracle)."""

import math
import os

import mujoco
import numpy as np
import pytest
import warp as wp

from conftest import DATA, launch_pgs, random_state
from warp_regail import load_character
from warp_regail.kernels import contact_rows
from warp_regail.kernels import contacts as contact_kernels
from warp_regail.sim.simulator import Simulator
from warp_regail.sim.terrain import Terrain, TerrainConfig

BOX = os.path.join(DATA, "box.xml")
G = 9.81
RESTING_PENETRATION_M = 0.005
FOOT_PENETRATION_M = 0.01
RAGDOLL_REST_J = 0.02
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
    kinetic = {}
    for step in range(1, 151):
        sim.step()
        if step in (30, 150):  # ½ qdᵀ H qd after 1 s and 5 s
            qd = sim.qd.cpu().numpy().astype(np.float64)
            kinetic[step] = 0.5 * np.einsum("ei,eij,ej->e", qd, sim.mass_matrix(), qd)
    worst = -float(sim.deepest_contact_distance("ground").min())  # over every substep of the 5 s
    print(f"{name} ragdoll: deepest {worst:.4f} m, kinetic energy after 1 s {kinetic[30]} J, after 5 s {kinetic[150]} J")
    assert np.all(np.isfinite(sim.q.cpu().numpy()))
    assert worst <= 0.02
    # Coming to rest: 98 % of the energy at 1 s gone, or less than 20 mJ left (a 30 kg body drifting at
    # 4 cm/s; a limb still tipping over at 5 s holds more). Energy, not the fastest DOF: a paw left dangling
    # in the air swings as a lightly damped pendulum at ~0.7 rad/s for seconds, with a few mJ.
    assert np.all(kinetic[150] < np.maximum(0.02 * kinetic[30], RAGDOLL_REST_J))


def leg_overlap(character, sim):
    """Deepest interpenetration (m) between the leg links at the simulator's current poses."""
    import warp as wp

    from warp_regail.sim.contacts import ContactSlots
    from warp_regail.kernels import contacts as kernels

    slots = ContactSlots.from_character(character, sim.device, self_collision=True)
    outputs = [wp.zeros((1, slots.num_pairs), dtype=wp.vec3, device=sim.device) for _ in range(3)]
    outputs.append(wp.zeros((1, slots.num_pairs), dtype=float, device=sim.device))
    wp.launch(kernels.pair_contacts, dim=(1, slots.num_pairs),
              inputs=[sim.state.link_transform, slots.pair_link_a, slots.pair_link_b, slots.segment_start, slots.segment_end,
                      slots.segment_radius, slots.shape_kind, slots.shape_transform, slots.shape_size, 0, 1.0e9, *outputs, 0],
              device=sim.device)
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


@wp.kernel
def points_bias_acceleration(
    link: wp.array(dtype=int),
    local_point: wp.array(dtype=wp.vec3),
    gravity: wp.vec3,
    link_transform: wp.array2d(dtype=wp.transform),
    link_spatial_velocity: wp.array2d(dtype=wp.spatial_vector),
    link_bias_acceleration: wp.array2d(dtype=wp.spatial_vector),
    projectile_transform: wp.array2d(dtype=wp.transform),
    projectile_velocity: wp.array2d(dtype=float),
    acceleration: wp.array2d(dtype=wp.vec3),
):
    env, i = wp.tid()
    point = wp.transform_point(link_transform[env, link[i]], local_point[i])
    acceleration[env, i] = contact_rows.point_bias_acceleration(env, link[i], point, gravity, link_transform, link_spatial_velocity,
                                                                link_bias_acceleration, projectile_transform, projectile_velocity)


@pytest.mark.parametrize("name", ["humanoid", "quadruped"])
def test_contact_point_path_bends_as_mujoco_integrates_it(name, device):
    """The second-order term that contact rows add to a point's motion within a step (J̇ qd, gravity left
    out) is the second derivative of MuJoCo's forward kinematics along its integration path q ⊕ t·qd."""
    character = load_character(name)
    envs, rng = 3, np.random.default_rng(5)
    q, qd = random_state(character, rng, envs)
    qd *= 5.0  # joint rates of a few rad/s up to ~15: the arcs that matter under stress
    sim = Simulator(character, envs, device)  # with gravity, which the term must not contain
    sim.set_state(q, qd)
    sim.bias_forces()
    links = np.arange(character.num_links)
    local = rng.normal(0.0, 0.1, (character.num_links, 3))
    acceleration = wp.zeros((envs, character.num_links), dtype=wp.vec3, device=sim.device)
    s = sim.state
    wp.launch(points_bias_acceleration, dim=(envs, character.num_links), device=sim.device,
              inputs=[wp.array(links.astype(np.int32), dtype=int, device=sim.device),
                      wp.array(local.astype(np.float32), dtype=wp.vec3, device=sim.device), sim.gravity, s.link_transform,
                      s.link_spatial_velocity, s.link_bias_acceleration, sim.projectile_transform_array, sim.projectile_velocity_array],
              outputs=[acceleration])
    model = mujoco.MjModel.from_xml_path(character.path)
    data = mujoco.MjData(model)

    def points(env, t):
        data.qpos[:] = q[env]
        mujoco.mj_integratePos(model, data.qpos, qd[env], t)
        mujoco.mj_kinematics(model, data)
        return data.xpos[1:] + np.einsum("lij,lj->li", data.xmat[1:].reshape(-1, 3, 3), local)

    step = 1e-4
    expected = np.array([(points(e, step) - 2.0 * points(e, 0.0) + points(e, -step)) / step**2 for e in range(envs)])
    scale = np.abs(expected).max()
    assert scale > 10.0  # the test means something: arcs of tens of m/s²
    assert np.abs(acceleration.numpy() - expected).max() <= 1e-3 * scale


@pytest.mark.parametrize("iterations", [20, 21])
@pytest.mark.parametrize("pgs", ["thread", "block"])
def test_contact_levered_by_its_own_friction_ends_pressed_after_any_number_of_sweeps(device, iterations, pgs):
    """One contact whose friction impulse lifts its own normal, μ|A_nt| > A_nn (a hand dragged over the
    ground by a limb at max gains, seen under stress): plain Gauss–Seidel flips between pressed and slack on
    alternate sweeps. The impulses returned must hold the contact (J v⁺ ≥ v_ref, up to the softness R λ_n)
    and lie in the friction cone, whether the sweep count is even or odd."""
    # The block of that hand's contact (rows normal, friction, friction) as measured; sinking at 2.5 m/s, sliding at 8.
    delassus = np.array([[0.872, -1.028, -0.217], [-0.994, 1.973, 0.0], [-0.219, 0.0, 1.508]])
    free_velocity = np.array([-2.478, 8.0, 0.0])
    impedance, friction = 0.98, 1.0
    arrays = dict(  # J = I and v_ref = 0: the bias J v_free − v_ref is the free velocity
        row_index=wp.array(np.arange(3)[None].astype(np.int32), dtype=int, device=device),
        row_count=wp.array([3], dtype=int, device=device),
        row_bias=wp.array(free_velocity[None].astype(np.float32), dtype=float, device=device),
        row_impedance=wp.array(np.full((1, 3), impedance, np.float32), dtype=float, device=device),
        delassus=wp.array(delassus.T.reshape(1, 9).astype(np.float32), dtype=float, device=device),  # packed by columns
    )
    impulse = wp.zeros((1, 3), dtype=float, device=device)
    launch_pgs(pgs, list(arrays.values()) + [iterations, 0, friction, wp.zeros((1, 0), dtype=float, device=device),
                                             wp.zeros(0, dtype=float, device=device), 1.0, wp.ones(1, dtype=int, device=device),
                                             wp.zeros((1, 3), dtype=float, device=device), wp.zeros((1, 3), dtype=float, device=device)],
               [impulse], device)  # no servo rows
    normal, *tangent = impulse.numpy()[0].astype(np.float64)
    velocity = free_velocity + delassus @ np.array([normal, *tangent])
    softness = (1.0 - impedance) / impedance * delassus[0, 0] * normal
    assert velocity[0] >= -softness - 1e-4
    assert np.hypot(*tangent) <= friction * normal + 1e-5


def test_deepest_distance_holds_the_least_of_every_substep_until_cleared(device):
    """A box dropped at 3 m/s: the tracker's reading after a control step is the least distance over its
    substeps (a control step's last pose alone misses the impact), and clearing forgets it."""
    sim = box_on_plane(device, height=0.05)
    qd = np.zeros((1, sim.character.nv))
    qd[0, 2] = -3.0
    sim.set_state(sim.q.cpu().numpy(), qd)
    sim.clear_deepest()
    least = math.inf
    for _ in range(2 * sim.substeps):
        sim.substep()
        least = min(least, float(sim.contact_distance("ground").min()))  # at the pose that substep started from
    assert least < 0.0  # the impact did sink the box a little
    assert abs(float(sim.deepest_contact_distance("ground").min()) - least) <= 1e-7
    assert float(sim.contact_distance("ground").min()) > least  # already pushed back out at the last substep
    sim.clear_deepest()
    sim.step()
    assert float(sim.deepest_contact_distance("ground").min()) > least


def test_contacts_beyond_the_row_capacity_are_counted_as_overflow(device):
    """A box resting on the plane touches it at its four bottom corners: with room for two contacts every
    substep drops at least two candidates and counts them; with the default room none is dropped."""
    character = load_character(BOX)
    counts = []
    for max_contacts in (2, None):
        sim = Simulator(character, 1, device, contacts=True, max_contacts=max_contacts)
        q = character.rest_q()[None].copy()
        q[0, 2] = 0.02
        sim.set_state(q, np.zeros((1, character.nv)))
        sim.step()
        assert int(sim.contact_count.numpy()[0]) == (2 if max_contacts else 4)
        counts.append(int(sim.contact_overflow.numpy()[0]))
    assert counts[0] >= 2 * sim.substeps
    assert counts[1] == 0


def test_deepest_distance_keeps_a_nan(device):
    """A slot whose distance went NaN must show in the tracker (a minimum that skips NaN would hide it)."""
    deepest = wp.array(np.array([[0.5, 0.5, -0.1]], np.float32), dtype=float, device=device)
    distance = wp.array(np.array([[np.nan, 0.2, 0.3]], np.float32), dtype=float, device=device)
    wp.launch(contact_kernels.track_deepest, dim=(1, 3), inputs=[distance, deepest, 0], device=device)
    result = deepest.numpy()[0]
    assert np.isnan(result[0]) and result[1] == np.float32(0.2) and result[2] == np.float32(-0.1)


def test_compact_solve_is_the_dense_solve_over_the_active_rows(device):
    """The solve gathers the active rows and never forms G⁻¹Jᵀ nor factors G' (G less the servos with rows):
    its packed Delassus matrix must be J M⁻¹ Jᵀ and its velocity v'_free + M⁻¹ Jᵀ λ (M = G' for the
    character, the cubes' mass matrices after it; v'_free the step without those servos), both rebuilt
    densely in float64 from the step's H, ∂C/∂qd, servo terms and rows, on low random states with limits
    driven past, ground and self contacts, and cubes lying on the ground."""
    character = load_character("humanoid")
    envs, rng = 6, np.random.default_rng(11)
    q, qd = random_state(character, rng, envs)
    q[:, 2] = rng.uniform(0.15, 0.4, envs)
    sim = Simulator(character, envs, device, contacts=True, projectiles=1)
    sim.set_state(q, 0.5 * qd)
    size = rng.uniform(0.1, 0.3, envs)
    centre = np.stack([q[:, 0] + 0.2, q[:, 1], 0.5 * size - 0.003], axis=1)  # 3 mm into the ground
    sim.set_projectiles(centre[:, None], np.zeros((envs, 1, 3)), size[:, None], rng.uniform(1, 10, (envs, 1)))
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    sim.set_targets(np.where(rng.integers(0, 2, (envs, character.num_dofs)) == 1, upper + 1.0, lower - 1.0),
                    np.tile(character.dof_array("stiffness_max"), (envs, 1)), np.tile(character.dof_array("damping_max"), (envs, 1)))
    for _ in range(2):
        sim.substep()
    before = sim.state.qd.numpy().astype(np.float64)
    sim.substep()
    nv, dofs, dof_rows, h = character.nv, character.num_dofs, sim.num_dof_rows, sim.timestep
    H, D = sim.state.mass_matrix.numpy().astype(np.float64), sim.state.bias_velocity_derivative.numpy().astype(np.float64)
    diagonal, side = sim.inertia_diagonal.numpy().astype(np.float64), sim.limit_side.numpy()
    gain, torque = sim.servo_gain.numpy().astype(np.float64), sim.servo_torque.numpy().astype(np.float64)
    contact_jacobian, active = sim.row_jacobian.numpy().astype(np.float64), sim.row_active.numpy()
    index, count = sim.row_index.numpy(), sim.row_count.numpy()
    delassus, impulse = sim.delassus.numpy().astype(np.float64), sim.row_impulse.numpy().astype(np.float64)
    free, velocity = sim.free_velocity.numpy().astype(np.float64), sim.velocity.numpy().astype(np.float64)
    kinds = np.zeros(4, int)  # limit rows, servo rows, contact rows, contact rows touching a cube's columns
    for env in range(envs):
        rows = np.flatnonzero(active[env])
        assert count[env] == len(rows) and np.array_equal(index[env, :count[env]], rows)
        servos = rows[(rows >= dofs) & (rows < dof_rows)] - dofs
        mass = np.zeros((nv + 6, nv + 6))
        mass[:nv, :nv] = H[env] + sim.implicit_coriolis * h * D[env] + np.diag(diagonal[env])
        m, s = sim.projectile_mass.numpy()[env, 0], size[env]
        mass[nv:, nv:] = np.diag([m, m, m] + [m * s * s / 6.0] * 3)
        unloaded = mass.copy()
        unloaded[6 + servos, 6 + servos] -= h * gain[env, servos]
        J = np.zeros((len(rows), nv + 6))
        for a, r in enumerate(rows):
            if r < dof_rows:  # a limit row (its side) or a servo row (+1) on DOF r mod num_dofs
                J[a, 6 + r % dofs] = side[env, r] if r < dofs else 1.0
            else:
                J[a] = contact_jacobian[env, r - dof_rows]
        kinds += [np.sum(rows < dofs), len(servos), np.sum(rows >= dof_rows), np.sum(np.abs(J[:, nv:]).sum(axis=1) > 0)]
        expected = J @ np.linalg.solve(unloaded, J.T)
        n = len(rows)
        packed = delassus[env, :n * n].reshape(n, n).T  # packed by columns
        assert np.abs(packed - expected).max() <= 1e-3 * np.abs(expected).max()
        start = np.concatenate([before[env], free[env, nv:]])  # the cubes' free velocity needs no servo term
        change = mass @ (free[env] - start)
        change[6 + servos] -= h * torque[env, servos]  # those servos act through their rows only
        unloaded_free = start + np.linalg.solve(unloaded, change)
        expected_velocity = unloaded_free + np.linalg.solve(unloaded, J.T @ impulse[env, rows])
        assert np.abs(velocity[env] - expected_velocity).max() <= 1e-4 * max(1.0, np.abs(expected_velocity).max())
    assert kinds[0] > 0 and kinds[1] > 0 and kinds[2] >= 3 * envs and kinds[3] > 0  # the test means something: every kind of row was solved

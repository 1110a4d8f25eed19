"""Collision slots: closest distances against brute-force sampling, ground slots against the plane."""

import numpy as np
import pytest
import warp as wp

from conftest import CHARACTERS, kinematic_state, random_state
from warp_regail import load_character
from warp_regail.sim.contacts import ContactSlots
from warp_regail.kernels import contacts as kernels
from warp_regail.sim.terrain import Terrain, TerrainConfig

EXACT = 1.0e9  # a pair_contacts cutoff beyond every test's distances: closest points for every pair


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    matrix = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                       [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                       [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return np.array([x, y, z, w]), matrix


def run_pair(device, start, end, radius, kind, position, rotation_xyzw, size, cutoff=EXACT):
    """One segment (world frame: link a at the identity) against one shape (link b at the identity)."""
    n = len(start)
    identity = wp.array(np.tile([0, 0, 0, 0, 0, 0, 1.0], (n, 2, 1)).astype(np.float32), dtype=wp.transform, device=device)
    ints = lambda v: wp.array(np.asarray(v, dtype=np.int32), dtype=int, device=device)
    vec = lambda v: wp.array(np.asarray(v, dtype=np.float32), dtype=wp.vec3, device=device)
    outputs = [wp.zeros((n, n), dtype=wp.vec3, device=device) for _ in range(3)] + [wp.zeros((n, n), dtype=float, device=device)]
    transform = wp.array(np.concatenate([position, rotation_xyzw], 1).astype(np.float32), dtype=wp.transform, device=device)
    wp.launch(kernels.pair_contacts, dim=(n, n),
              inputs=[identity, ints(np.zeros(n)), ints(np.ones(n)), vec(start), vec(end),
                      wp.array(np.asarray(radius, dtype=np.float32), dtype=float, device=device), ints(kind),
                      transform, vec(size), 0, cutoff, *outputs, 0], device=device)
    # Env e, pair p: every env holds the same link frames; read the diagonal env == pair.
    return [o.numpy()[np.arange(n), np.arange(n)].astype(np.float64) for o in outputs]


def test_segment_against_capsule_matches_brute_force(device):
    rng = np.random.default_rng(0)
    n = 32
    start, end = rng.uniform(-0.3, 0.3, (n, 3)), rng.uniform(-0.3, 0.3, (n, 3))
    position = rng.uniform(-0.2, 0.2, (n, 3))
    rotations = [random_rotation(rng) for _ in range(n)]
    size = np.stack([rng.uniform(0.02, 0.08, n), rng.uniform(0.0, 0.2, n), np.zeros(n)], 1)
    radius = rng.uniform(0.0, 0.05, n)
    point_a, point_b, normal, distance = run_pair(device, start, end, radius, np.ones(n), position,
                                                   np.array([r[0] for r in rotations]), size)
    t = np.linspace(0, 1, 401)
    for i in range(n):
        axis = rotations[i][1] @ [0, 0, size[i, 1]]
        seg_a = start[i] + t[:, None] * (end[i] - start[i])
        seg_b = position[i] - axis + 2 * t[:, None] * axis
        brute = np.linalg.norm(seg_a[:, None] - seg_b[None], axis=2).min() - radius[i] - size[i, 0]
        assert abs(distance[i] - brute) < 2e-3
        # The reported points realise the distance along the normal.
        assert abs(np.dot(point_a[i] - point_b[i], normal[i]) - distance[i]) < 1e-5


def test_far_pairs_report_a_lower_bound_and_near_pairs_are_unchanged(device):
    """With a cutoff, a pair nearer than it gets the exact closest points; a farther one a distance above
    the cutoff and at most its exact distance (the bounding-sphere gap), for capsules, spheres and boxes."""
    rng = np.random.default_rng(2)
    n = 96
    start, end = rng.uniform(-0.15, 0.15, (n, 3)), rng.uniform(-0.15, 0.15, (n, 3))
    kind = np.arange(n) % 3  # sphere, capsule, box
    size = np.stack([rng.uniform(0.02, 0.08, n), rng.uniform(0.0, 0.1, n), rng.uniform(0.02, 0.08, n)], 1)
    size[kind == 0, 1] = 0.0  # a sphere: a capsule of zero length
    size[kind != 2, 2] = 0.0
    position = rng.uniform(-0.2, 0.2, (n, 3))
    rotations = np.array([random_rotation(rng)[0] for _ in range(n)])
    radius = rng.uniform(0.0, 0.05, n)
    cutoff = 0.03
    exact = run_pair(device, start, end, radius, kind, position, rotations, size)
    bounded = run_pair(device, start, end, radius, kind, position, rotations, size, cutoff)
    near = exact[3] <= cutoff
    assert 5 <= near.sum() <= n - 5  # both cases occur
    for e, b in zip(exact, bounded):
        np.testing.assert_array_equal(b[near], e[near])
    far = ~near
    assert np.all(bounded[3][far] > cutoff)
    assert np.all(bounded[3][far] <= exact[3][far] + 1e-6)


def test_segment_against_box_matches_brute_force_inside_and_out(device):
    rng = np.random.default_rng(1)
    n = 32
    start, end = rng.uniform(-0.25, 0.25, (n, 3)), rng.uniform(-0.25, 0.25, (n, 3))
    end[: n // 2] = start[: n // 2]  # half are corner points (zero-length segments)
    rotations = [random_rotation(rng) for _ in range(n)]
    position = rng.uniform(-0.05, 0.05, (n, 3))
    half = rng.uniform(0.05, 0.15, (n, 3))
    _, _, normal, distance = run_pair(device, start, end, np.zeros(n), np.full(n, 2), position,
                                      np.array([r[0] for r in rotations]), half)
    t = np.linspace(0, 1, 201)
    for i in range(n):
        local = (start[i] + t[:, None] * (end[i] - start[i]) - position[i]) @ rotations[i][1]
        outside = np.linalg.norm(np.maximum(np.abs(local) - half[i], 0.0), axis=1)
        depth = np.min(half[i] - np.abs(local), axis=1)
        signed = np.where(outside > 0, outside, -depth)
        assert abs(distance[i] - signed.min()) < 3e-3
        assert abs(np.linalg.norm(normal[i]) - 1.0) < 1e-5


@pytest.mark.parametrize("name", CHARACTERS[:2])
def test_ground_slots_on_flat_heightfield_equal_the_plane(name, device):
    character = load_character(name)
    slots = ContactSlots.from_character(character, device)
    q, qd = random_state(character, np.random.default_rng(2), 8)
    _, state = kinematic_state(character, q, qd, device)
    terrain = Terrain(TerrainConfig(kind="flat"), 8, device)
    results = []
    for use_heightfield in (0, 1):
        outputs = [wp.zeros((8, slots.num_ground), dtype=wp.vec3, device=device) for _ in range(3)]
        outputs.append(wp.zeros((8, slots.num_ground), dtype=float, device=device))
        wp.launch(kernels.ground_contacts, dim=(8, slots.num_ground),
                  inputs=[state.link_transform, slots.ground_link, slots.ground_point, slots.ground_radius, use_heightfield,
                          wp.vec3(0.0, 0.0, 1.0), 0.0, terrain.heights, terrain.cell, terrain.offsets, *outputs, 0],
                  device=device)
        results.append([o.numpy() for o in outputs])
    for plane, field in zip(*results):
        assert np.abs(plane - field).max() <= 1e-5
    # Each env's lowest slot is the lowest point of its shapes, computed from MuJoCo's geom frames.
    from oracle import MujocoOracle

    oracle = MujocoOracle(character.path)
    for env in range(8):
        oracle.set_state(q[env])
        lowest = np.inf
        for g in range(oracle.model.ngeom):
            kind, size = oracle.model.geom_type[g], oracle.model.geom_size[g]
            centre, frame = oracle.data.geom_xpos[g], oracle.data.geom_xmat[g].reshape(3, 3)
            if kind == 2:  # sphere
                lowest = min(lowest, centre[2] - size[0])
            elif kind == 3:  # capsule
                lowest = min(lowest, centre[2] - abs(frame[2, 2]) * size[1] - size[0])
            elif kind == 6:  # box
                lowest = min(lowest, centre[2] - np.abs(frame[2]) @ size)
        assert abs(results[0][3][env].min() - lowest) <= 1e-5

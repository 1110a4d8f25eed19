"""Perlin heightfields and the terrain ray."""

import numpy as np
import pytest

from conftest import CHARACTERS, kinematic_state, random_state
from warp_regail import load_character
from warp_regail.task.features import Features
from warp_regail.sim.terrain import Terrain, TerrainConfig


def sample(terrain, points):
    return terrain.surface(points, per_env=False)


def test_perlin_terrain_reaches_twenty_degree_slopes_and_wraps(device):
    terrain = Terrain(TerrainConfig(kind="perlin", seed=2), 4, device)
    heights = terrain.heights.numpy()
    assert terrain.max_slope_deg() >= 20.0
    assert np.abs(heights).max() > 0.2
    other = Terrain(TerrainConfig(kind="perlin", seed=3), 4, device).heights.numpy()
    assert np.abs(heights - other).max() > 0.1  # the seed changes the field
    # Periodic: the field continues seamlessly across its edge (no step larger than inside it).
    inside = np.abs(np.diff(heights, axis=1)).max()
    assert np.abs(heights[:, 0] - heights[:, -1]).max() <= 1.05 * inside


def test_blocks_of_envs_stand_where_one_block_of_them_all_would():
    """A rank's share of the envs (first_env) gets those envs' spots on the field, not the first ones again."""
    config = TerrainConfig(kind="perlin", seed=2)
    whole = Terrain(config, 6, "cpu").offsets.numpy()
    blocks = np.concatenate([Terrain(config, 3, "cpu", first_env=first).offsets.numpy() for first in (0, 3)])
    assert np.array_equal(blocks, whole)
    assert len({tuple(row) for row in whole}) == 6


def test_heightfield_surface_is_the_triangle_plane_and_flat_is_the_plane(device):
    terrain = Terrain(TerrainConfig(kind="perlin", seed=5, size_m=8.0, cell_m=0.5), 1, device)
    rng = np.random.default_rng(0)
    points = np.concatenate([rng.uniform(-20, 20, (256, 2)), np.zeros((256, 1))], 1)
    height, normal = sample(terrain, points)
    # Reference: the plane through the cell triangle's three vertices, in float64.
    h = terrain.heights.numpy().astype(np.float64)
    rows, cols = h.shape
    for (x, y, _), got_h, got_n in zip(points, height, normal):
        u, v = x / 0.5, y / 0.5
        j, i = int(np.floor(u)), int(np.floor(v))
        fu, fv = u - j, v - i
        corner = lambda di, dj: np.array([j + dj, i + di, h[(i + di) % rows, (j + dj) % cols] / 0.5])
        tri = [corner(0, 0), corner(0, 1), corner(1, 0)] if fu + fv < 1 else [corner(1, 1), corner(1, 0), corner(0, 1)]
        n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        n /= np.linalg.norm(n) * np.sign(n[2])
        expected_h = 0.5 * (tri[0][2] - (n[0] * (u - tri[0][0]) + n[1] * (v - tri[0][1])) / n[2])
        assert abs(got_h - expected_h) < 1e-5
        assert np.abs(got_n - n).max() < 1e-5
    flat = Terrain(TerrainConfig(kind="flat"), 1, device)
    height, normal = sample(flat, points)
    assert np.all(height == 0.0) and np.all(normal == [0.0, 0.0, 1.0])


def test_terrain_ray_on_flat_ground_gives_root_height_and_up_normal(device):
    character = load_character(CHARACTERS[0])
    q, qd = random_state(character, np.random.default_rng(1), 4)
    model, state = kinematic_state(character, q, qd, device)
    features = Features(model)
    features.compute(state)
    ray = features.ray.numpy()
    assert np.allclose(ray[:, 0], q[:, 2], atol=1e-5)
    assert np.allclose(ray[:, 1:], [0.0, 0.0, 1.0], atol=1e-5)
    assert "ray.distance" in features.columns["policy"] and "ray.distance" not in features.columns["discriminator"]


def test_bad_terrain_config_is_rejected():
    with pytest.raises(ValueError, match="kind"):
        TerrainConfig(kind="mountain")

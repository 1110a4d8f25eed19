"""USD export: stage metadata, pxr validation, pose round trip against FK, shape sizes, arrows,
projectiles, gains, terrain, and a real import into Blender (tests/blender_check.py); bad input in
test_usd_errors.py."""

import json
import os
import subprocess

import numpy as np
import pytest
import warp as wp
from pxr import Sdf, Usd, UsdGeom, UsdShade, UsdValidation

from conftest import CHARACTERS, HERE
from warp_regail import load_character
from warp_regail.assets.rotations import quat_to_matrix
from warp_regail.sim.kinematics import evaluate, forward_kinematics
from warp_regail.sim.model import Model, State
from warp_regail.sim.terrain import Terrain, TerrainConfig
from warp_regail.io.usd import Recorder, export_clip, heightfield_mesh

FPS = 50.0  # not USD's fallback of 24, so an unauthored rate cannot pass
THIRD_PARTY = CHARACTERS[2]
BLENDER_PYTHON = os.environ.get("WARP_REGAIL_BLENDER_PYTHON",
                                os.path.join(HERE, "..", ".venv-blender", "bin", "python"))


def clip_q(character, num_frames, phase=0.0):
    """A sinusoidal pose sequence inside the joint limits, walking along x while turning."""
    t = np.arange(num_frames)[:, None] / FPS
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    q = np.zeros((num_frames, character.nq))
    q[:, 0:3] = [0.0, 0.0, 1.0] + t * [0.8, 0.1, 0.0]
    yaw, tilt = 0.7 * t[:, 0] + phase, 0.2 * np.sin(3.0 * t[:, 0])
    q[:, 3:7] = np.stack([np.cos(yaw / 2) * np.cos(tilt / 2), np.cos(yaw / 2) * np.sin(tilt / 2),
                          np.sin(yaw / 2) * np.sin(tilt / 2), np.sin(yaw / 2) * np.cos(tilt / 2)], axis=1)
    phase = np.arange(character.num_dofs)
    q[:, 7:] = 0.5 * (lower + upper) + 0.45 * (upper - lower) * np.sin(2 * np.pi * 1.3 * t + phase)
    return q


def world_matrix(pos, quat_wxyz, scale=(1.0, 1.0, 1.0)):
    """Column-vector 4x4 world matrix (p_world = M p)."""
    matrix = np.eye(4)
    matrix[:3, :3] = quat_to_matrix(np.asarray(quat_wxyz)) * np.asarray(scale)
    matrix[:3, 3] = pos
    return matrix


def usd_matrix(xform_cache, prim):
    """USD's row-vector world matrix as a column-vector numpy matrix."""
    return np.array(xform_cache.GetLocalToWorldTransform(prim)).T


class Rollout:
    """Envs 0 and 2 of a 3-env state recorded frame by frame from the device's link_transform, with
    every channel; the expected values are computed here, independently of the writer."""

    def __init__(self, character, device, num_frames=24, envs=(0, 2), cubes=2):
        self.character, self.num_frames, self.envs = character, num_frames, envs
        num_envs = 3
        self.q = np.stack([clip_q(character, num_frames, phase=e) for e in range(num_envs)], axis=1)  # (T, N, nq)
        rng = np.random.default_rng(0)
        self.stiffness = rng.uniform(0, 1000, (num_frames, num_envs, character.num_dofs))
        self.damping = rng.uniform(0, 100, (num_frames, num_envs, character.num_dofs))
        self.target_velocity = rng.normal(0, 1, (num_frames, num_envs, 2))
        self.facing = rng.normal(0, 1, (num_frames, num_envs, 3))
        self.facing /= np.linalg.norm(self.facing, axis=-1, keepdims=True)
        self.projectile = np.concatenate([rng.normal(0, 1, (num_frames, num_envs, cubes, 3)),
                                          rng.normal(0, 1, (num_frames, num_envs, cubes, 4))], axis=-1)
        self.projectile[..., 3:] /= np.linalg.norm(self.projectile[..., 3:], axis=-1, keepdims=True)
        self.active = rng.uniform(size=(num_frames, num_envs, cubes)) < 0.5
        self.offsets = np.array([[0.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
        self.heights = rng.uniform(-0.05, 0.05, (6, 5))

        model = Model.from_character(character, num_envs, device)
        state = State.zeros(model)
        self.recorder = Recorder(character, num_frames, FPS, envs=envs)
        self.link_pos, self.link_quat = [], []
        for f in range(num_frames):
            state.q.assign(self.q[f].astype(np.float32))
            forward_kinematics(model, state)
            self.recorder.record(
                state.link_transform,
                stiffness=wp.array(self.stiffness[f], dtype=float, device=device),
                damping=wp.array(self.damping[f], dtype=float, device=device),
                target_velocity=self.target_velocity[f], facing=self.facing[f],
                projectile_transform=wp.array(self.projectile[f].astype(np.float32), dtype=wp.transform, device=device),
                projectile_active=self.active[f])
            poses = evaluate(character, self.q[f], device=device)  # FK: the source of truth
            self.link_pos.append(poses["link_pos"])
            self.link_quat.append(poses["link_quat"])
        self.link_pos, self.link_quat = np.array(self.link_pos), np.array(self.link_quat)  # (T, N, L, ...)

    def save(self, path):
        self.terrain = heightfield_mesh(self.heights, 0.5, origin=(-1.0, -1.0))
        return self.recorder.save(str(path), env_offsets=self.offsets, terrain=self.terrain,
                                  projectile_half_extent=0.15)

    def link_matrix(self, f, i, link):
        env = self.envs[i]
        return world_matrix(self.link_pos[f, env, link] + self.offsets[i], self.link_quat[f, env, link])

    def shape_matrix(self, f, i, shape):
        scale = shape.size if shape.kind == "box" else (1.0, 1.0, 1.0)
        return self.link_matrix(f, i, shape.link) @ world_matrix(shape.pos, shape.quat, scale)

    def projectile_matrix(self, f, i, k):
        env, pose = self.envs[i], self.projectile[f, self.envs[i], k]
        scale = np.full(3, float(self.active[f, env, k]))
        return world_matrix(pose[:3] + self.offsets[i], pose[[6, 3, 4, 5]], scale)


@pytest.fixture(scope="module")
def rollout(tmp_path_factory):
    data = Rollout(load_character(THIRD_PARTY), "cpu")
    data.path = data.save(tmp_path_factory.mktemp("usd") / "rollout.usd")
    data.stage = Usd.Stage.Open(data.path)
    return data


def prim(stage, path):
    result = stage.GetPrimAtPath(path)
    assert result.IsValid(), f"{path} missing"
    return result


def test_metadata_is_authored_in_the_root_layer(rollout):
    layer = Sdf.Layer.FindOrOpen(rollout.path)
    with open(rollout.path, "rb") as f:
        assert f.read(8) == b"PXR-USDC"  # crate for .usd
    assert layer.HasTimeCodesPerSecond() and layer.HasFramesPerSecond()
    assert layer.HasStartTimeCode() and layer.HasEndTimeCode() and layer.HasDefaultPrim()
    for key in ("upAxis", "metersPerUnit"):
        assert layer.pseudoRoot.HasInfo(key), key
    assert layer.timeCodesPerSecond == layer.framesPerSecond == FPS
    assert (layer.startTimeCode, layer.endTimeCode) == (0, rollout.num_frames - 1)
    stage = rollout.stage
    assert stage.HasAuthoredMetadata("upAxis") and stage.HasAuthoredMetadata("metersPerUnit")
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z and UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetDefaultPrim().GetPath() == Sdf.Path("/World")
    assert stage.GetTimeCodesPerSecond() == stage.GetFramesPerSecond() == FPS
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, rollout.num_frames - 1)


def validation_errors(stage):
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    assert len(validators) > 10
    return [f"{e.GetName()}: {e.GetMessage()}" for e in UsdValidation.ValidationContext(validators).Validate(stage)
            if e.GetType() == UsdValidation.ValidationErrorType.Error]


def test_pxr_validation_reports_no_errors(rollout):
    assert validation_errors(rollout.stage) == []
    bare = Usd.Stage.CreateInMemory()  # the validators do run: a stage without metadata fails them
    UsdGeom.Xform.Define(bare, "/World")
    assert validation_errors(bare)


def test_ascii_on_request(rollout, tmp_path):
    path = rollout.recorder.save(str(tmp_path / "rollout.usda"))
    with open(path) as f:
        assert f.readline().startswith("#usda")
    assert validation_errors(Usd.Stage.Open(path)) == []


def test_every_animated_prim_has_a_sample_on_every_frame(rollout):
    frames = list(map(float, range(rollout.num_frames)))
    root = prim(rollout.stage, "/World/Characters/c0")
    animated = [p for p in Usd.PrimRange(root) if p.IsA(UsdGeom.Xform) and p != root]
    assert len(animated) == rollout.character.num_links + 2 + 2  # links, two arrows, two cubes
    for p in animated:
        for op in UsdGeom.Xformable(p).GetOrderedXformOps():
            assert op.GetAttr().GetTimeSamples() == frames, op.GetAttr().GetPath()
        ops = {op.GetOpType(): op for op in UsdGeom.Xformable(p).GetOrderedXformOps()}
        assert ops[UsdGeom.XformOp.TypeOrient].GetPrecision() == UsdGeom.XformOp.PrecisionDouble
        assert ops[UsdGeom.XformOp.TypeTranslate].GetPrecision() == UsdGeom.XformOp.PrecisionDouble


@pytest.mark.parametrize("name", CHARACTERS)
def test_link_poses_read_back_equal_forward_kinematics(name, device, tmp_path):
    data = Rollout(load_character(name), device, num_frames=8)
    stage = Usd.Stage.Open(data.save(tmp_path / "poses.usd"))
    for f in range(data.num_frames):
        cache = UsdGeom.XformCache(f)
        for i in range(len(data.envs)):
            for link_index, link in enumerate(data.character.links):
                matrix = usd_matrix(cache, prim(stage, f"/World/Characters/c{i}/c{i}_{link.name}"))
                assert np.abs(matrix - data.link_matrix(f, i, link_index)).max() <= 1e-6, (f, i, link.name)


def test_recorder_buffers_on_the_device(device):
    data = Rollout(load_character(THIRD_PARTY), device, num_frames=2)
    buffer = data.recorder.buffers["link_transform"]
    assert buffer.device == wp.get_device(device) and buffer.dtype == wp.transform
    assert buffer.shape == (2, 2, data.character.num_links)


def shape_prims(stage, i, character):
    """(shape, gprim) pairs: each link Xform's children, in the character's shape order."""
    children = {link: list(prim(stage, f"/World/Characters/c{i}/c{i}_{character.links[link].name}").GetChildren())
                for link in range(character.num_links)}
    pairs = [(shape, children[shape.link].pop(0)) for shape in character.shapes]
    assert not any(children.values()), "gprims that are no collision shape"
    return pairs


def half_extents(shape):
    """Half extents of a collision shape in its own frame (capsule along z, caps included)."""
    if shape.kind == "sphere":
        return np.full(3, shape.size[0])
    if shape.kind == "capsule":
        return np.array([shape.size[0], shape.size[0], shape.size[0] + shape.size[1]])
    return np.asarray(shape.size)


def test_shape_bounds_match_the_collision_shapes(rollout):
    """World-space oriented bounds (BBoxCache) equal the shapes' half extents at their FK poses."""
    character, stage = rollout.character, rollout.stage
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    for f in (0, rollout.num_frames - 1):
        cache = UsdGeom.BBoxCache(f, [UsdGeom.Tokens.default_])
        for i in range(len(rollout.envs)):
            for shape, gprim in shape_prims(stage, i, character):
                half = half_extents(shape)
                rigid = rollout.link_matrix(f, i, shape.link) @ world_matrix(shape.pos, shape.quat)
                expected = (signs * half) @ rigid[:3, :3].T + rigid[:3, 3]
                box = cache.ComputeWorldBound(gprim)
                low, high = np.array(box.GetRange().GetMin()), np.array(box.GetRange().GetMax())
                corners = np.where(signs > 0, high, low)
                matrix = np.array(box.GetMatrix()).T
                assert np.abs(corners @ matrix[:3, :3].T + matrix[:3, 3] - expected).max() <= 1e-5, (f, shape.name)


def test_capsules_and_cubes_carry_the_shape_parameters(rollout):
    for shape, gprim in shape_prims(rollout.stage, 0, rollout.character):
        if shape.kind == "capsule":
            capsule = UsdGeom.Capsule(gprim)
            assert capsule.GetAxisAttr().Get() == UsdGeom.Tokens.z
            assert capsule.GetRadiusAttr().Get() == pytest.approx(shape.size[0])
            assert capsule.GetHeightAttr().Get() == pytest.approx(2 * shape.size[1])
        elif shape.kind == "box":
            assert UsdGeom.Cube(gprim).GetSizeAttr().Get() == 2.0
            ops = UsdGeom.Xformable(gprim).GetOrderedXformOps()
            assert np.allclose([op.Get() for op in ops if op.GetOpType() == UsdGeom.XformOp.TypeScale][0], shape.size)
    assert {s.kind for s in rollout.character.shapes} == {"sphere", "capsule", "box"}


def test_gprims_have_correct_extents_materials_and_colours(rollout):
    stage = rollout.stage
    gprims = [p for p in stage.Traverse() if p.IsA(UsdGeom.Gprim)]
    assert len(gprims) > len(rollout.character.shapes)
    for p in gprims:
        extent = UsdGeom.Boundable(p).GetExtentAttr()
        assert extent.HasAuthoredValue(), p.GetPath()
        computed = UsdGeom.Boundable.ComputeExtentFromPlugins(UsdGeom.Boundable(p), Usd.TimeCode.Default())
        assert np.allclose(np.array(extent.Get()), np.array(computed), atol=1e-6), p.GetPath()
        material, _ = UsdShade.MaterialBindingAPI(p).ComputeBoundMaterial()
        assert material and material.GetSurfaceOutput().HasConnectedSource(), p.GetPath()
        assert UsdGeom.Gprim(p).GetDisplayColorAttr().HasAuthoredValue(), p.GetPath()


def test_prim_names_are_unique_valid_and_short(rollout):
    names = [p.GetName() for p in rollout.stage.Traverse()]
    assert all(Sdf.Path.IsValidIdentifier(n) and len(n) <= 63 for n in names)
    objects = [p.GetName() for p in rollout.stage.Traverse() if not p.GetPath().HasPrefix("/World/Looks")]
    assert len(set(objects)) == len(objects)  # Blender's object names are global


ODD_NAMES = """<mujoco><worldbody><body name="root-1" pos="0 0 1"><freejoint/><geom name="root-1" size="0.1"/>
  <body name="root.1" pos="0 0 0.2"><joint name="a" axis="1 0 0" range="-90 90"/><geom size="0.05"/>
    <body name="{long}" pos="0 0 0.2"><joint name="b" axis="0 1 0" range="-90 90"/><geom size="0.05"/></body>
  </body></body></worldbody></mujoco>"""


def test_odd_link_names_become_unique_valid_prim_names(tmp_path):
    xml = tmp_path / "odd.xml"
    xml.write_text(ODD_NAMES.format(long="very_long_" * 8))
    character = load_character(str(xml))
    q = clip_q(character, 3)
    stage = Usd.Stage.Open(export_clip(character, q, FPS, str(tmp_path / "odd.usd")))
    links = [p for p in prim(stage, "/World/Characters/c0").GetChildren() if p.IsA(UsdGeom.Xform)]
    names = [p.GetName() for p in stage.Traverse()]
    assert len(links) == 3 and len(set(names)) == len(names)
    assert all(Sdf.Path.IsValidIdentifier(n) and len(n) <= 63 for n in names)
    poses = evaluate(character, q)
    for link_index, link_prim in enumerate(links):
        expected = world_matrix(poses["link_pos"][2, link_index], poses["link_quat"][2, link_index])
        assert np.abs(usd_matrix(UsdGeom.XformCache(2), link_prim) - expected).max() <= 1e-6


def test_goal_arrows_point_along_the_goal_vectors(rollout):
    for f in range(rollout.num_frames):
        cache = UsdGeom.XformCache(f)
        for i, env in enumerate(rollout.envs):
            root = rollout.link_matrix(f, i, 0)[:3, 3]
            for name, vectors in (("goal_velocity", rollout.target_velocity), ("goal_facing", rollout.facing)):
                vector = np.zeros(3)
                vector[:vectors.shape[-1]] = vectors[f, env]
                matrix = usd_matrix(cache, prim(rollout.stage, f"/World/Characters/c{i}/c{i}_{name}"))
                assert np.abs(matrix[:3, 3] - root).max() <= 1e-6
                assert np.abs(matrix[:3, 0] - vector).max() <= 1e-6  # the arrow's +x, scaled by |vector|
                assert np.linalg.norm(matrix[:3, 1]) == pytest.approx(np.linalg.norm(vector), abs=1e-6)


def test_projectiles_follow_their_poses_and_hide_when_not_in_flight(rollout):
    for f in range(rollout.num_frames):
        cache = UsdGeom.XformCache(f)
        for i, env in enumerate(rollout.envs):
            for k in range(rollout.active.shape[-1]):
                cube = prim(rollout.stage, f"/World/Characters/c{i}/c{i}_projectile{k}")
                assert np.abs(usd_matrix(cache, cube) - rollout.projectile_matrix(f, i, k)).max() <= 1e-6
                visibility = UsdGeom.Imageable(cube).ComputeVisibility(f)
                shown = UsdGeom.Tokens.inherited if rollout.active[f, env, k] else UsdGeom.Tokens.invisible
                assert visibility == shown
    size = UsdGeom.Cube(prim(rollout.stage, "/World/Characters/c0/c0_projectile0/c0_projectile0_geom")).GetSizeAttr()
    assert size.Get() == pytest.approx(0.3)


def test_servo_gains_are_per_frame_custom_attributes(rollout):
    for i, env in enumerate(rollout.envs):
        root = prim(rollout.stage, f"/World/Characters/c{i}")
        names = root.GetAttribute("regail:dofNames").Get()
        assert list(names) == [n for joint in rollout.character.joints for n in joint.dof_names]
        for attribute, expected in (("regail:stiffness", rollout.stiffness), ("regail:damping", rollout.damping)):
            values = root.GetAttribute(attribute)
            assert values.IsCustom() and len(values.GetTimeSamples()) == rollout.num_frames
            for f in range(rollout.num_frames):
                assert np.allclose(np.array(values.Get(f)), expected[f, env], rtol=1e-6)


def test_terrain_is_the_heightfield_with_upward_faces(rollout):
    mesh = UsdGeom.Mesh(prim(rollout.stage, "/World/Terrain"))
    points = np.array(mesh.GetPointsAttr().Get())
    rows, cols = rollout.heights.shape
    assert points.shape == (rows * cols, 3)
    i, j = 2, 3
    assert np.allclose(points[i * cols + j], [-1.0 + 0.5 * j, -1.0 + 0.5 * i, rollout.heights[i, j]], atol=1e-6)
    faces = np.array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
    assert len(faces) == 2 * (rows - 1) * (cols - 1) and set(mesh.GetFaceVertexCountsAttr().Get()) == {3}
    normals = np.cross(points[faces[:, 1]] - points[faces[:, 0]], points[faces[:, 2]] - points[faces[:, 1]])
    assert (normals[:, 2] > 0).all()
    assert mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.rightHanded


def test_terrain_mesh_is_the_surface_the_simulator_collides_with(tmp_path):
    """Heights read off the USD triangles equal the simulator's terrain query at random points."""
    terrain = Terrain(TerrainConfig(kind="perlin", size_m=1.0, cell_m=0.1, amplitude_m=0.3), num_envs=1)
    recorder = recorder_with_frames(load_character(THIRD_PARTY), 1)
    stage = Usd.Stage.Open(recorder.save(str(tmp_path / "terrain.usd"),
                                         terrain=heightfield_mesh(terrain.heights.numpy(), terrain.cell)))
    mesh = UsdGeom.Mesh(prim(stage, "/World/Terrain"))
    points = np.array(mesh.GetPointsAttr().Get(), dtype=np.float64)
    triangles = points[np.array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)]
    queries = np.random.default_rng(0).uniform(0.0, 0.9, (40, 2))
    expected, _ = terrain.surface(np.concatenate([queries, np.zeros((40, 1))], axis=1), per_env=False)
    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    for query, height in zip(queries, expected):
        a, b, c = triangles[:, 0, :2], triangles[:, 1, :2], triangles[:, 2, :2]
        weights = np.stack([cross(c - b, query - b), cross(a - c, query - c), cross(b - a, query - a)], 1)
        weights /= cross(b - a, c - a)[:, None]
        inside = np.flatnonzero((weights >= -1e-9).all(axis=1))[0]
        assert weights[inside] @ triangles[inside, :, 2] == pytest.approx(height, abs=1e-5)


def test_per_env_terrain_moves_with_the_env_offset(rollout, tmp_path):
    meshes = [heightfield_mesh(rollout.heights + i, 0.5) for i in range(len(rollout.envs))]
    stage = Usd.Stage.Open(rollout.recorder.save(str(tmp_path / "tiles.usd"), env_offsets=rollout.offsets,
                                                 terrain=meshes))
    assert not stage.GetPrimAtPath("/World/Terrain")
    for i, (points, _) in enumerate(meshes):
        terrain = prim(stage, f"/World/Characters/c{i}/c{i}_terrain")
        world = usd_matrix(UsdGeom.XformCache(0), terrain)
        usd_points = np.array(UsdGeom.Mesh(terrain).GetPointsAttr().Get()) @ world[:3, :3].T + world[:3, 3]
        assert np.allclose(usd_points, points + rollout.offsets[i], atol=1e-6)
    assert validation_errors(stage) == []


def test_export_clip_writes_fk_poses(tmp_path):
    character = load_character(THIRD_PARTY)
    q = clip_q(character, 12)
    path = export_clip(character, q, FPS, str(tmp_path / "clip.usd"))
    stage = Usd.Stage.Open(path)
    poses = evaluate(character, q)
    assert stage.GetEndTimeCode() == 11 and stage.GetTimeCodesPerSecond() == FPS
    for f in (0, 5, 11):
        cache = UsdGeom.XformCache(f)
        for link_index, link in enumerate(character.links):
            expected = world_matrix(poses["link_pos"][f, link_index], poses["link_quat"][f, link_index])
            matrix = usd_matrix(cache, prim(stage, f"/World/Characters/c0/c0_{link.name}"))
            assert np.abs(matrix - expected).max() <= 1e-6


# ---------------------------------------------------------------------------------------------
# Frames for a recorder (test_usd_errors.py: bad input, a clear error and no file left behind)


def one_frame(character, num_envs=1):
    poses = evaluate(character, np.tile(character.rest_q(), (num_envs, 1)))
    return np.concatenate([poses["link_pos"], poses["link_quat"][..., [1, 2, 3, 0]]], axis=-1)


def recorder_with_frames(character, num_frames=2):
    recorder = Recorder(character, num_frames, FPS)
    for _ in range(num_frames):
        recorder.record(one_frame(character))
    return recorder


# ---------------------------------------------------------------------------------------------
# A real client: Blender (PyPI bpy, its own venv; .ci/run installs it)


@pytest.mark.skipif(not os.path.exists(BLENDER_PYTHON), reason=f"no Blender python at {BLENDER_PYTHON} "
                    "(set WARP_REGAIL_BLENDER_PYTHON; .ci/run installs bpy into .venv-blender)")
def test_blender_imports_the_rollout(rollout, tmp_path):
    character, frames = rollout.character, [0, 7, rollout.num_frames - 1]
    objects = []

    def add(path, kind, matrices, size=None, rigid=None):
        objects.append({"prim": path, "kind": kind, "size": None if size is None else list(map(float, size)),
                        "matrices": {str(f): matrices(f).tolist() for f in frames},
                        "rigid": None if rigid is None else {str(f): rigid(f).tolist() for f in frames}})

    for i in range(len(rollout.envs)):
        root = f"/World/Characters/c{i}"
        for link_index, link in enumerate(character.links):
            add(f"{root}/c{i}_{link.name}", "xform", lambda f, l=link_index: rollout.link_matrix(f, i, l))
        for shape, gprim in shape_prims(rollout.stage, i, character):
            add(str(gprim.GetPath()), shape.kind,
                lambda f, s=shape: rollout.shape_matrix(f, i, s), shape.size,
                lambda f, s=shape: rollout.link_matrix(f, i, s.link) @ world_matrix(s.pos, s.quat))
        for k in range(rollout.active.shape[-1]):
            add(f"{root}/c{i}_projectile{k}", "xform", lambda f, k=k: rollout.projectile_matrix(f, i, k))
        for arrow in ("goal_velocity", "goal_facing"):  # the arrow's roll is ours to choose: pxr's matrix
            arrow_prim = prim(rollout.stage, f"{root}/c{i}_{arrow}")
            add(str(arrow_prim.GetPath()), "xform", lambda f: usd_matrix(UsdGeom.XformCache(f), arrow_prim))
    objects.append({"prim": "/World/Terrain", "kind": "mesh", "matrices": {str(f): np.eye(4).tolist() for f in frames},
                    "points": rollout.terrain[0].tolist()})
    reference = {"fps": FPS, "frames": frames, "objects": objects}
    reference_path, report_path = tmp_path / "reference.json", tmp_path / "report.json"
    reference_path.write_text(json.dumps(reference))
    run = subprocess.run([BLENDER_PYTHON, os.path.join(HERE, "blender_check.py"), rollout.path, str(reference_path),
                          str(report_path)], capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    report = json.loads(report_path.read_text())
    assert report["import"] == ["FINISHED"]
    assert report["missing"] == []
    assert report["frame_range"] == [0, rollout.num_frames - 1]
    assert report["stage_fps"] == report["stage_time_codes_per_second"] == FPS  # as Blender's own USD reads the file
    assert report["fps"] == pytest.approx(FPS)
    for entry in objects:
        result = report["objects"][entry["prim"]]
        assert result["matrix_error"] <= 1e-4, (entry["prim"], result)
        if entry["kind"] != "xform":
            assert result["type"] == "MESH" and result["vertices"] > 0, (entry["prim"], result)
            assert result["surface_error"] <= 1e-4, (entry["prim"], result)
            assert result["display_color"], entry["prim"]
    assert report["objects"]["/World/Terrain"]["materials"] == ["terrain"]

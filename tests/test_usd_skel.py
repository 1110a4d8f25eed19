"""UsdSkel export (`Recorder.save(skel=True)`, `export --skel`): pxr.UsdSkel's own joint world
transforms and rigid skinning against our FK at every frame, the joint tree, rest = bind, and pxr
validation."""

import json

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdSkel

from conftest import CHARACTERS
from test_cli import train
from test_usd import THIRD_PARTY, Rollout, prim, validation_errors, world_matrix
from warp_regail import load_character
from warp_regail.assets import motion
from warp_regail.assets.kinematics import evaluate


def skeleton_of(stage, root_path):
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(prim(stage, root_path))
    cache.Populate(root, Usd.PrimDefaultPredicate)
    skeletons = [p for p in Usd.PrimRange(root.GetPrim()) if p.IsA(UsdSkel.Skeleton)]
    assert len(skeletons) == 1
    return cache, root, cache.GetSkelQuery(UsdSkel.Skeleton(skeletons[0]))


def joint_world(query, frame):
    """UsdSkel's joint world transforms as column-vector numpy matrices (L, 4, 4)."""
    return np.swapaxes(np.array(query.ComputeJointWorldTransforms(UsdGeom.XformCache(frame))), 1, 2)


@pytest.fixture(scope="module")
def skel_rollout(tmp_path_factory):
    data = Rollout(load_character(THIRD_PARTY), "cpu")
    data.path = data.recorder.save(str(tmp_path_factory.mktemp("skel") / "skel.usda"), env_offsets=data.offsets, skel=True)
    data.stage = Usd.Stage.Open(data.path)
    return data


def test_joint_world_transforms_equal_the_link_poses_at_every_frame(skel_rollout):
    data, character = skel_rollout, skel_rollout.character
    for i in range(len(data.envs)):
        _, _, query = skeleton_of(data.stage, f"/World/Characters/c{i}/c{i}_skel")
        assert [query.GetTopology().GetParent(j) for j in range(character.num_links)] == [link.parent for link in character.links]
        assert query.HasBindPose() and query.HasRestPose()
        for f in range(data.num_frames):
            world = joint_world(query, f)
            for link_index in range(character.num_links):
                assert np.abs(world[link_index] - data.link_matrix(f, i, link_index)).max() <= 1e-5, (f, i, link_index)


def test_rest_pose_is_the_bind_pose_of_forward_kinematics(skel_rollout):
    character = skel_rollout.character
    _, _, query = skeleton_of(skel_rollout.stage, "/World/Characters/c0/c0_skel")
    rest = np.swapaxes(np.array(query.ComputeJointSkelTransforms(0, True)), 1, 2)  # rest transforms composed by UsdSkel
    bind = np.swapaxes(np.array(query.GetJointWorldBindTransforms()), 1, 2)
    poses = evaluate(character, character.rest_q())
    for link_index in range(character.num_links):
        expected = world_matrix(poses["link_pos"][0, link_index], poses["link_quat"][0, link_index])
        assert np.abs(rest[link_index] - expected).max() <= 1e-6 and np.abs(bind[link_index] - expected).max() <= 1e-6


def test_shapes_are_rigidly_bound_and_follow_their_links(skel_rollout):
    data, character = skel_rollout, skel_rollout.character
    for i in range(len(data.envs)):
        cache, root, query = skeleton_of(data.stage, f"/World/Characters/c{i}/c{i}_skel")
        (binding,) = cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate)
        targets = binding.GetSkinningTargets()
        assert len(targets) == len(character.shapes)
        shapes = {}  # gprim path -> shape: each link Xform's children, in the character's shape order
        for link_index in sorted({s.link for s in character.shapes}):
            link = prim(data.stage, f"/World/Characters/c{i}/c{i}_skel/c{i}_{character.links[link_index].name}")
            children = [p.GetPath() for p in link.GetChildren()]
            assert len(children) == sum(s.link == link_index for s in character.shapes)
            shapes.update(zip(children, [s for s in character.shapes if s.link == link_index]))
        skel_to_world = np.array(UsdGeom.XformCache(0).GetLocalToWorldTransform(root.GetPrim())).T
        for f in (0, data.num_frames // 2, data.num_frames - 1):
            skinning = query.ComputeSkinningTransforms(f)
            for target in targets:
                assert target.IsRigidlyDeformed() and target.HasJointInfluences()
                shape = shapes[target.GetPrim().GetPath()]
                skinned = np.array(target.ComputeSkinnedTransform(skinning, f)).T  # in skeleton space
                assert np.abs(skel_to_world @ skinned - data.shape_matrix(f, i, shape)).max() <= 1e-5, (f, shape.name)


def test_pxr_validation_reports_no_errors(skel_rollout):
    assert validation_errors(skel_rollout.stage) == []


@pytest.mark.parametrize("name", CHARACTERS[:2])
def test_export_skel_command_animates_the_bundled_clip(name, tmp_path):
    out = tmp_path / "clip.usd"
    result = train("export", "--character", name, "--skel", "--out", str(out), "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.strip().splitlines()[-1])["out"] == str(out)
    character = load_character(name)
    clip = motion.load_clip(motion.bundled_clip_path(character), character)
    poses = evaluate(character, clip.q())
    stage = Usd.Stage.Open(str(out))
    assert stage.GetTimeCodesPerSecond() == clip.fps and stage.GetEndTimeCode() == clip.num_frames - 1
    _, _, query = skeleton_of(stage, "/World/Characters/c0/c0_skel")
    for f in range(clip.num_frames):
        world = joint_world(query, f)
        for link_index in range(character.num_links):
            expected = world_matrix(poses["link_pos"][f, link_index], poses["link_quat"][f, link_index])
            assert np.abs(world[link_index] - expected).max() <= 1e-5, (f, link_index)
    assert validation_errors(stage) == []

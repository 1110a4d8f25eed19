"""`play --bvh`: a rollout written as BVH on the character's own skeleton replays, by plain composition
of its channels (test_motion's reader, independent of the writer), the link poses of the same
rollout's USD."""

import json

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from conftest import random_policy_run
from test_cli import train
from test_motion_import import bvh_forward_kinematics
from warp_regail import load_character
from warp_regail.assets.kinematics import rest_pose


@pytest.fixture(scope="module")
def played(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("bvh")
    run_dir = random_policy_run(tmp_path / "run")
    script = tmp_path / "goals.json"
    script.write_text(json.dumps([{"t": 0, "speed": 1.0}, {"t": 0.5, "speed": 0.5, "direction_deg": 90}]))
    usd, bvh = tmp_path / "rollout.usd", tmp_path / "rollout.bvh"
    result = train("play", "--run-dir", str(run_dir), "--goals", str(script), "--seconds", "1.0", "--out", str(usd),
                   "--bvh", str(bvh), "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.strip().splitlines()[-1])["bvh"] == str(bvh)
    return run_dir, script, Usd.Stage.Open(str(usd)), str(bvh)


def test_rollout_bvh_replays_the_rollouts_link_poses(played):
    _, _, stage, path = played
    character = load_character("humanoid")
    bvh, rotation, position = bvh_forward_kinematics(path)
    frames = int(stage.GetEndTimeCode()) + 1
    assert len(bvh.motion) == frames == 30 and bvh.frame_time == pytest.approx(1.0 / stage.GetFramesPerSecond(), rel=1e-6)
    assert bvh.parents == [link.parent for link in character.links]  # one BVH joint per link, in link order
    rest, _ = rest_pose(character)  # BVH's zero channels are our rest orientations
    for f in range(frames):
        cache = UsdGeom.XformCache(f)
        for i, link in enumerate(character.links):
            world = np.array(cache.GetLocalToWorldTransform(stage.GetPrimAtPath(f"/World/Characters/c0/c0_{link.name}"))).T
            anchor = character.joints[link.joint].anchors[0] if link.joint >= 0 else np.zeros(3)
            assert np.abs(position[i][f] - (world[:3, 3] + world[:3, :3] @ anchor)).max() <= 1e-4, (f, link.name)
            assert np.abs(rotation[i][f] @ rest[i] - world[:3, :3]).max() <= 1e-4, (f, link.name)


def test_bvh_output_must_end_in_bvh(played, tmp_path, capsys):
    from train import main

    run_dir, script, _, _ = played
    status = main(["play", "--run-dir", str(run_dir), "--goals", str(script), "--seconds", "0.1", "--out", str(tmp_path / "x.usd"),
                   "--bvh", str(tmp_path / "x.txt")])
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert status == 1 and len(errors) == 1 and "must end in .bvh" in errors[0], errors
    assert not (tmp_path / "x.usd").exists()

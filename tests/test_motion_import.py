"""Clip import: DeepMimic (stance, seams, link orientations against the source skeleton, errors) and
BVH (bone directions, angle round trips both ways, errors), each against forward kinematics written
here from the files alone."""

import json
import math
import os

import numpy as np
import pytest

from conftest import DATA, shared_data
from oracle import quat_distance
import oracle as reference  # MuJoCo's scalar quaternion helpers
from test_motion import CLIPS, kernel_playback
from warp_regail.assets import motion, rotations

TPOSE_BVH = os.path.join(DATA, "tpose_mixed_orders.bvh")
TPOSE_MAP = {"Spine": "abdomen", "Neck": "neck", "LeftUpLeg": "left_hip", "LeftLeg": "left_knee", "LeftFoot": "left_ankle",
             "RightUpLeg": "right_hip", "RightLeg": "right_knee", "RightFoot": "right_ankle",
             **{f"{side}{bvh}": f"{side.lower()}_{ours}" for side in ("Left", "Right")
                for bvh, ours in (("Arm", "shoulder"), ("ForeArm", "elbow"), ("Hand", "wrist"))}}
# DeepMimic (x forward, y up, z right) -> ours (x forward, y left, z up), as in notes §2.5.
DM = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])


# --- DeepMimic ----------------------------------------------------------------------------------------


def deepmimic_forward_kinematics(frames, character_file="humanoid3d.txt"):
    """World rotation (in our axes) and position of every DeepMimic joint, straight from the real
    character file's offsets and the motion file's quaternions (independent of motion.py)."""
    with open(shared_data(character_file)) as f:
        joints = json.load(f)["Skeleton"]["Joints"]
    count = len(frames)
    rotation, position = {}, {}
    column = 8
    for joint in joints:
        name, parent = joint["Name"], joint["Parent"]
        if parent < 0:
            local = np.array([reference.quat_to_matrix(q) for q in frames[:, 4:8]])
            rotation[name], position[name] = local, frames[:, 1:4]
            continue
        if joint["Type"] == "spherical":
            local = np.array([reference.quat_to_matrix(q) for q in frames[:, column:column + 4]])
            column += 4
        elif joint["Type"] == "revolute":
            local = np.array([reference.quat_to_matrix(reference.quat_from_axis_angle([0, 0, 1], a)) for a in frames[:, column]])
            column += 1
        else:
            local = np.broadcast_to(np.eye(3), (count, 3, 3))
        parent_name = joints[parent]["Name"]
        offset = np.array([joint["AttachX"], joint["AttachY"], joint["AttachZ"]])
        position[name] = position[parent_name] + rotation[parent_name] @ offset
        rotation[name] = rotation[parent_name] @ local
    assert column == frames.shape[1]
    return {n: DM @ r @ DM.T for n, r in rotation.items()}, {n: p @ DM.T for n, p in position.items()}


DEEPMIMIC_LINKS = {"root": "pelvis", "chest": "torso", "neck": "head", **{f"{s}_{dm}": f"{s}_{ours}" for s in ("right", "left")
                   for dm, ours in (("hip", "thigh"), ("knee", "shin"), ("ankle", "foot"), ("shoulder", "upper_arm"),
                                    ("elbow", "lower_arm"), ("wrist", "hand"))}}


def test_deepmimic_walk_imports_with_alternating_stance(humanoid, device):
    clip = motion.load_deepmimic(shared_data("humanoid3d_walk.txt"), humanoid, options=motion.ClipOptions(blend_seams=False))
    checks = {c.name: c for c in clip.report.checks}
    assert checks["alternation"].ok and checks["stance:right_foot"].ok and checks["stance:left_foot"].ok
    assert checks["limits"].ok
    # One stride, right stance then left stance (notes §1.1: right frames 0-15, left 18-34).
    heights, _, _ = motion.foot_contact_points(humanoid, kernel_playback(clip, humanoid, device))
    assert heights[8, 0] < 0.02 < heights[8, 1] and heights[27, 1] < 0.02 < heights[27, 0]
    # 0.98 m/s in DeepMimic's units, scaled by the leg-length ratio (ours 0.8818 m, DeepMimic 0.8314 m).
    ratio = (0.431658 + 0.450163) / (0.421546 + 0.40987)
    assert clip.report.mean_root_speed_m_s == pytest.approx(0.978 * ratio, rel=0.02)
    assert abs(clip.report.mean_root_speed_m_s - 0.98) < 0.1
    # The known seams (data README): the loop check flags the shoulders' jump at the wrap, as a warning.
    assert not checks["loops"].ok and "shoulder" in checks["loops"].message and clip.report.ok
    assert clip.num_frames == 38 and clip.fps == pytest.approx(30.0, rel=1e-3)


def test_deepmimic_walk_seams_are_blended_over_three_frames(humanoid):
    """The file's two seams (data README: frames 18 -> 19 and the wrap, shoulders jumping ~29 deg) are
    found, reported as one warning, and spread over the frames next to them; frames away from them keep
    the file's angles."""
    raw = motion.load_deepmimic(shared_data("humanoid3d_walk.txt"), humanoid, options=motion.ClipOptions(blend_seams=False))
    clip = motion.load_deepmimic(shared_data("humanoid3d_walk.txt"), humanoid)
    checks = {c.name: c for c in clip.report.checks}
    assert checks["loops"].ok and clip.report.ok
    assert [c.name for c in clip.report.warnings()] == ["seams"]
    assert "frames 18 -> 19" in checks["seams"].message and "frames 37 -> 0" in checks["seams"].message
    names = [n for joint in humanoid.joints for n in joint.dof_names]

    def steps(c):
        a = c.joint_angles
        return np.abs(np.vstack([a[1:], a[:1]]) - a)  # step k: frame k -> k + 1, the last one the wrap

    before, after = steps(raw), steps(clip)
    for name in ("right_shoulder_z", "left_shoulder_z"):
        k = names.index(name)
        seam = before[[18, 37], k].max()
        assert np.degrees(seam) > 25 and after[:, k].max() < seam / 3  # its excess shared by six steps, a quarter at most each
    changed = np.flatnonzero(np.abs(clip.joint_angles - raw.joint_angles).max(axis=1) > 1e-12)
    assert set(changed) <= {16, 17, 18, 19, 20, 21, 35, 36, 37, 0, 1, 2}


def test_deepmimic_link_orientations_match_the_source_skeleton(humanoid):
    """Both rest poses stand with arms down: each mapped link's world orientation equals the DeepMimic
    joint frame's (rotated to z up), and bones point the same way, frame by frame."""
    with open(shared_data("humanoid3d_walk.txt")) as f:
        frames = np.array(json.load(f)["Frames"])[:-1]
    rotation, position = deepmimic_forward_kinematics(frames)
    clip = motion.load_deepmimic(shared_data("humanoid3d_walk.txt"), humanoid, options=motion.ClipOptions(blend_seams=False))
    assert not any("clamped" in note for note in clip.notes)
    poses = motion.playback(clip, humanoid)
    for dm, link in DEEPMIMIC_LINKS.items():
        index = humanoid.link_index(link)
        theirs = rotations.matrix_to_quat(rotation[dm])
        assert quat_distance(poses["link_quat"][:, index], theirs).max() < 1e-4, link
    for parent, child in (("right_hip", "right_knee"), ("left_knee", "left_ankle"), ("chest", "neck"),
                          ("right_shoulder", "right_elbow"), ("left_elbow", "left_wrist")):
        ours = poses["link_pos"][:, humanoid.link_index(DEEPMIMIC_LINKS[child])] - poses["link_pos"][:, humanoid.link_index(DEEPMIMIC_LINKS[parent])]
        theirs = position[child] - position[parent]
        cosine = np.sum(ours * theirs, 1) / np.linalg.norm(ours, axis=1) / np.linalg.norm(theirs, axis=1)
        assert np.degrees(np.arccos(np.clip(cosine, -1, 1))).max() < 0.05, (parent, child)


def test_deepmimic_errors_name_the_file(humanoid, tmp_path):
    path = tmp_path / "short.txt"
    path.write_text(json.dumps({"Loop": "wrap", "Frames": [[0.033] + [0.0] * 42] * 3}))
    with pytest.raises(motion.ClipError, match=f"{path}: field 'Frames' has shape"):
        motion.load_deepmimic(str(path), humanoid)
    path.write_text(json.dumps({"Loop": "wrap"}))
    with pytest.raises(motion.ClipError, match=f"{path}: missing field 'Frames'"):
        motion.load_deepmimic(str(path), humanoid)


# --- BVH ----------------------------------------------------------------------------------------------


def bvh_forward_kinematics(path):
    """Joint world positions and rotations (our axes, metres) of a y-up, +z-facing, centimetre BVH, by
    plain composition of its channels in listed order (independent of motion.py's BVH code)."""
    bvh = motion.read_bvh(path)
    letters = {"X": [1.0, 0, 0], "Y": [0, 1.0, 0], "Z": [0, 0, 1.0]}
    axes = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]])  # rows: our x, y, z in BVH coordinates
    rotation, position = [], []
    for j, parent in enumerate(bvh.parents):
        columns = bvh.columns(j)
        local = np.empty((len(bvh.motion), 3, 3))
        for f, row in enumerate(bvh.motion):
            q = np.array([1.0, 0.0, 0.0, 0.0])
            for channel, k in zip(bvh.channels[j], columns):
                if channel.endswith("rotation"):
                    q = reference.quat_multiply(q, reference.quat_from_axis_angle(letters[channel[0]], math.radians(row[k])))
            local[f] = reference.quat_to_matrix(q)
        if parent < 0:
            translation = np.array([[row[k] for c, k in zip(bvh.channels[j], columns) if c.endswith("position")] for row in bvh.motion])
            position.append(bvh.offsets[j] + translation)
            rotation.append(local)
        else:
            position.append(position[parent] + rotation[parent] @ bvh.offsets[j])
            rotation.append(rotation[parent] @ local)
    return bvh, [axes @ r @ axes.T for r in rotation], [0.01 * p @ axes.T for p in position]


def test_bvh_import_points_every_bone_like_the_file(humanoid):
    """A T-pose file with rotation orders unlike ours: after import, each of our bones points where the
    file's bone points (rest poses aligned bone by bone), and feet keep the file's full orientation."""
    bvh, rotation, position = bvh_forward_kinematics(TPOSE_BVH)
    clip = motion.load_bvh(TPOSE_BVH, humanoid, TPOSE_MAP, options=motion.ClipOptions(strict=False))  # a pose, no walk
    assert not any("clamped" in note for note in clip.notes)
    poses = motion.playback(clip, humanoid)
    link = {name: humanoid.joints[humanoid.joint_index(ours)].link for name, ours in TPOSE_MAP.items()}
    link[bvh.names[0]] = 0
    bones = [("LeftUpLeg", "LeftLeg"), ("RightLeg", "RightFoot"), ("LeftArm", "LeftForeArm"), ("RightArm", "RightForeArm"),
             ("LeftForeArm", "LeftHand"), ("RightForeArm", "RightHand"), ("Spine", "Neck")]
    for parent, child in bones:
        theirs = position[bvh.names.index(child)] - position[bvh.names.index(parent)]
        ours = poses["link_pos"][:, link[child]] - poses["link_pos"][:, link[parent]]
        cosine = np.sum(ours * theirs, 1) / np.linalg.norm(ours, axis=1) / np.linalg.norm(theirs, axis=1)
        assert np.degrees(np.arccos(np.clip(cosine, -1, 1))).max() < 0.05, (parent, child)
    for name in ("Hips", "LeftFoot", "RightFoot", "LeftLeg"):  # legs stand as ours at rest: whole frames agree
        theirs = rotations.matrix_to_quat(rotation[bvh.names.index(name)])
        assert quat_distance(poses["link_quat"][:, link[name]], theirs).max() < 1e-4, name
    assert np.abs(clip.root_pos - position[0]).max() < 1e-9


def test_bvh_to_ours_to_bvh_keeps_the_files_angles(humanoid, tmp_path):
    original = motion.read_bvh(TPOSE_BVH)
    clip = motion.load_bvh(TPOSE_BVH, humanoid, TPOSE_MAP, options=motion.ClipOptions(strict=False))
    path = tmp_path / "again.bvh"
    motion.save_bvh(clip, humanoid, str(path), skeleton=original, joint_map=TPOSE_MAP)
    again = motion.read_bvh(str(path))
    assert again.names == original.names and again.channels == original.channels
    rotations = [k for j in range(len(original.names)) for c, k in zip(original.channels[j], original.columns(j))
                 if c.endswith("rotation")]
    assert np.radians(np.abs(again.motion[:, rotations] - original.motion[:, rotations])).max() < 1e-4
    assert np.abs(again.motion - original.motion).max() < 1e-4  # root translation (cm) too


@pytest.mark.parametrize("name", ["humanoid", "quadruped"])
def test_ours_to_bvh_to_ours_keeps_every_angle(name, humanoid, quadruped, tmp_path):
    character = {"humanoid": humanoid, "quadruped": quadruped}[name]
    clip = motion.load_clip(CLIPS[name], character)
    path = tmp_path / f"{name}.bvh"
    motion.save_bvh(clip, character, str(path))
    again = motion.load_bvh(str(path), character, loop=True)
    assert np.abs(again.joint_angles - clip.joint_angles).max() < 1e-4
    assert np.abs(again.root_pos - clip.root_pos).max() < 1e-6
    assert quat_distance(again.root_quat, clip.root_quat).max() < 1e-4
    assert again.fps == pytest.approx(clip.fps, rel=1e-6) and again.notes == []
    # Our joints' axes are the file's coordinate axes: each joint is written in its own Euler order,
    # so the channels are our angles (in degrees), e.g. abdomen y, x, z -> BVH X, Z, Y (y-up, +z forward).
    bvh = motion.read_bvh(str(path))
    letter = {"x": "Z", "y": "X", "z": "Y"}
    for joint in character.joints:
        j = bvh.names.index(joint.name)
        assert bvh.channels[j] == [letter[hinge[-1]] + "rotation" for hinge in joint.dof_names]
        ours = np.degrees(clip.joint_angles[:, joint.dof_start: joint.dof_start + joint.num_dofs])
        assert np.abs(bvh.motion[:, bvh.columns(j)] - ours).max() < 1e-5


BAD_BVH = {
    "unknown channel 'Wrotation'": ("Zrotation Xrotation Yrotation\n  JOINT", "Wrotation Xrotation Yrotation\n  JOINT"),
    "MOTION has": ("Frame Time: 0.0333333\n", "Frame Time: 0.0333333\n1 2 3\n"),
    "expected a number, got 'abc'": ("OFFSET 0.00 14.00", "OFFSET 0.00 abc"),
}


@pytest.mark.parametrize("message", list(BAD_BVH))
def test_bvh_errors_name_the_file_and_line(humanoid, tmp_path, message):
    old, new = BAD_BVH[message]
    text = open(TPOSE_BVH).read()
    assert old in text
    path = tmp_path / "bad.bvh"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(motion.ClipError) as error:
        motion.load_bvh(str(path), humanoid, TPOSE_MAP)
    assert str(path) in str(error.value) and message in str(error.value)
    if message != "MOTION has":
        assert f"{path}:" in str(error.value) and str(error.value).split(":")[1].strip().isdigit()

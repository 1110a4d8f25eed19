"""Bring your own clip: DeepMimic clips of any skeleton (its character file), AMP / poselib motions, BVH
flags and a foot-height correction, stance thresholds that scale, formats told from the content, and
the DeepMimic walk training with the command our own clip trains with."""

import json
import os

import mujoco
import numpy as np
import pytest

from conftest import DATA, shared_data
from oracle import quat_distance
from test_byoc import public
from warp_regail.tools.convert import convert
from test_cli import train
from test_motion import CLIPS
from test_motion_import import deepmimic_forward_kinematics
from test_training import SMALL
from warp_regail import load_character
from warp_regail.assets import motion
from warp_regail.assets.motion.checks import stance_thresholds
from warp_regail.assets.rotations import quat_to_matrix

WALK = os.path.join(DATA, "deepmimic", "humanoid3d_walk.txt")


@pytest.fixture(scope="module")
def humanoid():
    return load_character("humanoid")


def last_json(result):
    return json.loads(result.stdout.strip().splitlines()[-1])


# --- DeepMimic: any skeleton ----------------------------------------------------------------------------


def test_deepmimic_character_file_gives_the_built_in_humanoid_import(humanoid):
    built_in = motion.load_deepmimic(WALK, humanoid)
    from_file = motion.load_deepmimic(WALK, humanoid, skeleton=shared_data("humanoid3d.txt"))
    assert np.array_equal(built_in.q(), from_file.q()) and np.array_equal(built_in.loop_offset, from_file.loop_offset)


def dog_frames(count=24, fps=60.0):
    """A made-up dog3d motion (84 numbers a frame): the root walking +x (DeepMimic axes: y up) at 1.2 m/s
    and swaying, every spherical joint turning up to 4 deg about a drifting axis, elbows and knees
    flexing, all inside our quadruped's limits."""
    layout = motion.deepmimic.read_deepmimic_skeleton(shared_data("dog3d_skeleton.txt"))
    t = np.arange(count) / fps
    rng = np.random.default_rng(7)
    frames = [np.full(count, 1.0 / fps), 1.2 * t, 0.62 + 0.01 * np.sin(8 * t), 0.02 * np.sin(4 * t)]
    yaw = 0.1 * np.sin(3 * t)
    frames += [np.cos(yaw / 2), 0 * t, np.sin(yaw / 2), 0 * t]
    for name, _, _, values in layout[1:]:
        if values == 4:
            axis = rng.normal(size=3) + 0.5 * np.sin(5 * t + rng.uniform(0, 6))[:, None]
            axis /= np.linalg.norm(axis, axis=1, keepdims=True)
            angle = np.radians(4) * np.sin(6 * t + rng.uniform(0, 6))
            frames += [np.cos(angle / 2), *(np.sin(angle / 2)[:, None] * axis).T]
        elif values == 1:  # DeepMimic's ranges: forearms [0, pi], legs [-pi, 0]; flexed where ours bend at rest
            frames.append(0.3 + 0.05 * np.sin(6 * t) if "forearm" in name else -0.5 - 0.05 * np.sin(6 * t))
    return np.stack(frames, axis=1)


def test_deepmimic_dog_clip_maps_onto_our_quadruped(tmp_path):
    """dog3d's skeleton from its character file, the built-in map onto our quadruped: each mapped bone of
    ours points where the dog's bone points in the file's own forward kinematics, every frame."""
    quadruped = load_character("quadruped")
    frames = dog_frames()
    path = tmp_path / "dog_walk.txt"
    path.write_text(json.dumps({"Loop": "none", "Frames": frames.tolist()}))
    with pytest.raises(motion.ClipError, match=r"has shape \(24, 84\), expected \(T, 44\) of the humanoid3d layout.*--skeleton"):
        motion.load_deepmimic(str(path), quadruped)
    clip = motion.load_deepmimic(str(path), quadruped, skeleton=shared_data("dog3d_skeleton.txt"),
                                 options=motion.ClipOptions(strict=False))
    assert not any("clamped" in note for note in clip.notes)
    rotation, position = deepmimic_forward_kinematics(frames, "dog3d_skeleton.txt")
    poses = motion.playback(clip, quadruped)
    links = {"spine1": "chest", "neck": "neck", "head": "head", "left_shoulder": "front_left_upper",
             "left_forearm": "front_left_lower", "left_hand": "front_left_paw", "right_upper_leg": "hind_right_upper",
             "right_leg": "hind_right_lower", "right_foot": "hind_right_paw"}
    centre = {}  # our joint centres: each link's first pivot, carried with the link
    for name, link_name in links.items():
        link = quadruped.link_index(link_name)
        anchor = quadruped.joints[quadruped.links[link].joint].anchors[0]
        centre[name] = poses["link_pos"][:, link] + np.einsum("nij,j->ni", quat_to_matrix(poses["link_quat"][:, link]), anchor)
    for parent, child in (("spine1", "neck"), ("neck", "head"), ("left_shoulder", "left_forearm"), ("left_forearm", "left_hand"),
                          ("right_upper_leg", "right_leg"), ("right_leg", "right_foot")):
        ours, theirs = centre[child] - centre[parent], position[child] - position[parent]
        cosine = np.sum(ours * theirs, 1) / np.linalg.norm(ours, axis=1) / np.linalg.norm(theirs, axis=1)
        assert np.degrees(np.arccos(np.clip(cosine, -1, 1))).max() < 0.05, (parent, child)


# --- AMP / poselib --------------------------------------------------------------------------------------


def amp_file(path, model, qpos, fps=60.0):
    """A poselib SkeletonMotion dict as IsaacGymEnvs writes it (np.save of a dict; quaternions x, y, z, w,
    local to the parent), its rotations taken from MuJoCo's body orientations at the given qpos."""
    data = mujoco.MjData(model)
    rotations = []
    for q in qpos:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        local = []
        for body in range(1, model.nbody):
            parent = model.body_parentid[body]
            quat = data.xquat[body].copy()
            if parent > 0:
                mujoco.mju_mulQuat(quat, np.array([1.0, -1.0, -1.0, -1.0]) * data.xquat[parent], data.xquat[body])
            local.append(quat[[1, 2, 3, 0]])
        rotations.append(local)
    tensor = lambda array: {"arr": np.asarray(array, dtype=np.float64), "context": {"dtype": "float64"}}
    names = [model.body(b).name for b in range(1, model.nbody)]
    motion_dict = {"rotation": tensor(rotations), "root_translation": tensor(qpos[:, :3]),
                   "global_velocity": tensor(np.zeros((len(qpos), len(names), 3))),
                   "global_angular_velocity": tensor(np.zeros((len(qpos), len(names), 3))),
                   "skeleton_tree": {"node_names": names, "parent_indices": tensor(model.body_parentid[1:] - 1),
                                     "local_translation": tensor(model.body_pos[1:])},
                   "is_local": True, "fps": np.array(fps), "__name__": "SkeletonMotion"}
    np.save(path, motion_dict, allow_pickle=True)


def test_amp_motion_gives_back_the_angles_mujoco_posed(tmp_path):
    """AMP humanoid MJCF posed by MuJoCo at known angles, written as a poselib .npy and read onto the same
    MJCF (converted: fitting needs its feet named): the angles and the root come back (the built-in map
    serves the file's own joint names)."""
    with pytest.raises(motion.ClipError, match="names no feet .*`train.py convert` the character first"):
        amp_file(str(tmp_path / "one.npy"), mujoco.MjModel.from_xml_path(public("amp_humanoid.xml")), np.tile(
            np.concatenate([[0, 0, 1, 1, 0, 0, 0], np.zeros(28)]), (2, 1)))
        motion.load_amp(str(tmp_path / "one.npy"), load_character(public("amp_humanoid.xml")))
    convert(public("amp_humanoid.xml"), str(tmp_path / "amp.xml"), device="cpu")
    character = load_character(str(tmp_path / "amp.xml"))
    model = mujoco.MjModel.from_xml_path(public("amp_humanoid.xml"))
    rng = np.random.default_rng(3)
    count = 30
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    t = np.arange(count)[:, None] / 60.0
    angles = np.clip(0.5 * np.sin(5 * t + rng.uniform(0, 6, character.num_dofs)), lower, upper)  # Euler middle angles < 90 deg
    qpos = np.zeros((count, model.nq))
    qpos[:, 0], qpos[:, 2] = 1.4 * t[:, 0], 0.95
    qpos[:, 3:7] = np.stack([np.cos(0.2 * t[:, 0]), 0 * t[:, 0], 0 * t[:, 0], np.sin(0.2 * t[:, 0])], axis=1)
    qpos[:, 7:] = angles
    path = str(tmp_path / "walk.npy")
    amp_file(path, model, qpos)
    assert motion.clip_format(path) == "amp"
    clip = motion.load_amp(path, character, options=motion.ClipOptions(strict=False, ground="none"))
    assert np.abs(clip.joint_angles - angles).max() < 1e-9
    assert np.abs(clip.root_pos - qpos[:, :3]).max() < 1e-9 and quat_distance(clip.root_quat, qpos[:, 3:7]).max() < 1e-9
    assert clip.fps == 60.0 and not clip.loop


def test_amp_reader_unpickles_nothing_but_arrays(tmp_path):
    """A .npy whose pickle would call a function (here: open a file) is refused before it runs."""
    marker = tmp_path / "ran"

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    path = tmp_path / "evil.npy"
    np.save(path, np.array(Payload(), dtype=object), allow_pickle=True)
    with pytest.raises(motion.ClipError, match=r"not a poselib SkeletonMotion \(\w+\.open is not a dict, list or numpy array"):
        motion.load_amp(str(path), load_character("humanoid"))
    assert not marker.exists()


def test_clip_format_comes_from_the_content(tmp_path, humanoid):
    """Extensions lie: DeepMimic JSON named .json, BVH named .txt, our clip named .data; others refused."""
    names = {"deepmimic": ("walk.json", open(WALK).read()), "native": ("walk.data", open(CLIPS["humanoid"]).read())}
    bvh = tmp_path / "walk.txt"
    motion.save_bvh(motion.load_clip(CLIPS["humanoid"], humanoid), humanoid, str(bvh))
    for kind, (name, text) in names.items():
        (tmp_path / name).write_text(text)
        assert motion.clip_format(str(tmp_path / name)) == kind
    assert motion.clip_format(str(bvh)) == "bvh"
    (tmp_path / "notes.txt").write_text("a walk, 30 fps\n")
    with pytest.raises(motion.ClipError, match="not a clip format we read"):
        motion.clip_format(str(tmp_path / "notes.txt"))
    (tmp_path / "other.json").write_text('{"frames": []}')
    with pytest.raises(motion.ClipError, match="neither our 'format'"):
        motion.clip_format(str(tmp_path / "other.json"))


# --- BVH: flags and a foot-height correction -----------------------------------------------------------


def hovering_walk(tmp_path, humanoid):
    """Our walk as mocap BVH with the feet 3.5 cm above the floor, as a marker offset leaves them, except
    for two frames where the root dips back down (a dropped marker): the clip's lowest foot point is
    there, so grounding the lowest point leaves every other stance 3.5 cm up."""
    path = tmp_path / "walk.bvh"
    motion.save_bvh(motion.load_clip(CLIPS["humanoid"], humanoid), humanoid, str(path))
    bvh = motion.read_bvh(str(path))
    height = bvh.columns(0)[bvh.channels[0].index("Yposition")]
    lifted = bvh.motion.copy()
    lifted[:, height] += 3.5  # centimetres
    lifted[[10, 11], height] -= 3.5
    motion.write_bvh(motion.bvh.Bvh(bvh.names, bvh.parents, bvh.offsets, bvh.channels, bvh.end_sites, bvh.frame_time, lifted),
                     str(path))
    return path


def test_bvh_walk_with_hovering_feet_imports_with_warnings_and_a_correction(tmp_path, humanoid):
    path = hovering_walk(tmp_path, humanoid)
    result = train("clip", "--character", "humanoid", "--clip", str(path), "--loop", "--json")
    report = last_json(result)
    assert result.returncode == 0 and report["format"] == "bvh" and report["valid"]
    assert not report["checks"]["stance:right_foot"]["ok"] and not report["checks"]["stance:left_foot"]["ok"]
    assert all(report["checks"][name]["severity"] == "warning" for name in ("stance:right_foot", "stance:left_foot"))
    assert train("clip", "--character", "humanoid", "--clip", str(path), "--loop", "--strict").returncode == 1
    result = train("clip", "--character", "humanoid", "--clip", str(path), "--loop", "--ground", "feet", "--strict", "--json")
    report = last_json(result)
    assert result.returncode == 0 and report["warnings"] == [], report["warnings"]
    assert all(0.35 <= fraction <= 0.7 for fraction in report["stance_fraction"].values())
    assert any("to put the lower foot on z = 0 in every frame" in note for note in report["notes"])


def test_bvh_units_and_axes_flags(tmp_path, humanoid):
    """The same walk written in metres, z up, facing +x, read with --units 1 --up z --forward x: the same
    clip as from centimetres, y up, facing +z."""
    clip = motion.load_clip(CLIPS["humanoid"], humanoid)
    default, other = tmp_path / "cm.bvh", tmp_path / "m.bvh"
    motion.save_bvh(clip, humanoid, str(default))
    motion.save_bvh(clip, humanoid, str(other), units_m=1.0, up="z", forward="x")
    assert motion.read_bvh(str(default)).channels != motion.read_bvh(str(other)).channels
    a = motion.load_any_clip(str(default), humanoid, loop=True)
    b = motion.load_any_clip(str(other), humanoid, units_m=1.0, up="z", forward="x", loop=True)
    assert np.abs(a.q() - b.q()).max() < 1e-5
    result = train("clip", "--character", "humanoid", "--clip", str(other), "--units", "1", "--up", "z", "--forward", "x",
                   "--loop", "--json")
    assert result.returncode == 0 and last_json(result)["mean_root_speed_m_s"] == pytest.approx(a.report.mean_root_speed_m_s)
    result = train("clip", "--character", "humanoid", "--clip", str(other), "--up", "x", "--forward", "x")
    assert result.returncode == 1 and "must be different axes" in result.stderr and "Traceback" not in result.stderr


# --- stance thresholds ----------------------------------------------------------------------------------


def test_stance_thresholds_scale_with_speed_and_frame_rate(humanoid):
    assert stance_thresholds(1.0, 30.0) == (0.02, 0.1)  # walks keep 2 cm and 0.1 m/s
    height, speed = stance_thresholds(3.6, 30.0)  # DeepMimic's run
    assert height == pytest.approx(0.048) and speed == pytest.approx(0.24)
    assert stance_thresholds(1.0, 15.0) == (0.02, pytest.approx(0.2))
    lifted = motion.load_clip(CLIPS["humanoid"], humanoid)
    lifted.root_pos[:, 2] += 0.03
    checks = {c.name: c for c in motion.validate(lifted, humanoid).checks}
    assert not checks["stance:left_foot"].ok
    checks = {c.name: c for c in motion.validate(lifted, humanoid, stance_height_m=0.05).checks}
    assert checks["stance:left_foot"].ok and "within 0.05 m" in checks["stance:left_foot"].message


# --- training on an imported clip ------------------------------------------------------------------------


def test_deepmimic_walk_trains_with_the_command_our_clip_trains_with(tmp_path):
    """`train.py train` with and without --clip: both run the same iterations on their clip, finite."""
    reports = []
    for name, extra in (("ours", []), ("deepmimic", ["--clip", WALK])):
        run_dir = tmp_path / name
        result = train("train", "--run-dir", str(run_dir), "--max-samples", "64", "--no-usd", "--json", *extra, *SMALL)
        assert result.returncode == 0, result.stderr
        reports.append(last_json(result))
        rows = [json.loads(line) for line in open(run_dir / "metrics.jsonl")]
        assert all(np.isfinite(row["disc_reward"]) and np.isfinite(row["r_v"]) for row in rows)
    assert reports[0]["iterations"] == reports[1]["iterations"] == 2
    saved = open(tmp_path / "deepmimic" / "config.yaml").read()
    assert f"clip: {WALK}" in saved


def test_first_training_run_on_a_converted_public_humanoid(tmp_path):
    """The README's walkthrough ends here: AMP's humanoid converted, DeepMimic's walk on it, one iteration."""
    convert(public("amp_humanoid.xml"), str(tmp_path / "amp_ours.xml"), springs_as_servos=True, device="cpu")
    result = train("train", "--character", str(tmp_path / "amp_ours.xml"), "--clip", WALK, "--run-dir", str(tmp_path / "run"),
                   "--max-samples", "32", "--no-usd", "--json", *SMALL)
    assert result.returncode == 0, result.stderr
    assert last_json(result)["iterations"] == 1
    saved = open(tmp_path / "run" / "config.yaml").read()
    assert f"character: {tmp_path / 'amp_ours.xml'}" in saved and f"clip: {WALK}" in saved

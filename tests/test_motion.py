import itertools
import json
import math
import os

import numpy as np
import pytest

from conftest import DATA, shared_data
from oracle import quat_distance
import oracle as reference  # MuJoCo's scalar quaternion helpers
from warp_regail import load_character
from warp_regail.assets import motion, rotations
from warp_regail.sim.kinematics import evaluate


def kernel_playback(clip, character, device):
    """The clip's frames through the device's FK and velocity kernels (motion.playback runs numpy)."""
    return evaluate(character, clip.q(), clip.qd(), device=device)

CLIPS = {name: motion.bundled_clip_path(load_character(name)) for name in ("humanoid", "quadruped")}
TPOSE_BVH = os.path.join(DATA, "tpose_mixed_orders.bvh")
TPOSE_MAP = {"Spine": "abdomen", "Neck": "neck", "LeftUpLeg": "left_hip", "LeftLeg": "left_knee", "LeftFoot": "left_ankle",
             "RightUpLeg": "right_hip", "RightLeg": "right_knee", "RightFoot": "right_ankle",
             **{f"{side}{bvh}": f"{side.lower()}_{ours}" for side in ("Left", "Right")
                for bvh, ours in (("Arm", "shoulder"), ("ForeArm", "elbow"), ("Hand", "wrist"))}}
# DeepMimic (x forward, y up, z right) -> ours (x forward, y left, z up), as in notes §2.5.
DM = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])


@pytest.fixture(scope="module")
def humanoid():
    return load_character("humanoid")


@pytest.fixture(scope="module")
def quadruped():
    return load_character("quadruped")


def reference_matrix(axes, angles):
    """R(axes[0], a0)·R(axes[1], a1)·… from MuJoCo's quaternion helpers (not ours)."""
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for axis, angle in zip(axes, angles):
        q = reference.quat_multiply(q, reference.quat_from_axis_angle(axis, angle))
    return reference.quat_to_matrix(q)


# --- rotations -------------------------------------------------------------------------------------


def test_euler_decomposition_inverts_every_order_of_three_orthogonal_axes():
    rng = np.random.default_rng(0)
    for order in itertools.permutations(np.eye(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            axes = np.array(order) * np.array(signs)[:, None]
            for _ in range(5):
                angles = rng.uniform(-2.5, 2.5, 3)
                angles[1] = rng.uniform(-1.4, 1.4)  # the middle angle's principal range
                decomposed = rotations.euler_from_matrix(reference_matrix(axes, angles), axes)
                assert np.abs(decomposed - angles).max() < 1e-9, (axes, angles, decomposed)


def test_euler_decomposition_of_a_tilted_frame_and_a_single_axis():
    rng = np.random.default_rng(1)
    frame = reference.quat_to_matrix(reference.quat_from_axis_angle([1.0, 2.0, -0.5], 0.7))
    angles = np.array([0.4, -1.1, 2.0])
    assert np.allclose(rotations.euler_from_matrix(reference_matrix(frame.T, angles), frame.T), angles, atol=1e-9)
    axis = np.array([0.0, 0.6, 0.8])
    for angle in rng.uniform(-3.0, 3.0, 5):
        assert rotations.euler_from_matrix(reference_matrix([axis], [angle]), axis[None])[0] == pytest.approx(angle, abs=1e-9)
    with pytest.raises(ValueError, match="orthogonal"):
        rotations.euler_from_matrix(np.eye(3), np.array([[1.0, 0, 0], [1.0, 1.0, 0], [0, 0, 1.0]]))


# --- our format ---------------------------------------------------------------------------------------


def test_clip_round_trip_is_exact_and_the_write_atomic(humanoid, tmp_path):
    clip = motion.load_clip(CLIPS["humanoid"], humanoid)
    path = tmp_path / "copy.json"
    motion.save_clip(clip, str(path))
    again = motion.load_clip(str(path), humanoid)
    assert os.listdir(tmp_path) == ["copy.json"]  # no temporary file left behind
    for field in ("root_pos", "root_quat", "joint_angles", "loop_offset"):
        assert np.array_equal(getattr(again, field), getattr(clip, field)), field
    assert (again.fps, again.loop) == (clip.fps, clip.loop)
    assert again.q().shape == (clip.num_frames, humanoid.nq) and again.qd().shape == (clip.num_frames, humanoid.nv)


def _broken(data, change):
    data = json.loads(json.dumps(data))
    change(data)
    return data


MALFORMED = {
    "missing field 'fps'": lambda d: d.pop("fps"),
    "field 'root_pos' has shape": lambda d: d.update(root_pos=[row[:2] for row in d["root_pos"]]),
    "field 'root_quat' has shape": lambda d: d.update(root_quat=d["root_quat"][:-1]),
    "unknown joint name 'tail'": lambda d: d["joints"].update(tail=d["joints"]["neck"]),
    "joint 'neck' of character 'humanoid' is missing": lambda d: d["joints"].pop("neck"),
    "field 'joints.neck' frame 3: non-finite": lambda d: d["joints"]["neck"][3].__setitem__(0, float("nan")),
    "field 'root_quat' frame 2: not a unit quaternion": lambda d: d["root_quat"].__setitem__(2, [0.0, 0.0, 0.0, 0.0]),
    "field 'dof_names.neck'": lambda d: d["dof_names"]["neck"].reverse(),
    "field 'loop' must be bool": lambda d: d.update(loop="yes"),
    "field 'format'": lambda d: d.update(format="bvh"),
}


@pytest.mark.parametrize("message", list(MALFORMED))
def test_malformed_clip_errors_name_the_file_and_field(humanoid, tmp_path, message):
    with open(CLIPS["humanoid"]) as f:
        data = json.load(f)
    path = tmp_path / "broken.json"
    path.write_text(json.dumps(_broken(data, MALFORMED[message])))
    with pytest.raises(motion.ClipError) as error:
        motion.load_clip(str(path), humanoid)
    assert str(path) in str(error.value) and message in str(error.value)


def test_invalid_json_names_the_line(humanoid, tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{\n  "format": "warp-regail-clip",\n  "fps": ,\n}')
    with pytest.raises(motion.ClipError, match=f"{path}:3: not valid JSON"):
        motion.load_clip(str(path), humanoid)


# --- velocities and resampling -----------------------------------------------------------------------


def test_qd_follows_mujocos_convention_on_a_constant_body_rate(humanoid):
    """A root spinning at a constant body-frame rate ω (q(t) = q0·exp(ω t)) moving at constant v with
    angles ramping linearly: central differences must return ω (root frame), v (world) and the ramps."""
    count, fps = 40, 30.0
    t = np.arange(count) / fps
    omega, v = np.array([0.4, -1.3, 2.2]), np.array([1.1, -0.2, 0.05])
    q0 = reference.quat_from_axis_angle([0.3, 1.0, -0.4], 1.2)
    quat = np.array([reference.quat_multiply(q0, reference.quat_from_axis_angle(omega, np.linalg.norm(omega) * s)) for s in t])
    rates = np.linspace(-0.5, 0.5, humanoid.num_dofs)
    clip = motion.Clip("humanoid", motion.joint_layout(humanoid), fps, False, t[:, None] * v, quat, t[:, None] * rates)
    qd = clip.qd()
    assert np.abs(qd[:, 0:3] - v).max() < 1e-12
    assert np.abs(qd[:, 3:6] - omega).max() < 1e-9
    assert np.abs(qd[:, 6:] - rates).max() < 1e-12


def test_sampling_and_resampling_keep_frames_period_and_loop_offset(humanoid):
    clip = motion.load_clip(CLIPS["humanoid"], humanoid)
    q = clip.q()
    assert np.abs(clip.sample(np.arange(clip.num_frames) / clip.fps) - q).max() < 1e-12
    later = clip.sample(np.arange(clip.num_frames) / clip.fps + 2 * clip.duration)
    assert np.abs(later[:, :3] - (q[:, :3] + 2 * clip.loop_offset)).max() < 1e-9
    assert np.abs(later[:, 3:] - q[:, 3:]).max() < 1e-9
    double = clip.resample(2 * clip.fps)
    assert double.num_frames == 2 * clip.num_frames and double.duration == pytest.approx(clip.duration)
    assert np.abs(double.q()[::2] - q).max() < 1e-12  # the old frames are among the new ones
    half = double.resample(clip.fps)
    assert np.abs(half.q() - q).max() < 1e-12
    odd = clip.resample(25.0)  # 26.67 frames do not fit the period: the nearest whole count does
    assert odd.num_frames == round(clip.duration * 25.0) and odd.duration == pytest.approx(clip.duration)
    assert np.abs(np.linalg.norm(odd.root_quat, axis=1) - 1).max() < 1e-12


def _finite_difference_velocities(clip, poses):
    """Central differences of link positions and orientations between neighbouring frames (a loop
    wraps, shifted by its loop offset), world frame; end frames of an open clip left out."""
    pos, quat = poses["link_pos"], poses["link_quat"]
    before, after = np.roll(pos, 1, axis=0), np.roll(pos, -1, axis=0)
    before[0] -= clip.loop_offset
    after[-1] += clip.loop_offset
    linear = (after - before) * clip.fps / 2
    turn = rotations.quat_multiply(np.roll(quat, -1, axis=0), rotations.quat_conjugate(np.roll(quat, 1, axis=0)))
    angular = rotations.quat_log(turn) * clip.fps / 2
    keep = slice(None) if clip.loop else slice(1, -1)
    return linear[keep], angular[keep], keep


def test_kernel_velocities_match_finite_differences_of_a_fast_synthetic_clip(humanoid, device):
    """Large, fast root rotations and joint motion at 600 fps: any mix-up of frames (root angular
    velocity in world instead of the root frame, Euler rates on the wrong axes) shows at once."""
    fps, count = 600.0, 300
    t = np.arange(count) / fps
    rotation = np.stack([1.2 * np.sin(3 * t), 0.8 * np.cos(2 * t), 2.0 * t], -1)  # rotation vectors
    angle = np.linalg.norm(rotation, axis=1, keepdims=True)
    quat = np.concatenate([np.cos(angle / 2), np.sin(angle / 2) * rotation / angle], axis=1)
    lower, upper = humanoid.dof_array("lower"), humanoid.dof_array("upper")
    phase = np.random.default_rng(2).uniform(0, 2 * np.pi, humanoid.num_dofs)
    angles = (lower + upper) / 2 + 0.4 * (upper - lower) * np.sin(4 * t[:, None] + phase)
    root = np.stack([1.3 * t, 0.2 * np.sin(5 * t), 1.0 + 0.1 * np.cos(7 * t)], -1)
    clip = motion.Clip("humanoid", motion.joint_layout(humanoid), fps, False, root, quat, angles)
    poses = kernel_playback(clip, humanoid, device)
    linear, angular, keep = _finite_difference_velocities(clip, poses)
    assert np.abs(poses["link_linear_velocity"][keep] - linear).max() < 2e-3
    assert np.abs(poses["link_angular_velocity"][keep] - angular).max() < 2e-3


@pytest.mark.parametrize("name", ["humanoid", "quadruped", "deepmimic"])
def test_kernel_velocities_match_finite_differences_over_the_clips(name, humanoid, quadruped, device):
    if name == "deepmimic":
        character, clip = humanoid, motion.load_deepmimic(shared_data("humanoid3d_walk.txt"), humanoid)
    else:
        character = {"humanoid": humanoid, "quadruped": quadruped}[name]
        clip = motion.load_clip(CLIPS[name], character)
    poses = kernel_playback(clip, character, device)
    linear, angular, keep = _finite_difference_velocities(clip, poses)
    # Two second-order differences of the same samples agree to O(dt²), a few % at 30-60 fps, except
    # next to DeepMimic's pose jumps (frames 18 -> 19 and the wrap 37 -> 0, data README).
    smooth = np.setdiff1d(np.arange(len(linear)), [0, 18, 19, 37] if name == "deepmimic" else [])
    error = np.abs(poses["link_linear_velocity"][keep] - linear)[smooth]
    assert error.max() < 0.05 * np.abs(linear).max()
    error = np.abs(poses["link_angular_velocity"][keep] - angular)[smooth]
    assert error.max() < 0.05 * np.abs(angular).max()


# --- validation ---------------------------------------------------------------------------------------


def test_humanoid_clip_is_a_valid_straight_walk(humanoid):
    clip = motion.load_clip(CLIPS["humanoid"], humanoid, motion.ClipOptions(warnings_fatal=True))  # raises if any check fails
    report = clip.report
    assert not report.failures(), [c.message for c in report.failures()]
    assert 1.2 <= report.mean_root_speed_m_s <= 1.4
    assert 1.0 <= clip.duration <= 1.1 and 105 <= 2 * 60 / clip.duration <= 115  # one stride = two steps
    assert abs(clip.loop_offset[1]) < 0.01 * abs(clip.loop_offset[0])  # straight
    assert report.touchdown_order in (["right_foot", "left_foot"], ["left_foot", "right_foot"])
    assert all(0.35 <= f <= 0.7 for f in report.stance_fraction.values())
    assert clip.fps in (30.0, 60.0)


def test_quadruped_clip_is_a_lateral_sequence_walk(quadruped, device):
    clip = motion.load_clip(CLIPS["quadruped"], quadruped)
    report = clip.report
    assert not report.failures(), [c.message for c in report.failures()]
    assert 0.9 <= report.mean_root_speed_m_s <= 1.1
    sequence = [name.replace("_paw", "") for name in report.touchdown_order]
    start = sequence.index("hind_left")
    assert sequence[start:] + sequence[:start] == ["hind_left", "front_left", "hind_right", "front_right"]
    heights, _, _ = motion.foot_contact_points(quadruped, kernel_playback(clip, quadruped, device))
    duty = (heights < 0.001).mean(axis=0)  # paws touch the ground
    assert np.all((duty >= 0.6) & (duty <= 0.7)), duty


def _report(clip, character):
    return {c.name: c for c in motion.validate(clip, character).checks}


def test_validation_catches_broken_clips(humanoid, tmp_path):
    good = motion.load_clip(CLIPS["humanoid"], humanoid)
    names = [n for joint in humanoid.joints for n in joint.dof_names]
    knee = names.index("right_knee_y")

    def copy():
        return motion.load_clip(CLIPS["humanoid"], humanoid, motion.ClipOptions(strict=False))

    over = copy()
    over.joint_angles[10, knee] = humanoid.dof_array("upper")[knee] + 0.2
    report = motion.validate(over, humanoid)
    assert not _report(over, humanoid)["limits"].ok
    assert report.worst_limit_violation_rad == pytest.approx(0.2) and report.worst_limit_dof == "right_knee_y"

    seam = copy()
    seam.joint_angles[:, names.index("neck_z")] += np.linspace(0.0, 0.4, seam.num_frames)
    check = _report(seam, humanoid)["loops"]
    assert not check.ok and "neck_z" in check.message

    still = copy()
    still.root_pos[:, :2] = good.root_pos[0, :2]
    still.loop_offset[:] = 0.0
    assert not _report(still, humanoid)["root_advances"].ok

    lifted = copy()
    lifted.root_pos[:, 2] += 0.05
    checks = _report(lifted, humanoid)
    assert not checks["stance:right_foot"].ok and not checks["stance:left_foot"].ok

    hopping = copy()  # both legs in phase: the feet land together
    for side in ("hip", "knee", "ankle"):
        for axis in "xyz":
            hopping.joint_angles[:, names.index(f"left_{side}_{axis}")] = good.joint_angles[:, names.index(f"right_{side}_{axis}")] * (1 if axis == "y" else -1)
    assert not _report(hopping, humanoid)["alternation"].ok

    # Errors make a clip unusable; warnings stop it only when asked (train.py clip --strict).
    severity = {name: check.severity for name, check in _report(good, humanoid).items()}
    assert severity.pop("limits") == severity.pop("root_advances") == "error" and set(severity.values()) == {"warning"}
    path = tmp_path / "seam.json"
    motion.save_clip(seam, str(path))
    assert motion.load_clip(str(path), humanoid).report.ok  # our own format: read as it is, the seam only warns
    with pytest.raises(motion.ClipError, match=f"{path}: validation failed: does not loop: 'neck_z'"):
        motion.load_clip(str(path), humanoid, motion.ClipOptions(warnings_fatal=True))
    motion.save_clip(over, str(path))
    with pytest.raises(motion.ClipError, match=f"{path}: validation failed: angles outside the joint limits .* at 'right_knee_y', frame 10"):
        motion.load_clip(str(path), humanoid)


def test_summary_reports_what_the_cli_prints(humanoid):
    clip = motion.load_clip(CLIPS["humanoid"], humanoid)
    summary = motion.summary(clip, humanoid)
    assert summary["frames"] == clip.num_frames and summary["fps"] == clip.fps
    assert summary["duration_s"] == pytest.approx(clip.num_frames / clip.fps)
    assert summary["mean_root_speed_m_s"] == pytest.approx(np.linalg.norm(clip.loop_offset[:2]) / clip.duration)
    assert set(summary["stance_fraction"]) == {"right_foot", "left_foot"}
    assert summary["worst_limit_violation_rad"] == 0.0 and summary["valid"]
    json.dumps(summary)  # printable as the CLI's --json line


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

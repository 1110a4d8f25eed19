"""Clips: rotations (Euler decomposition), our format (round trip, errors), velocities and resampling,
validation and summary; DeepMimic and BVH import in test_motion_import.py."""

import itertools
import json
import os

import numpy as np
import pytest

from conftest import shared_data
import oracle as reference  # MuJoCo's scalar quaternion helpers
from warp_regail import load_character
from warp_regail.assets import motion, rotations
from warp_regail.sim.kinematics import evaluate


def kernel_playback(clip, character, device):
    """The clip's frames through the device's FK and velocity kernels (motion.playback runs numpy)."""
    return evaluate(character, clip.q(), clip.qd(), device=device)

CLIPS = {name: motion.bundled_clip_path(load_character(name)) for name in ("humanoid", "quadruped")}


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

"""Author our two reference walk cycles (no public clip goes into the repository):

    python characters/author_clips.py        # writes characters/humanoid_walk.json, quadruped_walk.json

Humanoid: a straight walk built from published sagittal gait curves, each fitted by a few Fourier
harmonics through key points read from the normative data (angles in degrees at % of the gait cycle,
0 % = right heel strike):
  - thigh (hip flexion from vertical), knee flexion, ankle dorsiflexion: J. Perry & J. M. Burnfield,
    "Gait Analysis: Normal and Pathological Function", 2nd ed., SLACK 2010, chapters on the hip, knee and ankle (hip 20 deg at initial
    contact, ~20 deg apparent extension at the end of terminal stance, 25 deg in mid swing; knee 5, 15-20
    in loading response, ~5 in mid stance, 40 at toe-off, 60 in initial swing; ankle 0, -5 to -7 in loading
    response, +10 in terminal stance, -15 to -20 at toe-off, neutral in swing), which agree with the
    ensemble averages of D. A. Winter, "The Biomechanics and Motor Control of Human Gait", 2nd ed., 1991;
  - pelvis: rotation +-5 deg (forward on the side of the swinging leg), obliquity +-4 deg (the swing side
    drops in loading response), tilt +-2 deg twice a cycle (Perry & Burnfield, pelvis and trunk);
  - arms: shoulder swing of ~25-30 deg, mostly behind the vertical, and 10-30 deg of elbow flexion, in
    phase with the opposite leg (M. P. Murray, S. B. Sepic, E. J. Barnard, "Patterns of sagittal rotation
    of the upper limbs in walking", Phys. Ther. 47:272-284, 1967).
Cadence 112.5 steps/min (one stride in 1.067 s; Perry & Burnfield: ~113 steps/min for adult men).
The hips turn opposite to the pelvis rotation so the feet keep pointing forward, and the trunk and neck
counter-rotate so the head faces forward.

Quadruped: a lateral-sequence 4-beat walk (touchdowns LH, LF, RH, RF a quarter cycle apart; duty factor
0.65; 1 m/s), the walk dogs use (M. Hildebrand, "Symmetrical gaits of dogs in relation to body build",
J. Morphol. 124:353-359, 1968; duty factors 0.6-0.7 at walk). One stride takes 0.55 s, so that the stance
stroke (0.36 m) stays within our dog's leg reach and joint limits with the root 5 cm below standing
height (a slower stride needs a longer stroke than the forelimbs reach). Paws roll without slipping
during stance and follow minimum-jerk arcs in swing; hip/shoulder and stifle/elbow angles come from
two-link inverse kinematics in the sagittal plane, the paw pitch is prescribed.

Planting (both): the root advance cancels the stance foot's motion. For the humanoid, frame by frame,
the foot whose lowest point is lower is the stance foot; the root moves by minus the displacement of
that foot's lowest material point, and its height puts the lowest foot point on z = 0. The dog's feet
are planted by construction (its root moves at constant speed and height).
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

from warp_regail import load_character
from warp_regail.assets.kinematics import evaluate, rest_pose
from warp_regail.assets.motion import Clip, ClipOptions, foot_contact_points, joint_layout, load_clip, save_clip, summary
from warp_regail.assets.rotations import matrix_from_euler, matrix_to_quat, quat_to_matrix

HERE = os.path.dirname(os.path.abspath(__file__))

# (percent of the gait cycle, degrees); 0 % = this leg's heel strike. The published key points (docstring;
# in the comments) moved by at most 6 deg, about one standard deviation of the normative data, so that on
# OUR body both feet touch together in double support (0.9 cm rms), the foot rests nearly flat in mid
# stance, the swinging foot clears the ground (>= 1 cm) and the root's forward speed varies little
# (1.19-1.52 m/s): a bounded random search over the offsets, then a 0.5 deg coordinate search.
THIGH_FLEXION = [(0, 18.5), (10, 14), (30, 0), (50, -23), (62, -9.5), (75, 18.5), (87, 31), (100, 18.5)]
# published:      20          20       6        -17        -8           14          25
KNEE_FLEXION = [(0, 1.5), (15, 16.5), (40, 7.5), (50, 7.5), (62, 42.5), (73, 65), (87, 25), (97, 2), (100, 1.5)]
# published:     5          18          4          9          40          60        25        3
ANKLE_DORSIFLEXION = [(0, 0), (7, 0), (30, 9.5), (48, 13.5), (62, -12), (72, -12), (80, 6), (100, 0)]
# published:          0       -6      5          10          -18        -6         0
HARMONICS = 4
STRIDE_S = 1.0667  # 2 steps: 112.5 steps/min
HUMANOID_FPS = 60.0


def fourier(points, harmonics=HARMONICS, smoothing=1e-3):
    """Periodic least-squares fit of a0 + Σ a_n cos(2πn φ) + b_n sin(2πn φ) through (percent, value)
    points, with a small penalty on high harmonics so few points give a smooth curve."""
    phase = np.array([p for p, _ in points]) / 100.0
    value = np.array([v for _, v in points], dtype=float)

    def basis(phi):
        phi = np.asarray(phi, dtype=float)[..., None]
        n = np.arange(1, harmonics + 1)
        return np.concatenate([np.ones_like(phi), np.cos(2 * np.pi * n * phi), np.sin(2 * np.pi * n * phi)], -1)

    penalty = smoothing * np.diag(np.concatenate([[0.0], np.arange(1, harmonics + 1) ** 4, np.arange(1, harmonics + 1) ** 4]))
    a = basis(phase)
    coefficients = np.linalg.solve(a.T @ a + penalty, a.T @ value)
    return lambda phi: basis(np.mod(phi, 1.0)) @ coefficients


def set_angle(angles, character, hinge, values_rad):
    names = [n for joint in character.joints for n in joint.dof_names]
    angles[:, names.index(hinge)] = values_rad


def root_rotation(yaw, pitch, roll):
    """Root orientation from yaw (about z), then pitch (about y), then roll (about x), radians."""
    axes = np.eye(3)[[2, 1, 0]]
    return matrix_from_euler(np.stack([yaw, pitch, roll], -1), axes)


def plant(character, root_matrix, angles):
    """Root positions (T, 3) and the loop offset that keep the lower foot's lowest material point still
    and put it on z = 0 (characters/author_clips.py docstring)."""
    count = len(angles)
    q = np.concatenate([np.zeros((count, 3)), matrix_to_quat(root_matrix), angles], axis=1)
    poses = evaluate(character, q)
    heights, points, _ = foot_contact_points(character, poses)
    stance = np.argmin(heights, axis=1)
    steps = np.zeros((count, 3))
    for k in range(count):
        nxt = (k + 1) % count
        link = character.feet[stance[k]]
        rotation = quat_to_matrix(poses["link_quat"][k, link])
        local = rotation.T @ (points[k, stance[k]] - poses["link_pos"][k, link])
        moved = poses["link_pos"][nxt, link] + quat_to_matrix(poses["link_quat"][nxt, link]) @ local
        steps[k, :2] = -(moved - points[k, stance[k]])[:2]
    root = np.zeros((count, 3))
    root[1:, :2] = np.cumsum(steps[:-1, :2], axis=0)
    root[:, 2] = -heights.min(axis=1)
    offset = np.array([steps[:, 0].sum(), steps[:, 1].sum(), 0.0])
    return root, offset


def humanoid_walk(character) -> Clip:
    count = int(round(STRIDE_S * HUMANOID_FPS))
    phase = np.arange(count) / count
    thigh, knee, ankle = fourier(THIGH_FLEXION), fourier(KNEE_FLEXION), fourier(ANKLE_DORSIFLEXION)
    rad = np.radians
    yaw = rad(5.0) * np.cos(2 * np.pi * phase)  # right side forward at right heel strike
    roll = -rad(4.0) * np.cos(2 * np.pi * (phase - 0.15))  # left side lowest in right loading response
    pitch = rad(2.0) * np.cos(4 * np.pi * (phase - 0.45))  # anterior tilt peaks in terminal stance
    angles = np.zeros((count, character.num_dofs))
    for side, shift, sign in (("right", 0.0, -1.0), ("left", 0.5, 1.0)):
        phi = phase + shift
        # Thigh angle from vertical = pelvis pitch + hip angle; hip flexion is a negative y rotation.
        set_angle(angles, character, f"{side}_hip_y", -rad(thigh(phi)) - pitch)
        set_angle(angles, character, f"{side}_hip_x", -roll)  # thighs stay vertical in the frontal plane
        set_angle(angles, character, f"{side}_hip_z", -yaw)  # feet keep pointing forward
        set_angle(angles, character, f"{side}_knee_y", rad(knee(phi)))
        set_angle(angles, character, f"{side}_ankle_y", -rad(ankle(phi)))  # plantarflexion is +y
        # Arms swing with the opposite leg: this arm is forward when this leg is back (50 %).
        swing = np.cos(2 * np.pi * (phi - 0.5))
        set_angle(angles, character, f"{side}_shoulder_y", -rad(-6.0 + 14.0 * swing))
        set_angle(angles, character, f"{side}_shoulder_x", sign * rad(4.0))  # abducted a little: hands clear the hips
        set_angle(angles, character, f"{side}_elbow_y", -rad(20.0 + 10.0 * swing))
    # The thorax counter-rotates against the pelvis; the neck keeps the head level and facing forward.
    set_angle(angles, character, "abdomen_z", -1.6 * yaw)
    set_angle(angles, character, "abdomen_y", -pitch + rad(2.0))
    set_angle(angles, character, "abdomen_x", -roll)
    set_angle(angles, character, "neck_z", 0.6 * yaw)
    set_angle(angles, character, "neck_y", -rad(2.0))
    rotation = root_rotation(yaw, pitch, roll)
    root, offset = plant(character, rotation, angles)
    return Clip(character.name, joint_layout(character), HUMANOID_FPS, True, root, matrix_to_quat(rotation), angles,
                offset, source="characters/author_clips.py: Perry & Burnfield 2010 / Winter 1991 gait curves")


# --- quadruped ---------------------------------------------------------------------------------------

DOG_SPEED_M_S = 1.0
DOG_STRIDE_S = 0.55
DOG_DUTY = 0.65
DOG_FPS = 60.0
DOG_CROUCH_M = 0.05  # the walking root is this much below standing, so legs reach the stroke's ends
DOG_LIFT_M = 0.06  # swing height of the paw centre
# Paw pitch about +y, degrees: at touchdown, at lift-off, and the extra fold at mid swing (the carpus
# flexes, the tarsus flexes the other way).
DOG_PAW_PITCH_DEG = {"front": (-5.0, 25.0, 70.0), "hind": (-15.0, -5.0, -40.0)}
# (leg, touchdown phase): the lateral sequence LH, LF, RH, RF.
DOG_LEGS = [("hind_left", 0.0), ("front_left", 0.25), ("hind_right", 0.5), ("front_right", 0.75)]


def min_jerk(s):
    return s ** 3 * (10 - 15 * s + 6 * s * s)


def rotate_y(v, angle):
    """Rotate (…, 2) x-z vectors about +y by `angle` (our hinge convention: +angle takes x towards -z)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([v[..., 0] * c + v[..., 1] * s, -v[..., 0] * s + v[..., 1] * c], -1)


def two_link_ik(target, upper, lower):
    """Angles (θ1, θ2) about +y with rotate(upper, θ1) + rotate(lower, θ1 + θ2) = target (x-z, m); the
    knee keeps the bend direction of the rest pose (the root of θ2 nearest 0)."""
    k = np.linalg.norm(upper) * np.linalg.norm(lower)
    delta = math.atan2(upper[0] * lower[1] - upper[1] * lower[0], upper @ lower)
    cosine = (np.sum(target ** 2, -1) - upper @ upper - lower @ lower) / (2 * k)
    if np.abs(cosine).max() > 1:
        raise ValueError(f"paw target out of reach (needs cos {np.abs(cosine).max():.3f})")
    roots = np.stack([delta + np.arccos(cosine), delta - np.arccos(cosine)])
    roots = (roots + np.pi) % (2 * np.pi) - np.pi
    theta2 = roots[np.argmin(np.abs(roots), axis=0), np.arange(roots.shape[1])]
    reach = upper + rotate_y(lower[None], theta2)
    theta1 = np.arctan2(reach[:, 1], reach[:, 0]) - np.arctan2(target[:, 1], target[:, 0])
    return (theta1 + np.pi) % (2 * np.pi) - np.pi, theta2


def quadruped_walk(character) -> Clip:
    count = int(round(DOG_STRIDE_S * DOG_FPS))
    time = np.arange(count) / DOG_FPS
    phase = time / DOG_STRIDE_S
    stride = DOG_SPEED_M_S * DOG_STRIDE_S
    root_height = character.links[0].pos[2] - DOG_CROUCH_M
    angles = np.zeros((count, character.num_dofs))
    names = [n for joint in character.joints for n in joint.dof_names]
    centres = rest_pose(character)[1][:, [0, 2]]
    for leg, touchdown in DOG_LEGS:
        links = [character.link_index(f"{leg}_{part}") for part in ("upper", "lower", "paw")]
        joints = [character.joints[character.links[link].joint] for link in links]
        # Joint centres relative to the root at rest (body level, spine straight), in the x-z plane.
        base, upper, lower = centres[links[0]], centres[links[1]] - centres[links[0]], centres[links[2]] - centres[links[1]]
        sphere = next(s for s in character.shapes if s.link == links[2] and s.kind == "sphere")
        centre_in_paw, radius = sphere.pos[[0, 2]], sphere.size[0]
        # Paw pitch (world): rolls forward through stance, folds in swing.
        pitch_touchdown, pitch_liftoff, fold = np.radians(DOG_PAW_PITCH_DEG[leg.split("_")[0]])
        rolled = radius * (pitch_liftoff - pitch_touchdown)
        # Touchdown ahead of the joint, lift-off behind it: the carpus/tarsus passes under the joint.
        stroke = DOG_SPEED_M_S * DOG_DUTY * DOG_STRIDE_S
        mid_centre_x = base[0] + centre_in_paw[0]
        local = (phase - touchdown) % 1.0  # this leg's phase, 0 = touchdown
        in_stance = local < DOG_DUTY
        cycle_start = time - local * DOG_STRIDE_S  # root x at this touchdown = speed * cycle_start
        x_touchdown = DOG_SPEED_M_S * cycle_start + mid_centre_x + 0.5 * (stroke - rolled)
        u = np.clip(local / DOG_DUTY, 0, 1)
        s = np.clip((local - DOG_DUTY) / (1 - DOG_DUTY), 0, 1)
        pitch = np.where(in_stance, pitch_touchdown + (pitch_liftoff - pitch_touchdown) * min_jerk(u),
                         pitch_liftoff + (pitch_touchdown - pitch_liftoff) * min_jerk(s) + fold * 16 * s * s * (1 - s) ** 2)
        x_liftoff = x_touchdown + rolled
        centre_x = np.where(in_stance, x_touchdown + radius * (pitch - pitch_touchdown),
                            x_liftoff + (x_touchdown + stride - x_liftoff) * min_jerk(s))
        centre_z = radius + np.where(in_stance, 0.0, DOG_LIFT_M * 16 * s * s * (1 - s) ** 2)
        centre = np.stack([centre_x - DOG_SPEED_M_S * time, centre_z - root_height], -1)  # relative to the root
        distal = centre - rotate_y(centre_in_paw[None], pitch)  # the carpus / tarsus
        theta1, theta2 = two_link_ik(distal - base, upper, lower)
        for joint, value in zip(joints, (theta1, theta2, pitch - theta1 - theta2)):
            angles[:, names.index(f"{joint.name}_y")] = value
    # Head nods twice a stride, a little, as dogs' heads do at walk.
    angles[:, names.index("head_y")] = np.radians(3.0) * np.sin(4 * np.pi * phase)
    root = np.zeros((count, 3))
    root[:, 0], root[:, 2] = DOG_SPEED_M_S * time, root_height
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (count, 1))
    return Clip(character.name, joint_layout(character), DOG_FPS, True, root, quat, angles,
                np.array([stride, 0.0, 0.0]), source="characters/author_clips.py: lateral-sequence walk, two-link IK")


def main(argv):
    for name, author in (("humanoid", humanoid_walk), ("quadruped", quadruped_walk)):
        character = load_character(name)
        path = os.path.join(HERE, f"{name}_walk.json")
        save_clip(author(character), path)
        check = "--no-check" not in argv  # our walks pass every check, warnings included
        clip = load_clip(path, character, ClipOptions(strict=check, warnings_fatal=check))
        report = summary(clip, character)
        print(path, {k: report[k] for k in ("frames", "fps", "duration_s", "mean_root_speed_m_s", "stance_fraction",
                                            "touchdown_order", "worst_limit_violation_rad", "valid")})
        for check in report["checks"].values():
            print("   ", "ok  " if check["ok"] else "FAIL", check["message"])


if __name__ == "__main__":
    main(sys.argv[1:])

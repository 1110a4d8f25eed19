"""Clip validation: limits, loop seam, root advance, stance and alternation of the feet. Errors make a
clip unusable (angles outside the limits, no root advance for a locomotion clip); warnings say what may
train worse (a loop seam, weak stance, feet out of step) and stop a clip only when asked (`--strict`).
Seams of imported clips (a loop's wrap, a mirrored half) are blended over a few frames (`blend_seams`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..character import Character
from ..kinematics import evaluate
from ..rotations import quat_from_axis_angle, quat_to_matrix, quat_multiply, quat_conjugate, quat_log
from ..kinematics import rest_pose

if TYPE_CHECKING:  # clip.py imports this module
    from .clip import Clip


# Validation thresholds (characters/README.md, "Clip format").
LIMIT_TOLERANCE_RAD = 1e-6
STANCE_HEIGHT_M = 0.02  # a foot's lowest point this close to z = 0 may be in stance
STANCE_SPEED_M_S = 0.1  # ... and its material point there moves slower than this
# Both grow with the clip: jogs and runs plant feet less cleanly, and finite differences at a low frame
# rate blur a foot's speed; the thresholds scale by root speed / STANCE_REFERENCE_SPEED_M_S and, for the
# speed, by STANCE_REFERENCE_FPS / fps, each factor at least 1 (walks at 30 fps or more keep 2 cm and 0.1 m/s).
STANCE_REFERENCE_SPEED_M_S = 1.5
STANCE_REFERENCE_FPS = 30.0
MIN_STANCE_FRACTION = 0.1  # each foot needs one contiguous stance phase this long (fraction of the clip)
MIN_ROOT_SPEED_M_S = 0.1
LOOP_STEP_FACTOR = 1.5  # the wrap step may be this many times the 95th-percentile ordinary step ...
LOOP_ANGLE_SLACK_RAD = math.radians(0.5)  # ... plus this (joints that barely move)
LOOP_POSITION_SLACK_M = 0.005
MIN_BEAT_SPACING = 0.1  # a 4-beat walk puts touchdowns at least this far apart (fraction of the cycle)
SEAM_STEP_FACTOR = 3.0  # inside a clip a seam jumps this many times an angle's 95th-percentile step (fast moves
# such as a heel strike stay below it) and at least SEAM_MIN_RAD (a joint that starts moving after resting
# is no seam); at a loop's wrap the loop check's LOOP_STEP_FACTOR applies
SEAM_MIN_RAD = math.radians(5.0)
SEAM_BLEND_FRAMES = 3  # a seam's excess jump is spread over this many steps on each side of it
SEAM_BLEND_MAX_RAD = math.radians(45.0)  # larger seams are not blended: the clip is not a loop
ERRORS = ("limits", "root_advances")  # checks that make a clip unusable; every other check warns


# ---------------------------------------------------------------------------------------------
# Validation


@dataclass
class Check:
    name: str
    ok: bool
    message: str

    def __post_init__(self):
        self.ok = bool(self.ok)  # numpy booleans do not print as JSON

    @property
    def severity(self) -> str:
        return "error" if self.name in ERRORS else "warning"


@dataclass
class ValidationReport:
    checks: list
    worst_limit_violation_rad: float
    worst_limit_dof: str
    mean_root_speed_m_s: float  # horizontal root advance over the clip's duration
    stance_fraction: dict  # foot link name -> fraction of frames in stance
    touchdown_order: list  # foot link names in order of their stance phases' starts

    @property
    def ok(self) -> bool:
        """Usable: no failed error check (warnings allowed)."""
        return not self.errors()

    def failures(self) -> list:
        return [check for check in self.checks if not check.ok]

    def errors(self) -> list:
        return [check for check in self.failures() if check.severity == "error"]

    def warnings(self) -> list:
        return [check for check in self.failures() if check.severity == "warning"]


def foot_contact_points(character: Character, poses: dict) -> tuple:
    """Per foot, the lowest point of its shapes and that material point's velocity, per frame:
    heights (T, F), points (T, F, 3), velocities (T, F, 3). `poses` from playback/evaluate."""
    count = len(poses["link_pos"])
    heights = np.full((count, len(character.feet)), np.inf)
    points = np.zeros((count, len(character.feet), 3))
    for f, link in enumerate(character.feet):
        origin, rotation = poses["link_pos"][:, link], quat_to_matrix(poses["link_quat"][:, link])
        for shape in character.shapes:
            if shape.link != link:
                continue
            centre = origin + rotation @ shape.pos
            frame = rotation @ quat_to_matrix(shape.quat)
            if shape.kind == "sphere":
                candidates = centre[:, None] - [0.0, 0.0, shape.size[0]]
            elif shape.kind == "capsule":
                ends = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]) * shape.size[1]
                candidates = centre[:, None] + np.einsum("nij,kj->nki", frame, ends) - [0.0, 0.0, shape.size[0]]
            else:
                corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)]) * shape.size
                candidates = centre[:, None] + np.einsum("nij,kj->nki", frame, corners)
            lowest = np.argmin(candidates[..., 2], axis=1)
            point = candidates[np.arange(count), lowest]
            better = point[:, 2] < heights[:, f]
            heights[better, f], points[better, f] = point[better, 2], point[better]
    velocities = np.zeros_like(points)
    if "link_linear_velocity" in poses:
        for f, link in enumerate(character.feet):
            lever = points[:, f] - poses["link_pos"][:, link]
            velocities[:, f] = poses["link_linear_velocity"][:, link] + np.cross(poses["link_angular_velocity"][:, link], lever)
    return heights, points, velocities


def _runs(flags: np.ndarray, cyclic: bool) -> list:
    """(start, length) of the runs of True in `flags`; a cyclic run may wrap past the end."""
    n = len(flags)
    if flags.all():
        return [(0, n)]
    runs, start = [], None
    for i, flag in enumerate(flags):
        if flag and start is None:
            start = i
        if not flag and start is not None:
            runs.append((start, i - start))
            start = None
    if start is not None:
        if cyclic and runs and runs[0][0] == 0:
            runs[0] = (start, n - start + runs[0][1])
        else:
            runs.append((start, n - start))
    return runs


def _foot_labels(character: Character) -> list:
    """'L'/'R' per foot, plus 'F'/'H' (fore/hind) for four feet, from the rest pose in the root frame."""
    orientation, centre = rest_pose(character)
    position = centre[character.feet] @ orientation[0]  # into the root frame
    labels = ["L" if p[1] > 0 else "R" for p in position]
    if len(labels) == 4:
        middle = position[:, 0].mean()
        labels = [side + ("F" if p[0] > middle else "H") for side, p in zip(labels, position)]
    return labels


def stance_thresholds(speed_m_s: float, fps: float) -> tuple:
    """(height m, speed m/s) below which a foot may be in stance, for a clip of this root speed and rate."""
    scale = max(1.0, speed_m_s / STANCE_REFERENCE_SPEED_M_S)
    return STANCE_HEIGHT_M * scale, STANCE_SPEED_M_S * scale * max(1.0, STANCE_REFERENCE_FPS / fps)


def validate(clip: Clip, character: Character, stance_height_m: float | None = None,
             stance_speed_m_s: float | None = None) -> ValidationReport:
    """Check a clip against its character: limits, loop closure, root advance, stance phases per foot
    and their alternation (characters/README.md, "Clip format"). Stance thresholds: the given ones, else
    `stance_thresholds` of the clip."""
    checks = []
    n = clip.num_frames

    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    excess = np.maximum(lower - clip.joint_angles, clip.joint_angles - upper)
    frame, dof = np.unravel_index(np.argmax(excess), excess.shape)
    worst = max(0.0, float(excess[frame, dof]))
    dof_names = [name for joint in character.joints for name in joint.dof_names]
    worst_dof = dof_names[dof] if worst > 0 else ""
    where = f"worst {math.degrees(worst):.3f} deg past the limit at '{worst_dof}', frame {frame}"
    ok = worst <= LIMIT_TOLERANCE_RAD
    checks.append(Check("limits", ok, "angles within limits" if worst == 0 else
                        f"angles within limits to rounding ({where})" if ok else f"angles outside the joint limits ({where})"))

    if clip.loop:
        checks.append(_loop_check(clip, dof_names))

    advance = clip.loop_offset if clip.loop else clip.root_pos[-1] - clip.root_pos[0]
    speed = float(np.linalg.norm(advance[:2]) / clip.duration)
    checks.append(Check("root_advances", speed >= MIN_ROOT_SPEED_M_S,
                        f"root advances at {speed:.3f} m/s (needs >= {MIN_ROOT_SPEED_M_S})"))

    height_limit, speed_limit = stance_thresholds(speed, clip.fps)
    height_limit = stance_height_m if stance_height_m is not None else height_limit
    speed_limit = stance_speed_m_s if stance_speed_m_s is not None else speed_limit
    poses = evaluate(character, clip.q(), clip.qd())
    heights, _, velocities = foot_contact_points(character, poses)
    speeds = np.linalg.norm(velocities, axis=2)
    names = [character.links[link].name for link in character.feet]
    fractions, phases = {}, []
    for f, name in enumerate(names):
        stance = (np.abs(heights[:, f]) <= height_limit) & (speeds[:, f] <= speed_limit)
        fractions[name] = float(stance.mean())
        runs = _runs(stance, clip.loop)
        long_runs = [run for run in runs if run[1] >= max(2, MIN_STANCE_FRACTION * n)]
        phases += [(start, f) for start, _ in long_runs]
        lowest = float(heights[:, f].min())
        checks.append(Check(f"stance:{name}", bool(long_runs) and lowest >= -height_limit,
                            f"foot '{name}': longest stance phase {max([r[1] for r in runs] + [0])} of {n} frames "
                            f"(needs >= {max(2, MIN_STANCE_FRACTION * n):.0f}) within {height_limit:.3g} m of the "
                            f"ground and below {speed_limit:.3g} m/s (lowest point {lowest:+.3f} m)"))
    phases.sort()
    order = [names[f] for _, f in phases]
    if len(names) in (2, 4):
        checks.append(_alternation_check(phases, _foot_labels(character), n, clip.loop))
    return ValidationReport(checks, worst, worst_dof, speed, fractions, order)


def _loop_check(clip: Clip, dof_names: list) -> Check:
    """The wrap step (last frame -> first frame of the next cycle) against the ordinary steps."""
    q = clip.q()
    after = np.roll(q, -1, axis=0)
    after[-1, :3] += clip.loop_offset
    angle_steps = np.abs(after[:, 7:] - q[:, 7:])
    rotation_steps = np.linalg.norm(quat_log(quat_multiply(quat_conjugate(q[:, 3:7]), after[:, 3:7])), axis=1)
    position_steps = np.linalg.norm((after[:, :3] - q[:, :3]) - clip.loop_offset / clip.num_frames, axis=1)
    problems = []

    def compare(steps, slack):
        allowed = LOOP_STEP_FACTOR * np.percentile(steps[:-1], 95, axis=0) + slack
        return steps[-1] - allowed, allowed

    over, allowed = compare(angle_steps, LOOP_ANGLE_SLACK_RAD)
    for k in np.flatnonzero(over > 0):
        problems.append(f"'{dof_names[k]}' jumps {math.degrees(angle_steps[-1, k]):.1f} deg "
                        f"(allowed {math.degrees(allowed[k]):.1f})")
    over, allowed = compare(rotation_steps, LOOP_ANGLE_SLACK_RAD)
    if over > 0:
        problems.append(f"root orientation jumps {math.degrees(rotation_steps[-1]):.1f} deg "
                        f"(allowed {math.degrees(allowed):.1f})")
    over, allowed = compare(position_steps, LOOP_POSITION_SLACK_M)
    if over > 0:
        problems.append(f"root position jumps {position_steps[-1] * 1000:.0f} mm off its mean step "
                        f"(allowed {allowed * 1000:.0f})")
    message = "loops (last -> first step like an ordinary step)"
    return Check("loops", not problems, message if not problems else "does not loop: " + ", ".join(problems))


def _rotation_vector_quat(vector: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(vector))
    return quat_from_axis_angle(vector, angle) if angle > 1e-12 else np.array([1.0, 0.0, 0.0, 0.0])


def _steps(clip: Clip) -> tuple:
    """Per step k (frame k -> k + 1; a loop's last step wraps onto frame 0 of the next cycle): the angle
    steps (K, D), root position steps (K, 3) and world-frame root turns (K, 3)."""
    q = clip.q()
    after = np.roll(q, -1, axis=0)
    after[-1, :3] += clip.loop_offset
    count = len(q) if clip.loop else len(q) - 1
    turns = quat_log(quat_multiply(after[:, 3:7], quat_conjugate(q[:, 3:7])))
    return (after[:, 7:] - q[:, 7:])[:count], (after[:, :3] - q[:, :3])[:count], turns[:count]


def _seam_angles(clip: Clip, angle_steps: np.ndarray) -> np.ndarray:
    """(K, D) which angles jump at which step: more than SEAM_STEP_FACTOR × the 95th percentile of that
    angle's other steps + LOOP_ANGLE_SLACK_RAD and more than SEAM_MIN_RAD; at a loop's wrap what the loop
    check flags (LOOP_STEP_FACTOR, no minimum)."""
    size = np.abs(angle_steps)
    count = len(size)
    ranks = np.argsort(np.argsort(size, axis=0), axis=0)  # each step's rank among its angle's steps
    ordered = np.sort(size, axis=0)
    position = 0.95 * (count - 2)  # numpy's linear percentile over the count - 1 other steps
    low = int(np.floor(position))
    pick = lambda k: np.where(ranks <= k, ordered[min(k + 1, count - 1)], ordered[k])  # k-th of the others
    others = pick(low) + (position - low) * (pick(min(low + 1, count - 2)) - pick(low))
    factor = np.full((count, 1), SEAM_STEP_FACTOR)
    minimum = np.full((count, 1), SEAM_MIN_RAD)
    if clip.loop:
        factor[-1], minimum[-1] = LOOP_STEP_FACTOR, 0.0
    return (size > factor * others + LOOP_ANGLE_SLACK_RAD) & (size > minimum)


def blend_seams(clip: Clip, character: Character, frames: int = SEAM_BLEND_FRAMES) -> list:
    """Spread each seam of `clip` (in place) over `frames` steps on each side of it. A seam is a step
    where some angle jumps (`_seam_angles`), as where a clip was cut or mirrored. For those angles, the
    root position and the root orientation, the step's excess over the mean of its neighbouring steps is
    shared out with raised-cosine weights, half before the seam, half after it. Returns one description
    per blended seam; a seam jumping more than SEAM_BLEND_MAX_RAD is left as it is (not a seam but a cut
    between different motions)."""
    count = clip.num_frames
    if count < 2 * frames + 2:
        return []
    dof_names = [name for joint in character.joints for name in joint.dof_names]
    weights = 0.5 * (1.0 + np.cos(np.pi * np.arange(frames) / frames))  # 1 at the seam, towards 0 away from it
    blended = []
    for step in np.flatnonzero(_seam_angles(clip, _steps(clip)[0]).any(axis=1)):
        angle_steps, position_steps, turns = _steps(clip)  # as earlier blends left them
        flagged = _seam_angles(clip, angle_steps)[step]
        if not flagged.any():
            continue
        neighbours = [i for i in (step - 1, step + 1) if clip.loop or 0 <= i < len(angle_steps)]

        def excess(values):
            return values[step] - np.mean([values[i % len(values)] for i in neighbours], axis=0)

        angle_excess = np.where(flagged, excess(angle_steps), 0.0)
        position_excess, turn_excess = excess(position_steps), excess(turns)
        if max(np.abs(angle_excess).max(), np.linalg.norm(turn_excess)) > SEAM_BLEND_MAX_RAD:
            continue
        for sign, indices in ((0.5, step - np.arange(frames)), (-0.5, step + 1 + np.arange(frames))):
            for weight, i in zip(weights, indices):
                if not clip.loop and not 0 <= i < count:
                    continue
                i %= count
                clip.joint_angles[i] += sign * weight * angle_excess
                clip.root_pos[i] += sign * weight * position_excess
                clip.root_quat[i] = quat_multiply(_rotation_vector_quat(sign * weight * turn_excess), clip.root_quat[i])
        moved = [f"'{dof_names[k]}' {math.degrees(abs(angle_excess[k])):.1f} deg" for k in np.argsort(-np.abs(angle_excess))
                 if flagged[k]][:3]
        blended.append(f"frames {step} -> {(step + 1) % count}: {', '.join(moved)}{', …' if flagged.sum() > 3 else ''}, root "
                       f"{math.degrees(np.linalg.norm(turn_excess)):.1f} deg, {1000 * np.linalg.norm(position_excess):.0f} mm")
    return blended


def _alternation_check(phases: list, labels: list, frames: int, cyclic: bool) -> Check:
    """Two feet: stance phases alternate left/right. Four feet: a 4-beat walk, one stance phase per
    foot, hind and fore touchdowns interleaved, each pair alternating sides. Either way successive
    touchdowns lie at least MIN_BEAT_SPACING of the clip apart (not together, as in a hop or a trot)."""
    sequence = [labels[f] for _, f in phases]
    text = " ".join(sequence) or "none"
    pairs = list(zip(sequence, sequence[1:] + (sequence[:1] if cyclic else [])))
    starts = [start for start, _ in phases]
    gaps = np.diff(starts + ([starts[0] + frames] if cyclic and starts else []))
    spread = len(gaps) > 0 and gaps.min() >= MIN_BEAT_SPACING * frames
    spacing = (f"closest touchdowns {int(gaps.min()) if len(gaps) else 0} frames apart "
               f"(needs >= {MIN_BEAT_SPACING * frames:.1f})")
    if len(labels) == 2:
        ok = len(set(sequence)) == 2 and all(a != b for a, b in pairs) and spread
        return Check("alternation", ok, f"stance phases alternate left/right: touchdowns {text}, {spacing}")
    one_each = sorted(f for _, f in phases) == list(range(4))
    interleaved = all(a[1] != b[1] for a, b in pairs)
    sides = [s[0] for s in sequence]
    pairs_alternate = len(sides) == 4 and sides[0] != sides[2] and sides[1] != sides[3]
    kind = ""
    if one_each and interleaved and pairs_alternate:
        kind = " (lateral sequence)" if sequence[0][0] == sequence[1][0] else " (diagonal sequence)"
    ok = one_each and interleaved and pairs_alternate and spread
    return Check("alternation", ok, f"4-beat walk{kind}: touchdowns {text}, {spacing}")


def summary(clip: Clip, character: Character) -> dict:
    """What `train.py clip` prints: frames, fps, duration, mean root speed, stance fraction per foot,
    worst joint-limit violation, the validation verdicts (each check with its severity), the failed
    errors and warnings, and the importer's notes."""
    report = clip.report or validate(clip, character)
    return {
        "character": character.name,
        "frames": clip.num_frames,
        "fps": clip.fps,
        "duration_s": clip.duration,
        "loop": clip.loop,
        "mean_root_speed_m_s": report.mean_root_speed_m_s,
        "stance_fraction": report.stance_fraction,
        "touchdown_order": report.touchdown_order,
        "worst_limit_violation_rad": report.worst_limit_violation_rad,
        "worst_limit_dof": report.worst_limit_dof,
        "valid": report.ok,
        "errors": [check.message for check in report.errors()],
        "warnings": [check.message for check in report.warnings()],
        "checks": {check.name: {"ok": check.ok, "severity": check.severity, "message": check.message} for check in report.checks},
        "notes": list(clip.notes),
    }

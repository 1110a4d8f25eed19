"""DeepMimic motion files (humanoid3d layout) onto our characters."""

from __future__ import annotations

import json

import numpy as np

from ..character import Character
from ..rotations import quat_to_matrix, matrix_to_quat, axis_angle_matrix
from .clip import Clip, ClipError, _finish, _matrix, joint_layout
from .retarget import Skeleton, _angles_from_world, _clamp, _fit_to_character, _mapping, _rest_alignment, change_of_basis


# ---------------------------------------------------------------------------------------------
# DeepMimic

# DeepMimic's humanoid3d.txt: (joint, parent, offset in its y-up frame (m), values per frame). Wrists
# are fixed there (no values) but kept so the forearm's rest direction is known.
DEEPMIMIC_HUMANOID = [
    ("root", -1, (0.0, 0.0, 0.0), 0),
    ("chest", 0, (0.0, 0.236151, 0.0), 4),
    ("neck", 1, (0.0, 0.223894, 0.0), 4),
    ("right_hip", 0, (0.0, 0.0, 0.084887), 4),
    ("right_knee", 3, (0.0, -0.421546, 0.0), 1),
    ("right_ankle", 4, (0.0, -0.40987, 0.0), 4),
    ("right_shoulder", 1, (-0.02405, 0.2435, 0.18311), 4),
    ("right_elbow", 6, (0.0, -0.274788, 0.0), 1),
    ("left_hip", 0, (0.0, 0.0, -0.084887), 4),
    ("left_knee", 8, (0.0, -0.421546, 0.0), 1),
    ("left_ankle", 9, (0.0, -0.40987, 0.0), 4),
    ("left_shoulder", 1, (-0.02405, 0.2435, -0.18311), 4),
    ("left_elbow", 11, (0.0, -0.274788, 0.0), 1),
    ("right_wrist", 7, (0.0, -0.258947, 0.0), 0),
    ("left_wrist", 12, (0.0, -0.258947, 0.0), 0),
]
DEEPMIMIC_TO_HUMANOID = {"chest": "abdomen", "neck": "neck", **{f"{side}_{j}": f"{side}_{j}" for side in ("right", "left")
                         for j in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist")}}
# DeepMimic (x forward, y up, z right) -> ours (x forward, y left, z up): v = (x, -z, y).
DEEPMIMIC_AXES = change_of_basis("y", "x")


def load_deepmimic(path: str, character: Character, joint_map: dict | None = None, strict: bool = False) -> Clip:
    """A DeepMimic humanoid motion file onto `character` (default map: DEEPMIMIC_TO_HUMANOID).
    Rotations are retargeted joint by joint, angles clamped into our limits (noted), and the root
    trajectory fitted to our leg length with the lowest foot point on the ground. A "wrap" loop's
    last keyframe is the next cycle's first instant: it is dropped and gives the loop offset."""
    try:
        with open(path) as f:
            data = json.load(f)
    except json.JSONDecodeError as error:
        raise ClipError(f"{path}:{error.lineno}: not valid JSON ({error.msg})") from None
    if not isinstance(data, dict) or "Frames" not in data:
        raise ClipError(f"{path}: missing field 'Frames' (a DeepMimic motion is {{'Loop': ..., 'Frames': [...]}})")
    width = 1 + 7 + sum(count for _, _, _, count in DEEPMIMIC_HUMANOID[1:])
    frames = _matrix(data["Frames"], path, "Frames", None, width)
    loop = data.get("Loop", "none")
    if loop not in ("wrap", "none"):
        raise ClipError(f"{path}: field 'Loop' must be 'wrap' or 'none', got {loop!r}")
    durations = frames[:-1, 0]
    if len(frames) < 3 or durations.min() <= 0 or durations.max() - durations.min() > 0.01 * durations.mean():
        raise ClipError(f"{path}: field 'Frames': needs at least 3 keyframes with equal positive durations "
                        f"(column 0), got {durations.min() if len(durations) else 0:.6g}..{durations.max() if len(durations) else 0:.6g}")
    names = [name for name, _, _, _ in DEEPMIMIC_HUMANOID]
    parents = [parent for _, parent, _, _ in DEEPMIMIC_HUMANOID]
    offsets = np.array([DEEPMIMIC_AXES @ np.array(offset) for _, _, offset, _ in DEEPMIMIC_HUMANOID])
    positions = np.zeros_like(offsets)
    for j, parent in enumerate(parents[1:], start=1):
        positions[j] = positions[parent] + offsets[j]
    skeleton = Skeleton(names, parents, positions)

    local = np.broadcast_to(np.eye(3), (len(names), len(frames), 3, 3)).copy()
    root_quat = frames[:, 4:8]
    if np.abs(np.linalg.norm(root_quat, axis=1) - 1).max() > 1e-2:
        raise ClipError(f"{path}: field 'Frames' columns 4-7: root rotation is not a unit quaternion")
    local[0] = quat_to_matrix(root_quat)
    column = 8
    for j, (name, _, _, count) in enumerate(DEEPMIMIC_HUMANOID):
        if count == 4:
            local[j] = quat_to_matrix(frames[:, column: column + 4])
        elif count == 1:  # revolute: about the joint's local z
            local[j] = axis_angle_matrix(np.array([0.0, 0.0, 1.0]), frames[:, column])
        column += count
    world = np.empty_like(local)
    for j, parent in enumerate(parents):
        world[j] = local[j] if parent < 0 else world[parent] @ local[j]
    world = DEEPMIMIC_AXES @ world @ DEEPMIMIC_AXES.T

    mapping = _mapping(character, skeleton, joint_map if joint_map is not None else DEEPMIMIC_TO_HUMANOID, path)
    align = _rest_alignment(character, skeleton, mapping)
    root_rotation, angles = _angles_from_world(character, mapping, align, world)
    root_pos = frames[:, 1:4] @ DEEPMIMIC_AXES.T
    keep = len(frames) - 1 if loop == "wrap" else len(frames)
    loop_offset = np.zeros(3)
    if loop == "wrap":
        loop_offset[:2] = (root_pos[-1] - root_pos[0])[:2]
    clip = Clip(character.name, joint_layout(character), 1.0 / durations.mean(), loop == "wrap", root_pos[:keep],
                matrix_to_quat(root_rotation[:keep]), angles[:keep], loop_offset, source=path)
    _clamp(clip, character)
    _fit_to_character(clip, character, skeleton, mapping)
    return _finish(clip, character, path, strict)

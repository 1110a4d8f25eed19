"""DeepMimic motion files onto our characters, for any DeepMimic skeleton: the humanoid3d layout built
in, or the layout of a DeepMimic character file (`"Skeleton": {"Joints": [...]}`, e.g. dog3d.txt)."""

from __future__ import annotations

import json

import numpy as np

from ..character import Character
from ..rotations import quat_to_matrix, matrix_to_quat, axis_angle_matrix
from .clip import Clip, ClipError, ClipOptions, _finish, _matrix, joint_layout
from .retarget import Skeleton, _angles_from_world, _clamp, _fit_to_character, _mapping, _rest_alignment, change_of_basis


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
# DeepMimic's dog3d.txt onto our quadruped: spine1 bends between pelvis and chest (spine0 sits on the
# root), the three leg segments map one to one; fingers, toes and the tail have no counterpart.
DEEPMIMIC_DOG_TO_QUADRUPED = {
    "spine1": "spine", "neck": "neck", "head": "head",
    **{f"{side}_{dm}": f"front_{side}_{ours}" for side in ("left", "right")
       for dm, ours in (("shoulder", "shoulder"), ("forearm", "elbow"), ("hand", "carpus"))},
    **{f"{side}_{dm}": f"hind_{side}_{ours}" for side in ("left", "right")
       for dm, ours in (("upper_leg", "hip"), ("leg", "stifle"), ("foot", "tarsus"))},
}
DOG3D_JOINTS = ["root", "spine0", "spine1", "neck", "head"] + [
    f"{side}_{j}" for side in ("left", "right") for j in ("shoulder", "forearm", "hand", "finger")] + [
    f"{side}_{j}" for side in ("left", "right") for j in ("upper_leg", "leg", "foot", "toe")] + ["tail0", "tail1"]
VALUES = {"none": 0, "spherical": 4, "revolute": 1, "fixed": 0}
# DeepMimic (x forward, y up, z right) -> ours (x forward, y left, z up): v = (x, -z, y).
DEEPMIMIC_AXES = change_of_basis("y", "x")


def read_deepmimic_skeleton(path: str) -> list:
    """A DeepMimic character file's joints as [(name, parent, offset (m, its y-up frame), values per frame)]."""
    try:
        with open(path) as f:
            data = json.load(f)
    except json.JSONDecodeError as error:
        raise ClipError(f"{path}:{error.lineno}: not valid JSON ({error.msg})") from None
    joints = data.get("Skeleton", {}).get("Joints") if isinstance(data, dict) else None
    if not isinstance(joints, list) or not joints:
        raise ClipError(f"{path}: missing field 'Skeleton.Joints' (a DeepMimic character file)")
    layout = []
    for index, joint in enumerate(joints):
        where = f"{path}: field 'Skeleton.Joints[{index}]'"
        try:
            name, kind, parent = str(joint["Name"]), str(joint["Type"]), int(joint["Parent"])
            offset = tuple(float(joint[key]) for key in ("AttachX", "AttachY", "AttachZ"))
            turned = any(float(joint.get(key, 0.0)) for key in ("AttachThetaX", "AttachThetaY", "AttachThetaZ"))
        except (KeyError, TypeError, ValueError) as error:
            raise ClipError(f"{where}: needs Name, Type, Parent and AttachX/Y/Z ({error})") from None
        if int(joint.get("ID", index)) != index or not -1 <= parent < index or (parent < 0) != (index == 0):
            raise ClipError(f"{where}: joints must be listed by ID, parents first, the root (Parent -1) alone first")
        if kind not in VALUES or (index == 0) != (kind == "none"):
            raise ClipError(f"{where}: Type '{kind}' (the root is 'none'; others spherical, revolute or fixed)")
        if turned:
            raise ClipError(f"{where}: a non-zero AttachTheta (a turned joint frame) is not supported")
        layout.append((name, parent, offset, VALUES[kind]))
    return layout


def default_joint_map(layout: list) -> dict | None:
    """The built-in map for DeepMimic's humanoid3d and dog3d skeletons; None (equal names) otherwise."""
    names = [name for name, *_ in layout]
    if set(names) == {name for name, *_ in DEEPMIMIC_HUMANOID}:
        return DEEPMIMIC_TO_HUMANOID
    if names == DOG3D_JOINTS:
        return DEEPMIMIC_DOG_TO_QUADRUPED
    return None


def load_deepmimic(path: str, character: Character, joint_map: dict | None = None, skeleton: str | None = None,
                   options: ClipOptions | None = None) -> Clip:
    """A DeepMimic motion file onto `character`. `skeleton`: the clip's DeepMimic character file (default:
    the humanoid3d layout); joint_map: DeepMimic joint -> our joint (default: default_joint_map).
    Rotations are retargeted joint by joint, angles clamped into our limits (noted), and the root
    trajectory fitted to our leg length and grounded (options.ground). A "wrap" loop's last keyframe is the
    next cycle's first instant: it is dropped and gives the loop offset."""
    options = options or ClipOptions()
    layout = read_deepmimic_skeleton(skeleton) if skeleton else DEEPMIMIC_HUMANOID
    try:
        with open(path) as f:
            data = json.load(f)
    except json.JSONDecodeError as error:
        raise ClipError(f"{path}:{error.lineno}: not valid JSON ({error.msg})") from None
    if not isinstance(data, dict) or "Frames" not in data:
        raise ClipError(f"{path}: missing field 'Frames' (a DeepMimic motion is {{'Loop': ..., 'Frames': [...]}})")
    width = 1 + 7 + sum(count for _, _, _, count in layout[1:])
    try:
        frames = _matrix(data["Frames"], path, "Frames", None, width)
    except ClipError as error:
        hint = (" of the humanoid3d layout; for another DeepMimic character give its character file (--skeleton)"
                if skeleton is None else f" of {skeleton}")
        raise ClipError(f"{error}{hint}") from None
    loop = data.get("Loop", "none")
    if loop not in ("wrap", "none"):
        raise ClipError(f"{path}: field 'Loop' must be 'wrap' or 'none', got {loop!r}")
    durations = frames[:-1, 0]
    if len(frames) < 3 or durations.min() <= 0 or durations.max() - durations.min() > 0.01 * durations.mean():
        raise ClipError(f"{path}: field 'Frames': needs at least 3 keyframes with equal positive durations "
                        f"(column 0), got {durations.min() if len(durations) else 0:.6g}..{durations.max() if len(durations) else 0:.6g}")
    names = [name for name, _, _, _ in layout]
    parents = [parent for _, parent, _, _ in layout]
    offsets = np.array([DEEPMIMIC_AXES @ np.array(offset) for _, _, offset, _ in layout])
    positions = np.zeros_like(offsets)
    for j, parent in enumerate(parents[1:], start=1):
        positions[j] = positions[parent] + offsets[j]

    local = np.broadcast_to(np.eye(3), (len(names), len(frames), 3, 3)).copy()
    root_quat = frames[:, 4:8]
    if np.abs(np.linalg.norm(root_quat, axis=1) - 1).max() > 1e-2:
        raise ClipError(f"{path}: field 'Frames' columns 4-7: root rotation is not a unit quaternion")
    local[0] = quat_to_matrix(root_quat)
    column = 8
    for j, (name, _, _, count) in enumerate(layout):
        if j == 0:
            continue
        if count == 4:
            local[j] = quat_to_matrix(frames[:, column: column + 4])
        elif count == 1:  # revolute: about the joint's local z
            local[j] = axis_angle_matrix(np.array([0.0, 0.0, 1.0]), frames[:, column])
        column += count
    world = np.empty_like(local)
    for j, parent in enumerate(parents):
        world[j] = local[j] if parent < 0 else world[parent] @ local[j]
    world = DEEPMIMIC_AXES @ world @ DEEPMIMIC_AXES.T

    foreign = Skeleton(names, parents, positions)
    mapping = _mapping(character, foreign, joint_map, path, default_joint_map(layout))
    align = _rest_alignment(character, foreign, mapping)
    root_rotation, angles = _angles_from_world(character, mapping, align, world)
    root_pos = frames[:, 1:4] @ DEEPMIMIC_AXES.T
    keep = len(frames) - 1 if loop == "wrap" else len(frames)
    loop_offset = np.zeros(3)
    if loop == "wrap":
        loop_offset[:2] = (root_pos[-1] - root_pos[0])[:2]
    clip = Clip(character.name, joint_layout(character), 1.0 / durations.mean(), loop == "wrap", root_pos[:keep],
                matrix_to_quat(root_rotation[:keep]), angles[:keep], loop_offset, source=path)
    _clamp(clip, character)
    _fit_to_character(clip, character, foreign, mapping, options.ground)
    return _finish(clip, character, path, options)

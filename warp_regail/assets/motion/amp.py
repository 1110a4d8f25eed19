"""AMP / poselib motions (IsaacGymEnvs, ASE: `SkeletonMotion.to_file`, a pickled dict in a .npy) onto
our characters. The file is unpickled with only dicts, lists and numpy arrays allowed: a .npy of objects
could otherwise run code."""

from __future__ import annotations

import pickle

import numpy as np

from ..character import Character
from ..rotations import matrix_to_quat, quat_to_matrix
from .clip import Clip, ClipError, ClipOptions, _finish, joint_layout
from .retarget import Skeleton, _angles_from_world, _clamp, _fit_to_character, _mapping, _rest_alignment

# IsaacGymEnvs' amp_humanoid skeleton (its MJCF body names) onto our humanoid's joints; the same names are
# amp_humanoid.xml's own joints (abdomen_x/y/z -> abdomen, ...), so the map serves that file as well.
AMP_TO_HUMANOID = {"torso": "abdomen", "head": "neck",
                   **{f"{side}_{amp}": f"{side}_{ours}" for side in ("right", "left")
                      for amp, ours in (("upper_arm", "shoulder"), ("lower_arm", "elbow"), ("thigh", "hip"),
                                        ("shin", "knee"), ("foot", "ankle"))}}
_ALLOWED = {("collections", "OrderedDict"), ("numpy", "ndarray"), ("numpy", "dtype"),
            ("numpy.core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "_reconstruct"),
            ("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar")}


class _ArraysOnly(pickle.Unpickler):
    def find_class(self, module, name):
        if (module, name) not in _ALLOWED:
            raise pickle.UnpicklingError(f"{module}.{name} is not a dict, list or numpy array")
        return super().find_class(module, name)


def read_amp(path: str) -> dict:
    """The dict a poselib SkeletonMotion wrote with np.save."""
    with open(path, "rb") as f:
        readers = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
        try:
            version = np.lib.format.read_magic(f)
            if version not in readers:
                raise ValueError(f"version {version[0]}.{version[1]}")
            dtype = readers[version](f)[2]
        except ValueError as error:
            raise ClipError(f"{path}: not a .npy file we read ({error})") from None
        if not dtype.hasobject:
            raise ClipError(f"{path}: a .npy of plain numbers, not a poselib SkeletonMotion (a pickled dict)")
        try:
            data = _ArraysOnly(f).load()
        except (pickle.UnpicklingError, EOFError, AttributeError, ImportError) as error:
            raise ClipError(f"{path}: not a poselib SkeletonMotion ({error})") from None
    data = data.item() if isinstance(data, np.ndarray) and data.shape == () else data
    if not isinstance(data, dict):
        raise ClipError(f"{path}: holds a {type(data).__name__}, not a poselib SkeletonMotion dict")
    return data


def _array(data: dict, key: str, path: str, shape: tuple) -> np.ndarray:
    """data[key]['arr'] (poselib's tensor dict) with the given shape (None: any size)."""
    value = data.get(key)
    value = value.get("arr") if isinstance(value, dict) else value
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ClipError(f"{path}: field '{key}' is not an array of numbers") from None
    if array.ndim != len(shape) or any(s is not None and a != s for a, s in zip(array.shape, shape)):
        raise ClipError(f"{path}: field '{key}' has shape {array.shape}, expected "
                        f"({', '.join('N' if s is None else str(s) for s in shape)})")
    if not np.isfinite(array).all():
        raise ClipError(f"{path}: field '{key}' has non-finite numbers")
    return array


def load_amp(path: str, character: Character, joint_map: dict | None = None, loop: bool = False,
             options: ClipOptions | None = None) -> Clip:
    """An AMP motion onto `character` (z up, facing +x like ours; quaternions x, y, z, w). joint_map: AMP
    body name -> our joint name (default AMP_TO_HUMANOID). Rotations are retargeted joint by joint,
    angles clamped (noted), the root fitted to our leg length and grounded (options.ground). loop: the
    frames are an open loop."""
    options = options or ClipOptions()
    data = read_amp(path)
    tree = data.get("skeleton_tree")
    if not isinstance(tree, dict) or not isinstance(tree.get("node_names"), list):
        raise ClipError(f"{path}: missing field 'skeleton_tree.node_names'")
    names = [str(name) for name in tree["node_names"]]
    count = len(names)
    parents = _array(tree, "parent_indices", path, (count,)).astype(int)
    offsets = _array(tree, "local_translation", path, (count, 3))
    rotation = _array(data, "rotation", path, (None, count, 4))
    translation = _array(data, "root_translation", path, (len(rotation), 3))
    fps = float(np.asarray(data.get("fps", 0.0)))
    if not fps > 0 or len(rotation) < 2:
        raise ClipError(f"{path}: needs a positive 'fps' and at least 2 frames (got {fps}, {len(rotation)})")
    if parents[0] != -1 or any(not 0 <= p < j for j, p in enumerate(parents[1:], start=1)):
        raise ClipError(f"{path}: field 'skeleton_tree.parent_indices' must list parents first, the root (-1) first")
    matrices = np.swapaxes(quat_to_matrix(rotation[..., [3, 0, 1, 2]]), 0, 1)  # (J, T, 3, 3) from x, y, z, w
    world = matrices.copy()
    if data.get("is_local", True):
        for j, parent in enumerate(parents[1:], start=1):
            world[j] = world[parent] @ matrices[j]
    positions = np.zeros((count, 3))
    for j, parent in enumerate(parents[1:], start=1):
        positions[j] = positions[parent] + offsets[j]
    foreign = Skeleton(names, list(parents), positions)
    mapping = _mapping(character, foreign, joint_map, path, AMP_TO_HUMANOID)
    align = _rest_alignment(character, foreign, mapping)
    root_rotation, angles = _angles_from_world(character, mapping, align, world)
    clip = Clip(character.name, joint_layout(character), fps, loop, translation, matrix_to_quat(root_rotation), angles,
                source=path)
    if loop:  # one cycle's advance: the mean step, extrapolated past the last frame
        clip.loop_offset[:2] = ((translation[-1] - translation[0]) * len(translation) / (len(translation) - 1))[:2]
    _clamp(clip, character)
    _fit_to_character(clip, character, foreign, mapping, options.ground)
    return _finish(clip, character, path, options)

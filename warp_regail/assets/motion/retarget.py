"""Retargeting a foreign skeleton's joint rotations onto our Euler angles, and back; axes of other
tools' worlds in ours."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..character import Character
from ..kinematics import evaluate
from ..rotations import axis_angle_matrix, euler_from_matrix
from ..kinematics import link_orientations, rest_pose
from .checks import LIMIT_TOLERANCE_RAD, foot_contact_points
from .clip import Clip, ClipError


# Axes of other tools' worlds in ours (x forward, y left, z up): the rows are the foreign unit
# vectors that become our x, y and z.
AXIS = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}


def change_of_basis(up: str, forward: str) -> np.ndarray:
    """C with v_ours = C · v_foreign, for a right-handed foreign world with the given up axis and the
    axis the character faces at rest (each 'x', 'y', 'z', optionally with a '-' sign)."""
    def axis(name):
        sign = -1.0 if name.startswith("-") else 1.0
        key = name.lstrip("+-").lower()
        if key not in AXIS:
            raise ValueError(f"axis '{name}' must be x, y or z (with an optional sign)")
        return sign * AXIS[key]

    u, f = axis(up), axis(forward)
    if abs(np.dot(u, f)) > 0.5:
        raise ValueError(f"up '{up}' and forward '{forward}' must be different axes")
    return np.stack([f, np.cross(u, f), u])


# ---------------------------------------------------------------------------------------------
# Retargeting: a foreign skeleton's joint rotations <-> our Euler angles
#
# A foreign joint's world orientation G (its rest frame is aligned with the world) maps onto our link
# i as O_i = G · A_i · W_i: W_i is link i's rest orientation, A_i the smallest rotation taking our rest
# bone (joint -> first mapped child joint) onto the foreign one (identity where both rest poses agree,
# e.g. arms down in both; 90° at the shoulders of a T-pose file). Our joint's rotation is then
# R_i = W_i^T A_m^T G_m^T G_i A_i W_i, m being the nearest mapped ancestor; unmapped joints stay at 0.


@dataclass
class Skeleton:
    """A foreign joint tree at rest, in our axes (x forward, y left, z up) and metres."""

    names: list
    parents: list  # parent index per joint, -1 for the root (index 0)
    rest_positions: np.ndarray  # (J, 3) joint positions with the root at the origin

    def index(self, name: str) -> int:
        return self.names.index(name)


def _mapping(character: Character, skeleton: Skeleton, joint_map: dict | None, where: str,
             default: dict | None = None) -> dict:
    """Our link index -> foreign joint index, for links whose joint is mapped (plus the root -> 0).
    joint_map: foreign joint name -> our joint name; None: `default` (an importer's built-in map), of
    which the entries naming joints the character lacks are left out, else equal names."""
    ours = {joint.name for joint in character.joints}
    if joint_map is None:
        default = default if default is not None else {name: name for name in skeleton.names[1:]}
        joint_map = {theirs: name for theirs, name in default.items() if name in ours and theirs in skeleton.names}
    mapping = {0: 0}
    for foreign, ours in joint_map.items():
        if foreign not in skeleton.names:
            raise ClipError(f"{where}: joint map names '{foreign}', which the file does not have "
                            f"(it has {', '.join(skeleton.names)})")
        if foreign == skeleton.names[0]:
            continue
        try:
            joint = character.joints[character.joint_index(ours)]
        except KeyError:
            raise ClipError(f"{where}: joint map sends '{foreign}' to '{ours}', which character '{character.name}' "
                            f"does not have") from None
        mapping[joint.link] = skeleton.index(foreign)
    return mapping


def _mapped_ancestor(character: Character, link: int, mapping: dict) -> int:
    while link not in mapping:
        link = character.links[link].parent
    return link


def _rest_alignment(character: Character, skeleton: Skeleton, mapping: dict) -> dict:
    """A_i per mapped link: the smallest rotation from our rest bone direction to the foreign one; a
    link without a mapped child (hand, foot, head) takes its mapped parent's."""
    _, centre = rest_pose(character)
    align = {0: np.eye(3)}
    for link in sorted(mapping)[1:]:  # links are numbered parents first
        foreign = mapping[link]
        align[link] = align[_mapped_ancestor(character, character.links[link].parent, mapping)]
        children = [c for c in range(1, character.num_links) if c in mapping and c != link
                    and _mapped_ancestor(character, character.links[c].parent, mapping) == link]
        if not children:
            continue
        ours = centre[children[0]] - centre[link]
        theirs = skeleton.rest_positions[mapping[children[0]]] - skeleton.rest_positions[foreign]
        if np.linalg.norm(ours) < 1e-9 or np.linalg.norm(theirs) < 1e-9:
            continue
        ours, theirs = ours / np.linalg.norm(ours), theirs / np.linalg.norm(theirs)
        axis = np.cross(ours, theirs)
        angle = math.atan2(np.linalg.norm(axis), np.dot(ours, theirs))
        if np.linalg.norm(axis) < 1e-12:  # parallel, or opposite: turn about any perpendicular axis
            axis = np.cross(ours, AXIS["x"] if abs(ours[0]) < 0.9 else AXIS["y"])
        align[link] = axis_angle_matrix(axis / np.linalg.norm(axis), angle)
    return align


def _angles_from_world(character: Character, mapping: dict, align: dict, world: np.ndarray) -> tuple:
    """Foreign world orientations (J, T, 3, 3), our axes -> our root rotation (T, 3, 3) and angles (T, D)."""
    rest, _ = rest_pose(character)
    angles = np.zeros((world.shape[1], character.num_dofs))
    for link, foreign in mapping.items():
        if link == 0:
            continue
        joint = character.joints[character.links[link].joint]
        m = _mapped_ancestor(character, character.links[link].parent, mapping)
        parent = world[mapping[m]] @ align[m] @ rest[link]
        child = world[foreign] @ align[link] @ rest[link]
        local = np.swapaxes(parent, -1, -2) @ child
        angles[:, joint.dof_start: joint.dof_start + joint.num_dofs] = euler_from_matrix(local, joint.axes)
    return world[0] @ rest[0], angles


def _world_from_angles(character: Character, skeleton: Skeleton, mapping: dict, align: dict,
                       root_rotation: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Inverse of _angles_from_world: foreign world orientations (J, T, 3, 3); unmapped foreign
    joints keep their parent's orientation (zero local rotation)."""
    rest, _ = rest_pose(character)
    links = link_orientations(character, root_rotation, angles)
    inverse = {foreign: link for link, foreign in mapping.items()}
    world = np.empty((len(skeleton.names), len(angles), 3, 3))
    for j, parent in enumerate(skeleton.parents):
        if j in inverse:
            link = inverse[j]
            world[j] = links[:, link] @ rest[link].T @ align[link].T
        else:
            world[j] = world[parent]
    return world


def _clamp(clip: Clip, character: Character):
    """Clamp angles into the character's limits, noting each clamped DOF in clip.notes."""
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    clamped = np.clip(clip.joint_angles, lower, upper)
    excess = np.abs(clamped - clip.joint_angles)
    names = [name for joint in character.joints for name in joint.dof_names]
    for k in np.flatnonzero(excess.max(axis=0) > LIMIT_TOLERANCE_RAD):
        clip.notes.append(f"clamped '{names[k]}' into its limits in {int((excess[:, k] > LIMIT_TOLERANCE_RAD).sum())} "
                          f"frames, by up to {math.degrees(excess[:, k].max()):.1f} deg")
    clip.joint_angles = clamped


def _fit_to_character(clip: Clip, character: Character, skeleton: Skeleton, mapping: dict, ground: str = "lowest"):
    """Scale the root trajectory by our leg length over the foreign one (root to the mean of the foot
    joints, vertically, at rest), then shift it vertically as `ground` says (ClipOptions.ground): the
    lowest foot point of the whole clip on z = 0, the lower foot's lowest point on z = 0 in every frame
    (a foot-height correction for walks, where a foot stands in every frame), or no shift."""
    _, centre = rest_pose(character)
    if not character.feet:
        raise ClipError(f"{clip.source}: character {character.path} names no feet (a regail_feet custom field), which "
                        "fitting a clip needs: `train.py convert` the character first")
    feet = [link for link in character.feet if link in mapping]
    if not feet:
        raise ClipError(f"{clip.source}: fitting needs the feet's joints mapped (character feet: "
                        f"{', '.join(character.links[f].name for f in character.feet)})")
    ours = -np.mean([centre[f][2] for f in feet])
    theirs = -np.mean([skeleton.rest_positions[mapping[f]][2] for f in feet])
    scale = ours / theirs
    clip.root_pos = clip.root_pos * scale
    clip.loop_offset = clip.loop_offset * scale
    note = f"root trajectory scaled by the leg-length ratio {scale:.4f} ({ours:.3f} m / {theirs:.3f} m)"
    if ground != "none":
        heights, _, _ = foot_contact_points(character, evaluate(character, clip.q()))
        level = heights.min() if ground == "lowest" else heights.min(axis=1)
        clip.root_pos[:, 2] -= level
        if ground == "lowest":
            note += f", then moved up by {-level:+.4f} m to put the lowest foot point on z = 0"
        else:
            note += (f", then moved per frame ({-level.max():+.4f} to {-level.min():+.4f} m) to put the lower foot on z = 0 "
                     "in every frame")
    clip.notes.append(note)

"""BVH: reading, writing, import onto our characters and export of our clips."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..character import Character
from ..rotations import quat_to_matrix, matrix_to_quat, matrix_from_euler, euler_from_matrix
from ..kinematics import rest_pose
from .clip import Clip, ClipError, ClipOptions, _finish, joint_layout, write_atomically
from .retarget import AXIS, Skeleton, _angles_from_world, _clamp, _fit_to_character, _mapping, _rest_alignment, _world_from_angles, change_of_basis


# ---------------------------------------------------------------------------------------------
# BVH

CHANNELS = {"xposition": "Xposition", "yposition": "Yposition", "zposition": "Zposition",
            "xrotation": "Xrotation", "yrotation": "Yrotation", "zrotation": "Zrotation"}


@dataclass
class Bvh:
    """A BVH file: joint tree (foreign axes and units), channels per joint, frames of channel values."""

    names: list
    parents: list
    offsets: np.ndarray  # (J, 3) file units
    channels: list  # per joint, e.g. ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
    end_sites: dict  # joint index -> End Site offset (file units)
    frame_time: float
    motion: np.ndarray  # (T, total channels); rotations in degrees

    def columns(self, joint: int) -> list:
        start = sum(len(c) for c in self.channels[:joint])
        return list(range(start, start + len(self.channels[joint])))

    def rest_positions(self) -> np.ndarray:
        positions = np.zeros((len(self.names), 3))
        for j, parent in enumerate(self.parents):
            if parent >= 0:
                positions[j] = positions[parent] + self.offsets[j]
        return positions

    def local_rotations(self) -> np.ndarray:
        """(J, T, 3, 3) in the file's axes: the rotation channels composed in their listed order."""
        out = np.empty((len(self.names), len(self.motion), 3, 3))
        for j in range(len(self.names)):
            rotations = [(AXIS[c[0].lower()], k) for c, k in zip(self.channels[j], self.columns(j)) if c.endswith("rotation")]
            out[j] = matrix_from_euler(np.radians(self.motion[:, [k for _, k in rotations]]), [a for a, _ in rotations])
        return out


def read_bvh(path: str) -> Bvh:
    """Parse a BVH file; errors name the file and line."""
    with open(path) as f:
        lines = f.read().splitlines()
    tokens = [(word, number) for number, line in enumerate(lines, start=1) for word in line.split()]
    position = 0

    def take(expected=None):
        nonlocal position
        if position >= len(tokens):
            raise ClipError(f"{path}: unexpected end of file" + (f" (expected '{expected}')" if expected else ""))
        word, line = tokens[position]
        position += 1
        if expected is not None and word.upper() != expected.upper():
            raise ClipError(f"{path}:{line}: expected '{expected}', got '{word}'")
        return word, line

    def number():
        word, line = take()
        try:
            value = float(word)
        except ValueError:
            raise ClipError(f"{path}:{line}: expected a number, got '{word}'") from None
        if not math.isfinite(value):
            raise ClipError(f"{path}:{line}: non-finite number '{word}'")
        return value

    names, parents, offsets, channels, end_sites = [], [], [], [], {}

    def joint(parent):
        word, line = take()
        if word in names:
            raise ClipError(f"{path}:{line}: joint name '{word}' is used twice")
        index = len(names)
        names.append(word)
        parents.append(parent)
        take("{")
        take("OFFSET")
        offsets.append([number(), number(), number()])
        take("CHANNELS")
        count_word, count_line = take()
        if not count_word.isdigit():
            raise ClipError(f"{path}:{count_line}: CHANNELS needs a count, got '{count_word}'")
        listed = []
        for _ in range(int(count_word)):
            channel, channel_line = take()
            if channel.lower() not in CHANNELS:
                raise ClipError(f"{path}:{channel_line}: unknown channel '{channel}' of joint '{names[index]}'")
            listed.append(CHANNELS[channel.lower()])
        channels.append(listed)
        while True:
            word, line = take()
            if word == "}":
                return
            if word.upper() == "JOINT":
                joint(index)
            elif word.upper() == "END":
                take("Site")
                take("{")
                take("OFFSET")
                end_sites[index] = np.array([number(), number(), number()])
                take("}")
            else:
                raise ClipError(f"{path}:{line}: expected JOINT, End Site or '}}' in joint '{names[index]}', got '{word}'")

    take("HIERARCHY")
    take("ROOT")
    joint(-1)
    take("MOTION")
    take("Frames:")
    count = int(number())
    take("Frame")
    take("Time:")
    frame_time = number()
    if count < 1 or frame_time <= 0:
        raise ClipError(f"{path}: 'Frames: {count}' and 'Frame Time: {frame_time}' must be positive")
    width = sum(len(c) for c in channels)
    values = [number() for _ in range(len(tokens) - position)]
    if len(values) != count * width:
        raise ClipError(f"{path}: MOTION has {len(values)} numbers, expected Frames ({count}) x channels ({width})")
    if not any(c.endswith("position") for c in channels[0]):
        raise ClipError(f"{path}: root joint '{names[0]}' has no position channels")
    return Bvh(names, parents, np.array(offsets), channels, end_sites, frame_time, np.array(values).reshape(count, width))


def write_bvh(bvh: Bvh, path: str):
    """Write a Bvh (atomically)."""
    out = ["HIERARCHY"]
    children = {j: [c for c, p in enumerate(bvh.parents) if p == j] for j in range(len(bvh.names))}

    def joint(j, depth):
        pad = "  " * depth
        out.append(f"{pad}{'ROOT' if j == 0 else 'JOINT'} {bvh.names[j]}")
        out.append(f"{pad}{{")
        out.append(f"{pad}  OFFSET " + " ".join(f"{v:.6f}" for v in bvh.offsets[j]))
        out.append(f"{pad}  CHANNELS {len(bvh.channels[j])} " + " ".join(bvh.channels[j]))
        for c in children[j]:
            joint(c, depth + 1)
        if j in bvh.end_sites:
            out.extend([f"{pad}  End Site", f"{pad}  {{",
                        f"{pad}    OFFSET " + " ".join(f"{v:.6f}" for v in bvh.end_sites[j]), f"{pad}  }}"])
        out.append(f"{pad}}}")

    joint(0, 0)
    out += ["MOTION", f"Frames: {len(bvh.motion)}", f"Frame Time: {bvh.frame_time:.8f}"]
    out += [" ".join(f"{v:.6f}" for v in row) for row in bvh.motion]
    write_atomically(path, "\n".join(out) + "\n")


def _bvh_skeleton(bvh: Bvh, axes: np.ndarray, units_m: float) -> Skeleton:
    return Skeleton(list(bvh.names), list(bvh.parents), bvh.rest_positions() @ axes.T * units_m)


def load_bvh(path: str, character: Character, joint_map: dict | None = None, units_m: float = 0.01,
             up: str = "y", forward: str = "z", fit: bool = False, loop: bool = False,
             options: ClipOptions | None = None) -> Clip:
    """A BVH file onto `character`. joint_map: BVH joint name -> our joint name (None: equal names);
    the BVH root drives our root. units_m: metres per file unit (0.01 for centimetres); up/forward:
    the file's up axis and the axis its character faces at rest. Each joint's rotation channels are
    composed in their listed order (degrees), rest poses are aligned bone by bone, angles clamped into
    our limits (noted). fit: scale the root trajectory to our leg length and ground it (options.ground).
    loop: treat the frames as an open loop (the last frame is followed by the first)."""
    options = options or ClipOptions()
    if not units_m > 0:
        raise ClipError(f"{path}: units must be positive metres per file unit, got {units_m}")
    bvh = read_bvh(path)
    try:
        axes = change_of_basis(up, forward)
    except ValueError as error:
        raise ClipError(f"{path}: {error}") from None
    skeleton = _bvh_skeleton(bvh, axes, units_m)
    mapping = _mapping(character, skeleton, joint_map, path)
    align = _rest_alignment(character, skeleton, mapping)
    local = axes @ bvh.local_rotations() @ axes.T
    world = np.empty_like(local)
    for j, parent in enumerate(bvh.parents):
        world[j] = local[j] if parent < 0 else world[parent] @ local[j]
    root_rotation, angles = _angles_from_world(character, mapping, align, world)
    translation = np.zeros((len(bvh.motion), 3))
    for channel, k in zip(bvh.channels[0], bvh.columns(0)):
        if channel.endswith("position"):
            translation[:, "XYZ".index(channel[0])] = bvh.motion[:, k]
    root_pos = (bvh.offsets[0] + translation) @ axes.T * units_m
    ignored = [name for j, name in enumerate(bvh.names) if j not in mapping.values() and j != 0]
    clip = Clip(character.name, joint_layout(character), 1.0 / bvh.frame_time, loop, root_pos,
                matrix_to_quat(root_rotation), angles, source=path)
    if loop:
        # One cycle's advance: the mean step, extrapolated past the last frame.
        clip.loop_offset[:2] = ((root_pos[-1] - root_pos[0]) * len(root_pos) / (len(root_pos) - 1))[:2]
    if ignored:
        clip.notes.append(f"BVH joints not mapped (their rotations pass to their children): {', '.join(ignored)}")
    unmapped = [j.name for j in character.joints if j.link not in mapping]
    if unmapped:
        clip.notes.append(f"our joints without a BVH joint (held at 0): {', '.join(unmapped)}")
    if any(c.endswith("position") for c in sum(bvh.channels[1:], [])):
        clip.notes.append("position channels of non-root joints are ignored")
    _clamp(clip, character)
    if fit:
        _fit_to_character(clip, character, skeleton, mapping, options.ground)
    return _finish(clip, character, path, options)


def character_bvh(character: Character, units_m: float = 0.01, up: str = "y", forward: str = "z") -> Bvh:
    """Our character as a BVH skeleton (no frames): one BVH joint per link, named after its joint
    (the root and welded links after the link), offsets between rotation centres, rotation channels
    in the joint's own Euler order where its axes are the file's coordinate axes."""
    axes = change_of_basis(up, forward)
    rest, centre = rest_pose(character)
    letters = "XYZ"
    names, channels, offsets, end_sites = [], [], [], {}
    for i, link in enumerate(character.links):
        if i == 0:
            up_letter = letters[int(np.argmax(np.abs(axes[2])))]
            forward_letter = letters[int(np.argmax(np.abs(axes[0])))]
            left_letter = letters[int(np.argmax(np.abs(axes[1])))]
            # Yaw, pitch, roll: a walking root stays far from the middle axis' ±90°.
            order = [up_letter, left_letter, forward_letter]
            names.append(link.name)
            channels.append(["Xposition", "Yposition", "Zposition"] + [f"{c}rotation" for c in order])
            offsets.append(np.zeros(3))
            continue
        if link.joint >= 0:
            joint = character.joints[link.joint]
            foreign = joint.axes @ rest[i].T @ axes  # rows: the joint's axes at rest in the file's axes (C^T R a)
            order = [letters[int(np.argmax(np.abs(a)))] for a in foreign]
            exact = len(set(order)) == len(order) and np.abs(np.abs(foreign).max(axis=1) - 1).max() < 1e-6
            names.append(joint.name)
            channels.append([f"{c}rotation" for c in (order if exact else ("Z", "X", "Y"))])
        else:
            names.append(link.name)
            channels.append([])
        offsets.append(axes.T @ (centre[i] - centre[link.parent]) / units_m)
    parents = [link.parent for link in character.links]
    for i, link in enumerate(character.links):
        if i not in parents:  # a leaf: its End Site lies twice as far as its centre of mass
            anchor = character.joints[link.joint].anchors[0] if link.joint >= 0 else np.zeros(3)
            end_sites[i] = axes.T @ rest[i] @ (2.0 * (link.com - anchor)) / units_m
    return Bvh(names, parents, np.array(offsets), channels, end_sites, 1.0, np.zeros((0, 0)))


def save_bvh(clip: Clip, character: Character, path: str, skeleton: Bvh | None = None, joint_map: dict | None = None,
             units_m: float = 0.01, up: str = "y", forward: str = "z"):
    """Write `clip` as BVH: on our own skeleton (character_bvh), or on a given BVH skeleton with a
    joint map (BVH joint name -> our joint name) in that file's channel orders (the inverse of
    load_bvh, so BVH -> ours -> BVH returns the file's angles)."""
    axes = change_of_basis(up, forward)
    bvh = skeleton if skeleton is not None else character_bvh(character, units_m, up, forward)
    foreign = _bvh_skeleton(bvh, axes, units_m)
    mapping = _mapping(character, foreign, joint_map, path)
    align = _rest_alignment(character, foreign, mapping)
    world = _world_from_angles(character, foreign, mapping, align, quat_to_matrix(clip.root_quat), clip.joint_angles)
    motion = np.zeros((clip.num_frames, sum(len(c) for c in bvh.channels)))
    for j, parent in enumerate(bvh.parents):
        local = world[j] if parent < 0 else np.swapaxes(world[parent], -1, -2) @ world[j]
        local = axes.T @ local @ axes
        listed = [(c, k) for c, k in zip(bvh.channels[j], bvh.columns(j)) if c.endswith("rotation")]
        if listed:
            values = euler_from_matrix(local, np.array([AXIS[c[0].lower()] for c, _ in listed]))
            motion[:, [k for _, k in listed]] = np.degrees(values)
    root = clip.root_pos @ axes / units_m - bvh.offsets[0]
    for channel, k in zip(bvh.channels[0], bvh.columns(0)):
        if channel.endswith("position"):
            motion[:, k] = root[:, "XYZ".index(channel[0])]
    write_bvh(Bvh(bvh.names, bvh.parents, bvh.offsets, bvh.channels, bvh.end_sites, 1.0 / clip.fps, motion), path)

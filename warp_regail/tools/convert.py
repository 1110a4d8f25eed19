"""`train.py convert`: a public MJCF -> a file in our subset that our loader and MuJoCo both load as it
is. Leaves out what only constrains motion (tendons, equality, contact pairs, joint frictionloss),
writes ball joints as three hinges and cylinders and ellipsoids as the shapes they collide as (their mass
kept in <inertial>), gives every DOF servo maxima (the file's, the stated rule's, or the flags'), names
the ReGAIL links (feet, head, hands) it infers from the rest pose, and excludes the link pairs that
overlap at rest. The report lists each of these."""

from __future__ import annotations

import os

import numpy as np

from ..assets.character import Character
from ..assets.kinematics import evaluate
from ..assets.reader import SERVO_DAMPING_RATIO_S, SERVO_SATURATION_RAD, load_character
from ..assets.rotations import quat_to_matrix
from ..assets.writer import character_mjcf
from ..errors import CharacterError, InputError
from .validate import REST_OVERLAP_M, rest_overlaps

FOOT_HEIGHT_M = 0.03  # a leaf whose lowest point at rest is this close to the character's lowest point is a foot


def shape_points(character: Character, poses: dict, link: int) -> np.ndarray:
    """(N, 3) world points bounding a link's shapes at the given pose (first row of `poses`): capsule and
    sphere ends pushed out by their radius along ±x, ±y, ±z, box corners."""
    origin, rotation = poses["link_pos"][0, link], quat_to_matrix(poses["link_quat"][0, link])
    points = [origin]
    for shape in character.shapes:
        if shape.link != link:
            continue
        centre, frame = origin + rotation @ shape.pos, rotation @ quat_to_matrix(shape.quat)
        if shape.kind == "box":
            corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)]) * shape.size
            points += list(centre + corners @ frame.T)
            continue
        half = shape.size[1] if shape.kind == "capsule" else 0.0
        for end in (centre + frame[:, 2] * half, centre - frame[:, 2] * half):
            points += list(end + shape.size[0] * np.vstack([np.eye(3), -np.eye(3)]))
    return np.array(points)


def facing(character: Character, poses: dict) -> tuple:
    """The horizontal direction the character faces at rest and why: where its feet's shapes reach
    past their joints (toes ahead of ankles), else the world +x (MuJoCo's forward)."""
    reach = np.zeros(3)
    for foot in character.feet:
        points = shape_points(character, poses, foot)
        reach += points.mean(axis=0) - poses["link_pos"][0, foot]
    reach[2] = 0.0
    if np.linalg.norm(reach) > 0.01 * max(len(character.feet), 1):
        return reach / np.linalg.norm(reach), "where the feet point"
    return np.array([1.0, 0.0, 0.0]), "+x, MuJoCo's forward"


def infer_links(character: Character) -> list:
    """Feet, head and hands from the rest pose where the file names none (notes, one per inference):
    feet are the leaf links reaching within FOOT_HEIGHT_M of the lowest point, each raised to its highest
    single-child ancestor that still does (a toe -> its foot); the head is the highest other leaf; hands
    are the remaining leaves, two leaves of one parent merged into it (fingers -> the hand). The gaze
    axis is the facing direction (`facing`) in the head frame; the head top its highest shape point."""
    notes = []
    poses = evaluate(character, character.rest_q()[None])
    children = {i: [c for c, link in enumerate(character.links) if link.parent == i] for i in range(character.num_links)}
    leaves = [i for i in range(1, character.num_links) if not children[i]]
    lowest = {i: shape_points(character, poses, i)[:, 2].min() for i in range(character.num_links)}
    highest = {i: shape_points(character, poses, i)[:, 2].max() for i in range(character.num_links)}
    ground = min(lowest.values())
    names = lambda links: ", ".join(character.links[i].name for i in links)
    if not character.feet:
        feet = []
        for leaf in leaves:
            if lowest[leaf] - ground > FOOT_HEIGHT_M:
                continue
            foot = leaf
            while (character.links[foot].parent > 0 and len(children[character.links[foot].parent]) == 1
                   and lowest[character.links[foot].parent] - ground <= FOOT_HEIGHT_M):
                foot = character.links[foot].parent
            feet.append(foot)
        character.feet = sorted(set(feet))
        notes.append(f"feet: {names(character.feet)} (the leaf links within {FOOT_HEIGHT_M} m of the ground at rest)")
    below = set(character.feet)
    for foot in character.feet:  # the links under each foot are part of it
        stack = list(children[foot])
        while stack:
            below.add(stack[-1])
            stack += children[stack.pop()]
    others = [leaf for leaf in leaves if leaf not in below]
    if character.head < 0 and others:
        character.head = max(others, key=lambda leaf: highest[leaf])
        character.neck = max(character.links[character.head].parent, 0)
        notes.append(f"head: {character.links[character.head].name} (the highest leaf link at rest), gaze frame "
                     f"{character.links[character.neck].name}")
    forward, reason = facing(character, poses)
    root_x = quat_to_matrix(poses["link_quat"][0, 0])[:, 0]
    if np.dot(forward, root_x) < 0.9:
        notes.append(f"warning: the character faces {np.round(forward, 3).tolist()} at rest ({reason}), but its root's +x, "
                     f"which ReGAIL takes as its heading, points {np.round(root_x, 3).tolist()}: turn the root body's "
                     "frame so that +x points forward")
    if character.head >= 0 and not np.any(character.head_top):
        rotation = quat_to_matrix(poses["link_quat"][0, character.head])
        points = shape_points(character, poses, character.head)
        top = points[np.argmax(points[:, 2])]
        character.head_top = rotation.T @ (top - poses["link_pos"][0, character.head])
        character.gaze_axis = rotation.T @ forward
        notes.append(f"head top {np.round(character.head_top, 4).tolist()} m and gaze axis "
                     f"{np.round(character.gaze_axis, 4).tolist()} in the head frame (forward at rest: {reason})")
    if not character.hands:
        hands = [leaf for leaf in others if leaf != character.head]
        parents = [character.links[leaf].parent for leaf in hands]
        merged = {parent if parents.count(parent) > 1 else leaf for leaf, parent in zip(hands, parents)}
        character.hands = sorted(merged)
        if character.hands:
            notes.append(f"hands: {names(character.hands)} (the other leaf links)")
    return notes


def set_servos(character: Character, kp_max: float | None, kd_max: float | None, torque_max: float | None,
               springs_as_servos: bool) -> list:
    """Servo maxima of the DOFs the file gives no position servo (character.servo_inferred): the flags
    where given, else the reader's rule; with springs_as_servos, joint stiffness and damping are the servo
    maxima (Isaac Gym files put their PD gains there) and no longer passive. Notes, one per change."""
    notes, names = [], set(character.servo_inferred)
    for joint in character.joints:
        for k, name in enumerate(joint.dof_names):
            if springs_as_servos and joint.spring_stiffness[k] > 0:
                joint.stiffness_max[k], joint.damping_max[k] = joint.spring_stiffness[k], joint.damping[k]
                joint.spring_stiffness[k] = joint.damping[k] = 0.0
                names.discard(name)
            if name not in names:
                continue
            if torque_max is not None and joint.torque_limit[k] == 0:
                joint.torque_limit[k] = torque_max
            if kp_max is not None:
                joint.stiffness_max[k] = kp_max
            elif joint.stiffness_max[k] == 0 and joint.torque_limit[k] > 0:
                joint.stiffness_max[k] = joint.torque_limit[k] / SERVO_SATURATION_RAD
            if kd_max is not None:
                joint.damping_max[k] = kd_max
            elif joint.damping_max[k] == 0:
                joint.damping_max[k] = SERVO_DAMPING_RATIO_S * joint.stiffness_max[k]
            if joint.stiffness_max[k] > 0 and joint.torque_limit[k] == 0:
                joint.torque_limit[k] = SERVO_SATURATION_RAD * joint.stiffness_max[k]
    if springs_as_servos:
        notes.append("joint stiffness and damping read as the servos' kp_max and kd_max (--springs-as-servos); "
                     "no passive springs or damping left on those joints")
    if names:
        rule = []
        rule.append(f"kp_max = {kp_max} N·m/rad (--kp-max)" if kp_max is not None else f"kp_max = torque limit / {SERVO_SATURATION_RAD} rad")
        rule.append(f"kd_max = {kd_max} N·m·s/rad (--kd-max)" if kd_max is not None else f"kd_max = {SERVO_DAMPING_RATIO_S} s · kp_max")
        if torque_max is not None:
            rule.append(f"torque limit {torque_max} N·m where the file gives none (--torque-max)")
        notes.append(f"{len(names)} DOFs without a position servo in the file: " + ", ".join(rule))
    return notes


def convert(path: str, out: str, kp_max: float | None = None, kd_max: float | None = None, torque_max: float | None = None,
            springs_as_servos: bool = False, feet: list | None = None, hands: list | None = None, head: str | None = None,
            device: str | None = None) -> dict:
    """Write `path` as `out` in our subset (module docstring); reload it with our loader and MuJoCo to make
    sure both take it as it is. Returns what was inferred, changed and left out."""
    for flag, value in (("--kp-max", kp_max), ("--kd-max", kd_max), ("--torque-max", torque_max)):
        if value is not None and not value > 0:
            raise InputError(f"{flag} must be positive, got {value}")
    if not os.path.isdir(os.path.dirname(os.path.abspath(out))):
        raise InputError(f"{out}: the output directory does not exist")
    character = load_character(path, drop_unsupported=True)
    given = {"feet": feet, "hands": hands, "head": [head] if head else None}
    for key, words in given.items():
        if words is None:
            continue
        try:
            links = [character.link_index(word) for word in words]
        except KeyError as error:
            raise InputError(f"--{key}: {error.args[0]} (links: {', '.join(link.name for link in character.links)})") from None
        if key == "head":
            character.head, character.neck = links[0], max(character.links[links[0]].parent, 0)
        else:
            setattr(character, key, links)
    notes = set_servos(character, kp_max, kd_max, torque_max, springs_as_servos)
    inferred = infer_links(character)
    overlaps = rest_overlaps(character, device)
    for a, b, _ in overlaps:
        character.excluded.add(frozenset((a, b)))
    passive = [name for joint in character.joints for k, name in enumerate(joint.dof_names) if joint.stiffness_max[k] == 0]
    changes = list(character.dropped) + notes + inferred
    if overlaps:
        changes.append(f"excluded {len(overlaps)} link pairs overlapping at rest (deeper than {REST_OVERLAP_M} m): "
                       + ", ".join(f"{character.links[a].name}-{character.links[b].name}" for a, b, _ in overlaps))
    if passive:
        changes.append(f"{len(passive)} DOFs stay passive (no servo, no torque limit): {', '.join(passive)}; give "
                       "--kp-max and --torque-max to drive them")
    header = [f"Written by warp-regail `train.py convert` from {os.path.basename(path)}: what we simulate, as MuJoCo "
              "compiles it too."] + changes
    text = character_mjcf(character, header)
    with open(out, "w") as f:
        f.write(text)
    again = load_character(out)
    _check_with_mujoco(out, again)
    return {
        "character": character.name,
        "file": path,
        "out": out,
        "links": again.num_links,
        "dofs": again.num_dofs,
        "mass_kg": round(again.total_mass, 4),
        "feet": [again.links[i].name for i in again.feet],
        "hands": [again.links[i].name for i in again.hands],
        "head": again.links[again.head].name if again.head >= 0 else None,
        "excluded": sorted([again.links[i].name for i in sorted(pair)] for pair in again.excluded),
        "servos": {name: {"kp_max": float(joint.stiffness_max[k]), "kd_max": float(joint.damping_max[k]),
                          "torque_limit": float(joint.torque_limit[k])}
                   for joint in again.joints for k, name in enumerate(joint.dof_names)},
        "changes": changes,
        "warnings": [w for w in character.warnings if "no position servo" not in w],
    }


def _check_with_mujoco(out: str, character: Character):
    """MuJoCo compiles the written file to the bodies, DOFs and masses our loader read from it."""
    try:
        import mujoco
    except ImportError:  # MuJoCo is the oracle, not a dependency: without it the file is only checked by our loader
        return
    from .validate import mujoco_model

    model = mujoco_model(mujoco, out)
    if model.nv != character.nv or model.nbody != character.num_links + 1 or not np.allclose(
            model.body_mass[1:], [link.mass for link in character.links], rtol=1e-9):
        raise CharacterError(f"{out}: MuJoCo compiles the converted file differently (nv {model.nv} vs {character.nv}, "
                             f"{model.nbody - 1} vs {character.num_links} bodies): please report it with the source file")

"""A character's kinematics in numpy (float64), for file work with no device: link poses and velocities
of many states at once, and the rest pose. The same conventions as kernels/kinematics.py (MuJoCo's
qpos/qvel layout, intrinsic Euler angles about transported axes, each hinge about its own pivot)."""

from __future__ import annotations

import numpy as np

from .character import Character
from .rotations import matrix_from_euler, quat_multiply, quat_to_matrix


def _axis_angle_quat(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)


def _rotate(quat: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """Rotate one vector (3,) or one per row (N, 3) by each row's unit quaternion (N, 4)."""
    return (quat_to_matrix(quat) @ np.asarray(vector, dtype=float)[..., None])[..., 0]


def evaluate(character: Character, q: np.ndarray, qd: np.ndarray | None = None) -> dict:
    """Kinematics of many states (one per row), world frame: link_pos (N, L, 3) of the link origins,
    link_quat (N, L, 4) as w,x,y,z, and with qd also link_linear_velocity (of the link origin) and
    link_angular_velocity (N, L, 3)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if q.shape[1] != character.nq:
        raise ValueError(f"q has {q.shape[1]} coordinates per row, character '{character.name}' has nq = {character.nq}")
    n, links = len(q), character.links
    pos, quat = np.empty((n, len(links), 3)), np.empty((n, len(links), 4))
    anchor_world = np.zeros((n, character.num_dofs, 3))
    axis_world = np.zeros((n, character.num_dofs, 3))
    pos[:, 0], quat[:, 0] = q[:, :3], q[:, 3:7]
    for i, link in enumerate(links[1:], start=1):
        parent = link.parent
        origin = pos[:, parent] + _rotate(quat[:, parent], np.asarray(link.pos, float))
        rot = quat_multiply(quat[:, parent], np.asarray(link.quat, float))
        if link.joint >= 0:
            joint = character.joints[link.joint]
            for k, (axis, anchor) in enumerate(zip(np.asarray(joint.axes, float), np.asarray(joint.anchors, float))):
                dof = joint.dof_start + k
                anchor_world[:, dof] = origin + _rotate(rot, anchor)
                axis_world[:, dof] = _rotate(rot, axis)
                rot = quat_multiply(rot, _axis_angle_quat(axis, q[:, 7 + dof]))
                origin = anchor_world[:, dof] - _rotate(rot, anchor)
        pos[:, i], quat[:, i] = origin, rot
    result = {"link_pos": pos, "link_quat": quat}
    if qd is None:
        return result
    qd = np.atleast_2d(np.asarray(qd, dtype=float))
    if qd.shape != (n, character.nv):
        raise ValueError(f"qd has shape {qd.shape}, expected ({n}, {character.nv})")
    linear, angular = np.empty_like(pos), np.empty_like(pos)
    linear[:, 0], angular[:, 0] = qd[:, :3], _rotate(quat[:, 0], qd[:, 3:6])
    for i, link in enumerate(links[1:], start=1):
        parent = link.parent
        joint_angular, joint_linear = np.zeros((n, 3)), np.zeros((n, 3))
        if link.joint >= 0:
            joint = character.joints[link.joint]
            for dof in range(joint.dof_start, joint.dof_start + joint.num_dofs):
                rate = axis_world[:, dof] * qd[:, 6 + dof, None]
                joint_angular += rate
                joint_linear += np.cross(rate, pos[:, i] - anchor_world[:, dof])
        angular[:, i] = angular[:, parent] + joint_angular
        carried = linear[:, parent] + np.cross(angular[:, parent], pos[:, i] - pos[:, parent])
        linear[:, i] = carried + joint_linear
    result.update(link_linear_velocity=linear, link_angular_velocity=angular)
    return result


def link_orientations(character: Character, root_rotation: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """World orientation (T, L, 3, 3) of every link, from root rotations (T, 3, 3) and angles (T, D)."""
    out = np.empty(root_rotation.shape[:1] + (character.num_links, 3, 3))
    out[:, 0] = root_rotation
    for i, link in enumerate(character.links[1:], start=1):
        frame = out[:, link.parent] @ quat_to_matrix(link.quat)
        if link.joint >= 0:
            joint = character.joints[link.joint]
            frame = frame @ matrix_from_euler(angles[:, joint.dof_start: joint.dof_start + joint.num_dofs], joint.axes)
        out[:, i] = frame
    return out


def rest_pose(character: Character) -> tuple:
    """Rest orientations W (L, 3, 3) and joint rotation centres (L, 3) (the first hinge's pivot; the link
    origin for the root and welded links), with the root at the origin in its file orientation."""
    orientation = link_orientations(character, quat_to_matrix(character.links[0].quat)[None],
                                    np.zeros((1, character.num_dofs)))[0]
    origin, centre = np.zeros((character.num_links, 3)), np.zeros((character.num_links, 3))
    for i, link in enumerate(character.links[1:], start=1):
        origin[i] = origin[link.parent] + orientation[link.parent] @ link.pos
        centre[i] = origin[i]
        if link.joint >= 0:
            anchor = character.joints[link.joint].anchors[0]
            # The Euler rotation is about the pivots; at rest the link frame is just placed by pos.
            centre[i] = origin[i] + orientation[i] @ anchor
    return orientation, centre

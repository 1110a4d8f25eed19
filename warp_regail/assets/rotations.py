"""Rotation helpers in float64 numpy, batched over leading axes. Quaternions are w, x, y, z
(MuJoCo's order); matrices rotate column vectors."""

from __future__ import annotations

import math

import numpy as np


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Rotation matrices -> unit quaternions with w >= 0 (Shepperd's method, stable for all angles)."""
    m = np.asarray(m, dtype=float)
    flat = m.reshape(-1, 3, 3)
    out = np.empty((len(flat), 4))
    trace = np.trace(flat, axis1=1, axis2=2)
    diagonal = np.diagonal(flat, axis1=1, axis2=2)
    pick = np.argmax(np.concatenate([trace[:, None], diagonal], axis=1), axis=1)
    for n, r in enumerate(flat):
        if pick[n] == 0:
            s = 2.0 * math.sqrt(max(1.0 + trace[n], 1e-300))
            out[n] = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
        else:
            i = pick[n] - 1
            j, k = (i + 1) % 3, (i + 2) % 3
            s = 2.0 * math.sqrt(max(1.0 + r[i, i] - r[j, j] - r[k, k], 1e-300))
            v = np.empty(4)
            v[0] = (r[k, j] - r[j, k]) / s
            v[1 + i] = 0.25 * s
            v[1 + j] = (r[j, i] + r[i, j]) / s
            v[1 + k] = (r[k, i] + r[i, k]) / s
            out[n] = v
    out *= np.where(out[:, :1] < 0, -1.0, 1.0)
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out.reshape(m.shape[:-2] + (4,))


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    w2, x2, y2, z2 = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ], -1)


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    return np.asarray(q, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])


def quat_log(q: np.ndarray) -> np.ndarray:
    """Rotation vector (axis × angle, angle in [0, π]) of unit quaternions."""
    q = np.asarray(q, dtype=float)
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    return q[..., 1:] * np.where(s > 1e-12, angle / np.maximum(s, 1e-300), 2.0)


def slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Shortest-arc interpolation between unit quaternions a and b (…, 4) at fractions t (…)."""
    b = b * np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    delta = quat_log(quat_multiply(quat_conjugate(a), b)) * np.asarray(t, dtype=float)[..., None]
    angle = np.linalg.norm(delta, axis=-1, keepdims=True)
    axis = delta / np.maximum(angle, 1e-300)
    step = np.concatenate([np.cos(angle / 2), np.where(angle > 1e-12, np.sin(angle / 2) * axis, delta / 2)], -1)
    out = quat_multiply(a, step)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def axis_angle_matrix(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about one unit `axis` by `angle` (…) radians (Rodrigues)."""
    angle = np.asarray(angle, dtype=float)[..., None, None]
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def matrix_from_euler(angles: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """R = R(axes[0], angles[..., 0]) · R(axes[1], angles[..., 1]) · … (intrinsic, in order)."""
    angles = np.asarray(angles, dtype=float)
    out = np.broadcast_to(np.eye(3), angles.shape[:-1] + (3, 3))
    for k, axis in enumerate(axes):
        out = out @ axis_angle_matrix(axis, angles[..., k])
    return out


def euler_from_matrix(m: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Inverse of matrix_from_euler. One axis: the twist angle about it. Three mutually orthogonal
    unit axes in any order and handedness: the intrinsic angles with the middle one in [-π/2, π/2]."""
    m = np.asarray(m, dtype=float)
    axes = np.asarray(axes, dtype=float)
    if len(axes) == 1:
        q = matrix_to_quat(m)
        return 2.0 * np.arctan2(q[..., 1:] @ axes[0], q[..., 0])[..., None]
    if len(axes) != 3 or np.abs(axes @ axes.T - np.eye(3)).max() > 1e-6:
        raise ValueError(f"Euler decomposition needs 1 axis or 3 orthogonal unit axes, got {axes.tolist()}")
    basis = axes.T  # columns a0, a1, a2
    handedness = np.sign(np.linalg.det(basis))
    # In the basis (a0, a1, a2), R(a_k, θ) is a rotation about e_k by handedness·θ: decompose as x-y-z.
    local = basis.T @ m @ basis
    x = np.arctan2(-local[..., 1, 2], local[..., 2, 2])
    y = np.arcsin(np.clip(local[..., 0, 2], -1.0, 1.0))
    z = np.arctan2(-local[..., 0, 1], local[..., 0, 0])
    return handedness * np.stack([x, y, z], -1)


def quat_from_axis_angle(axis, angle):
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


def quat_from_z_to(direction):
    """The smallest rotation taking +z onto `direction` (MuJoCo's mju_quatZ2Vec)."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    axis = np.cross(z, d)
    s = np.linalg.norm(axis)
    if s < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0]) if c > 0 else np.array([0.0, 1.0, 0.0, 0.0])
    return quat_from_axis_angle(axis / s, math.atan2(s, c))


def rotation_angle(a, b):
    """Angle between unit quaternions (w, x, y, z), sign-insensitive; atan2 stays accurate near 0."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    w = np.sum(a * b, axis=-1)  # real part of conj(a)·b
    v = a[..., :1] * b[..., 1:] - b[..., :1] * a[..., 1:] - np.cross(a[..., 1:], b[..., 1:])
    return 2.0 * np.arctan2(np.linalg.norm(v, axis=-1), np.abs(w))

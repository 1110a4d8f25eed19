"""MuJoCo as the physics oracle: the same MJCF file, the same state, float64."""

import mujoco
import numpy as np

from warp_regail.assets.rotations import rotation_angle


class MujocoOracle:
    def __init__(self, path):
        self.model = mujoco.MjModel.from_xml_path(path)
        self.data = mujoco.MjData(self.model)

    def set_state(self, q, qd=None):
        self.data.qpos[:] = q
        self.data.qvel[:] = 0.0 if qd is None else qd
        mujoco.mj_forward(self.model, self.data)

    def link_poses(self):
        """World position and (w, x, y, z) orientation of every body but the world."""
        return self.data.xpos[1:].copy(), self.data.xquat[1:].copy()

    def link_velocities(self):
        """World-frame (linear at the body origin, angular) velocity of every body but the world.
        mj_objectVelocity reports the linear velocity at the body's centre of mass (xipos): shift it."""
        linear, angular = [], []
        velocity = np.zeros(6)
        for body in range(1, self.model.nbody):
            mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, body, velocity, 0)
            offset = self.data.xpos[body] - self.data.xipos[body]
            angular.append(velocity[:3].copy())
            linear.append(velocity[3:] + np.cross(velocity[:3], offset))
        return np.array(linear), np.array(angular)


quat_distance = rotation_angle  # angle between orientations (w, x, y, z)


# Scalar rotation helpers from MuJoCo, an independent reference for our numpy ones (w, x, y, z).
def quat_from_axis_angle(axis, angle):
    out = np.zeros(4)
    axis = np.asarray(axis, dtype=float)
    mujoco.mju_axisAngle2Quat(out, axis / np.linalg.norm(axis), float(angle))  # MuJoCo expects a unit axis
    return out


def quat_multiply(a, b):
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return out


def quat_to_matrix(q):
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, dtype=float) / np.linalg.norm(q))
    return out.reshape(3, 3)

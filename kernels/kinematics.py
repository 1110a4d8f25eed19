"""Forward kinematics and link velocities for trees of 1- to 3-DOF Euler joints on a free root.

Generalised coordinates follow MuJoCo: q = root position (3), root quaternion w,x,y,z (4), joint
angles; qd = root linear velocity of the root origin in world (3), root angular velocity in the root
frame (3), joint angle rates. One thread per env walks the links in topological order.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .spatial import point_velocity, quat_from_wxyz
from .threads import per_env


@per_env
def forward_kinematics(
    env: int,
    q: wp.array2d(dtype=float),
    link_parent: wp.array(dtype=int),
    link_pos: wp.array(dtype=wp.vec3),
    link_rot: wp.array(dtype=wp.quat),
    dof_anchor: wp.array(dtype=wp.vec3),
    link_dof_start: wp.array(dtype=int),
    link_dof_count: wp.array(dtype=int),
    dof_axis: wp.array(dtype=wp.vec3),
    # outputs
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
):
    root_rot = quat_from_wxyz(q[env, 3], q[env, 4], q[env, 5], q[env, 6])
    root_pos = wp.vec3(q[env, 0], q[env, 1], q[env, 2])
    link_transform[env, 0] = wp.transform(root_pos, root_rot)
    for link in range(1, link_parent.shape[0]):
        parent = link_transform[env, link_parent[link]]
        body = wp.transform_multiply(parent, wp.transform(link_pos[link], link_rot[link]))
        origin = wp.transform_get_translation(body)
        rot = wp.transform_get_rotation(body)
        start = link_dof_start[link]
        # Intrinsic Euler angles, each about its own pivot: hinge k's axis and pivot are carried by the
        # rotations before it (transported axes); the link frame turns about each pivot in turn.
        for k in range(link_dof_count[link]):
            axis = dof_axis[start + k]
            anchor = dof_anchor[start + k]
            anchor_world = origin + wp.quat_rotate(rot, anchor)
            dof_anchor_world[env, start + k] = anchor_world
            dof_axis_world[env, start + k] = wp.quat_rotate(rot, axis)
            rot = rot * wp.quat_from_axis_angle(axis, q[env, 7 + start + k])
            origin = anchor_world - wp.quat_rotate(rot, anchor)
        link_transform[env, link] = wp.transform(origin, rot)


@per_env
def link_velocities(
    env: int,
    qd: wp.array2d(dtype=float),
    link_parent: wp.array(dtype=int),
    link_dof_start: wp.array(dtype=int),
    link_dof_count: wp.array(dtype=int),
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
    # outputs: world frame, linear velocity of the link origin
    link_linear_velocity: wp.array2d(dtype=wp.vec3),
    link_angular_velocity: wp.array2d(dtype=wp.vec3),
):
    root_rot = wp.transform_get_rotation(link_transform[env, 0])
    link_linear_velocity[env, 0] = wp.vec3(qd[env, 0], qd[env, 1], qd[env, 2])
    link_angular_velocity[env, 0] = wp.quat_rotate(root_rot, wp.vec3(qd[env, 3], qd[env, 4], qd[env, 5]))
    for link in range(1, link_parent.shape[0]):
        parent = link_parent[link]
        parent_origin = wp.transform_get_translation(link_transform[env, parent])
        origin = wp.transform_get_translation(link_transform[env, link])
        parent_angular = link_angular_velocity[env, parent]
        joint_angular = wp.vec3(0.0)
        joint_linear = wp.vec3(0.0)
        start = link_dof_start[link]
        for k in range(link_dof_count[link]):
            rate = dof_axis_world[env, start + k] * qd[env, 6 + start + k]
            joint_angular += rate
            joint_linear += wp.cross(rate, origin - dof_anchor_world[env, start + k])
        link_angular_velocity[env, link] = parent_angular + joint_angular
        carried = point_velocity(link_linear_velocity[env, parent], parent_angular, parent_origin, origin)
        link_linear_velocity[env, link] = carried + joint_linear

"""Semi-implicit Euler, as MuJoCo's integrators: qd⁺ = v_free + G⁻¹Jᵀλ (constraints.py), then positions
from qd⁺; the root quaternion turns by the root-frame angular velocity (mj_integratePos for a free
joint) and is renormalised."""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .dynamics import dof_motion
from .spatial import inertia_times, quat_from_wxyz
from .threads import per_element, per_env


@per_env
def integrate(
    env: int,
    h: float,
    velocity: wp.array2d(dtype=float),
    # in/out
    q: wp.array2d(dtype=float),
    qd: wp.array2d(dtype=float),
):
    for v in range(qd.shape[1]):
        qd[env, v] = velocity[env, v]
    for k in range(3):
        q[env, k] = q[env, k] + h * qd[env, k]
    rot = quat_from_wxyz(q[env, 3], q[env, 4], q[env, 5], q[env, 6])
    omega = wp.vec3(qd[env, 3], qd[env, 4], qd[env, 5])
    speed = wp.length(omega)
    if speed > 0.0:
        rot = wp.normalize(rot * wp.quat_from_axis_angle(omega / speed, speed * h))
    q[env, 3] = rot[3]
    q[env, 4] = rot[0]
    q[env, 5] = rot[1]
    q[env, 6] = rot[2]
    for v in range(6, qd.shape[1]):
        q[env, v + 1] = q[env, v + 1] + h * qd[env, v]


@per_element
def projectile_free_velocity(
    env: int,
    cube: int,
    gravity: wp.vec3,
    h: float,
    projectile_velocity: wp.array2d(dtype=float),
    projectile_active: wp.array2d(dtype=int),
    # output: the cubes' columns (after the character's nv) of the free velocity
    free_velocity: wp.array2d(dtype=float),
):
    """A cube falls freely; its inertia is the same about every axis, so its spin has no gyroscopic term.
    A parked (inactive) cube stays still."""
    column = free_velocity.shape[1] - projectile_velocity.shape[1] + 6 * cube
    active = projectile_active[env, cube] != 0
    for j in range(6):
        value = projectile_velocity[env, 6 * cube + j]
        if j < 3:
            value += h * gravity[j]
        free_velocity[env, column + j] = wp.where(active, value, 0.0)


@per_element
def integrate_projectiles(
    env: int,
    cube: int,
    h: float,
    velocity: wp.array2d(dtype=float),
    projectile_active: wp.array2d(dtype=int),
    # in/out
    projectile_velocity: wp.array2d(dtype=float),
    projectile_transform: wp.array2d(dtype=wp.transform),
):
    """Semi-implicit Euler of a cube from its constrained velocity (world linear, world angular)."""
    if projectile_active[env, cube] == 0:
        return
    column = velocity.shape[1] - projectile_velocity.shape[1] + 6 * cube
    for j in range(6):
        projectile_velocity[env, 6 * cube + j] = velocity[env, column + j]
    linear = wp.vec3(velocity[env, column], velocity[env, column + 1], velocity[env, column + 2])
    omega = wp.vec3(velocity[env, column + 3], velocity[env, column + 4], velocity[env, column + 5])
    frame = projectile_transform[env, cube]
    rot = wp.transform_get_rotation(frame)
    speed = wp.length(omega)
    if speed > 0.0:
        rot = wp.normalize(wp.quat_from_axis_angle(omega / speed, speed * h) * rot)  # world-frame spin turns from the left
    projectile_transform[env, cube] = wp.transform(wp.transform_get_translation(frame) + h * linear, rot)


@per_env
def momentum_target(
    env: int,
    gravity: wp.vec3,
    h: float,
    link_mass: wp.array(dtype=float),
    link_moment: wp.array2d(dtype=wp.vec3),
    link_rot_inertia: wp.array2d(dtype=wp.mat33),
    link_spatial_velocity: wp.array2d(dtype=wp.spatial_vector),
    link_force: wp.array2d(dtype=wp.vec3),
    link_torque: wp.array2d(dtype=wp.vec3),
    # output: (angular momentum about the centre of mass, linear momentum) after this substep
    target_momentum: wp.array(dtype=wp.spatial_vector),
):
    """The system's momentum after this substep as Newton has it: now plus h·(gravity and external link
    wrenches). Joint torques and limit impulses are internal. Angular momentum is kept about the centre
    of mass, where gravity has no moment, so that the COM's own O(h²) position error does not enter."""
    momentum = wp.spatial_vector()
    external = wp.spatial_vector()
    mass = float(0.0)
    moment = wp.vec3(0.0)
    for link in range(link_mass.shape[0]):
        part_mass = link_mass[link]
        part_moment = link_moment[env, link]
        force = link_force[env, link] + part_mass * gravity
        external += wp.spatial_vector(link_torque[env, link] + wp.cross(part_moment / part_mass, force), force)
        momentum += inertia_times(part_mass, part_moment, link_rot_inertia[env, link], link_spatial_velocity[env, link])
        mass += part_mass
        moment += part_moment
    com = moment / mass
    linear = wp.spatial_bottom(momentum) + h * wp.spatial_bottom(external)
    angular = (wp.spatial_top(momentum) - wp.cross(com, wp.spatial_bottom(momentum))
               + h * (wp.spatial_top(external) - wp.cross(com, wp.spatial_bottom(external))))
    target_momentum[env] = wp.spatial_vector(angular, linear)


@per_env
def momentum_projection(
    env: int,
    target_momentum: wp.array(dtype=wp.spatial_vector),
    link_parent: wp.array(dtype=int),
    link_dof_start: wp.array(dtype=int),
    link_dof_count: wp.array(dtype=int),
    link_mass: wp.array(dtype=float),
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
    link_moment: wp.array2d(dtype=wp.vec3),
    link_rot_inertia: wp.array2d(dtype=wp.mat33),
    # scratch and in/out
    link_spatial_velocity: wp.array2d(dtype=wp.spatial_vector),
    qd: wp.array2d(dtype=float),
):
    """Semi-implicit Euler moves H(q) after the velocity update, so the new state's momentum misses
    Newton's by O(h²) per step; at high joint speeds that drift makes a floating character propel
    itself. Add the one rigid motion of the whole body that restores the target momentum: for the error
    e = (e_L, e_P) about the new root origin and c = COM − root origin, Δω = I_com⁻¹ (e_L − c × e_P) and
    Δv_root = e_P / m + c × Δω. Joint rates are untouched."""
    rot = wp.transform_get_rotation(link_transform[env, 0])
    mass = float(0.0)
    moment = wp.vec3(0.0)
    rot_inertia = wp.mat33(0.0)
    actual = wp.spatial_vector()
    for link in range(link_parent.shape[0]):
        if link == 0:
            velocity = wp.spatial_vector(wp.quat_rotate(rot, wp.vec3(qd[env, 3], qd[env, 4], qd[env, 5])), wp.vec3(qd[env, 0], qd[env, 1], qd[env, 2]))
        else:
            velocity = link_spatial_velocity[env, link_parent[link]]
            for k in range(link_dof_count[link]):
                velocity += dof_motion(env, link, k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world) * qd[env, 6 + link_dof_start[link] + k]
        link_spatial_velocity[env, link] = velocity
        actual += inertia_times(link_mass[link], link_moment[env, link], link_rot_inertia[env, link], velocity)
        mass += link_mass[link]
        moment += link_moment[env, link]
        rot_inertia += link_rot_inertia[env, link]
    com = moment / mass
    target = target_momentum[env]
    linear = wp.spatial_bottom(target)
    error_angular = wp.spatial_top(target) + wp.cross(com, linear) - wp.spatial_top(actual)
    error_linear = linear - wp.spatial_bottom(actual)
    inertia_com = rot_inertia - mass * (wp.dot(com, com) * wp.identity(n=3, dtype=float) - wp.outer(com, com))
    spin = wp.inverse(inertia_com) * (error_angular - wp.cross(com, error_linear))
    shift = error_linear / mass + wp.cross(com, spin)
    body_spin = wp.quat_rotate_inv(rot, spin)
    for k in range(3):
        qd[env, k] = qd[env, k] + shift[k]
        qd[env, 3 + k] = qd[env, 3 + k] + body_spin[k]

"""Small math helpers shared by the kernels: MuJoCo's (w, x, y, z) quaternions in generalised
coordinates, Warp's (x, y, z, w) everywhere else."""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile


@wp.func
def quat_from_wxyz(w: float, x: float, y: float, z: float):
    return wp.normalize(wp.quat(x, y, z, w))


@wp.func
def point_velocity(linear: wp.vec3, angular: wp.vec3, origin: wp.vec3, point: wp.vec3):
    """Velocity of `point` on a body whose `origin` moves at `linear` and which spins at `angular`."""
    return linear + wp.cross(angular, point - origin)


# Spatial vectors are (angular, linear) pairs in world axes about one reference point (the root origin):
# motions (ω, velocity of the point at the reference), forces (torque about the reference, force).


@wp.func
def motion_cross(a: wp.spatial_vector, b: wp.spatial_vector):
    """a ×ₘ b: the rate of change of motion b when it is carried along by motion a."""
    aw = wp.spatial_top(a)
    bw = wp.spatial_top(b)
    return wp.spatial_vector(wp.cross(aw, bw), wp.cross(aw, wp.spatial_bottom(b)) + wp.cross(wp.spatial_bottom(a), bw))


@wp.func
def force_cross(v: wp.spatial_vector, f: wp.spatial_vector):
    """v ×* f: the rate of change of force f carried along by motion v."""
    w = wp.spatial_top(v)
    force = wp.spatial_bottom(f)
    return wp.spatial_vector(wp.cross(w, wp.spatial_top(f)) + wp.cross(wp.spatial_bottom(v), force), wp.cross(w, force))


@wp.func
def inertia_times(mass: float, moment: wp.vec3, rot_inertia: wp.mat33, v: wp.spatial_vector):
    """Spatial inertia (mass, first moment m·c, rotational inertia about the reference) times motion v:
    the momentum (I ω + h × v, m v − h × ω)."""
    w = wp.spatial_top(v)
    linear = wp.spatial_bottom(v)
    return wp.spatial_vector(rot_inertia * w + wp.cross(moment, linear), mass * linear - wp.cross(moment, w))


@wp.func
def hinge_motion(axis: wp.vec3, anchor: wp.vec3):
    """Unit motion of a rotation about `axis` through `anchor` (relative to the reference point)."""
    return wp.spatial_vector(axis, wp.cross(anchor, axis))


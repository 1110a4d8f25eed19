"""Contact rows of the constraint solve (constraints.py: rows, softness, A and PGS): for each collision
slot in contact or about to be (contacts.py finds the slots), a normal row and two friction rows with their
Jacobians over the character's DOFs and the cubes' velocities; after the solve, the impulses kept as the
next substep's warm start and those external to the character added to its momentum target.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .dynamics import dof_motion
from .threads import per_env


@wp.func
def add_point_jacobian(
    env: int,
    row: int,
    link: int,
    point: wp.vec3,
    direction: wp.vec3,
    sign: float,
    link_parent: wp.array(dtype=int),
    link_dof_start: wp.array(dtype=int),
    link_dof_count: wp.array(dtype=int),
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
    row_jacobian: wp.array3d(dtype=float),
):
    """row += sign · directionᵀ J_p: the velocity of a point fixed to `link`, along `direction`."""
    arm = wp.cross(point - wp.transform_get_translation(link_transform[env, 0]), direction)
    current = link
    while current > 0:
        for k in range(link_dof_count[current]):
            motion = dof_motion(env, current, k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
            column = 6 + link_dof_start[current] + k
            row_jacobian[env, row, column] += sign * (wp.dot(direction, wp.spatial_bottom(motion)) + wp.dot(arm, wp.spatial_top(motion)))
        current = link_parent[current]
    for k in range(6):
        motion = dof_motion(env, 0, k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
        row_jacobian[env, row, k] += sign * (wp.dot(direction, wp.spatial_bottom(motion)) + wp.dot(arm, wp.spatial_top(motion)))


@wp.func
def add_body_jacobian(
    env: int,
    row: int,
    body: int,
    point: wp.vec3,
    direction: wp.vec3,
    sign: float,
    link_parent: wp.array(dtype=int),
    link_dof_start: wp.array(dtype=int),
    link_dof_count: wp.array(dtype=int),
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
    projectile_transform: wp.array2d(dtype=wp.transform),
    row_jacobian: wp.array3d(dtype=float),
):
    """As add_point_jacobian for a link or a cube; a cube's columns are (linear, angular) world velocity."""
    num_links = link_parent.shape[0]
    if body < num_links:
        add_point_jacobian(env, row, body, point, direction, sign, link_parent, link_dof_start, link_dof_count, link_transform,
                           dof_anchor_world, dof_axis_world, row_jacobian)
    else:
        cube = body - num_links
        column = row_jacobian.shape[2] - 6 * (projectile_transform.shape[1] - cube)
        arm = wp.cross(point - wp.transform_get_translation(projectile_transform[env, cube]), direction)
        for k in range(3):
            row_jacobian[env, row, column + k] += sign * direction[k]
            row_jacobian[env, row, column + 3 + k] += sign * arm[k]


@wp.func
def row_dot(jacobian: wp.array2d(dtype=float), row: int, velocity: wp.array(dtype=float), first_column: int):
    """J_row · velocity over the columns first_column .. first_column + len(velocity)."""
    value = float(0.0)
    for j in range(velocity.shape[0]):
        value += jacobian[row, first_column + j] * velocity[j]
    return value


@wp.func
def tangent_basis(normal: wp.vec3):
    other = wp.vec3(1.0, 0.0, 0.0)
    if wp.abs(normal[0]) > 0.8:
        other = wp.vec3(0.0, 1.0, 0.0)
    first = wp.normalize(wp.cross(normal, other))
    return first, wp.cross(normal, first)


@wp.func
def contact_jacobian(
    env: int,
    row: int,
    slot: int,
    direction: wp.vec3,
    body_a: wp.array(dtype=int),
    body_b: wp.array(dtype=int),
    slot_point_a: wp.array2d(dtype=wp.vec3),
    slot_point_b: wp.array2d(dtype=wp.vec3),
    link_parent: wp.array(dtype=int),
    link_dof_start: wp.array(dtype=int),
    link_dof_count: wp.array(dtype=int),
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
    projectile_transform: wp.array2d(dtype=wp.transform),
    row_jacobian: wp.array3d(dtype=float),
):
    """The row of a slot along `direction`: the velocity of its point on a minus that of its point on b."""
    for j in range(row_jacobian.shape[2]):
        row_jacobian[env, row, j] = 0.0
    add_body_jacobian(env, row, body_a[slot], slot_point_a[env, slot], direction, 1.0, link_parent, link_dof_start, link_dof_count,
                      link_transform, dof_anchor_world, dof_axis_world, projectile_transform, row_jacobian)
    if body_b[slot] >= 0:
        add_body_jacobian(env, row, body_b[slot], slot_point_b[env, slot], direction, -1.0, link_parent, link_dof_start,
                          link_dof_count, link_transform, dof_anchor_world, dof_axis_world, projectile_transform, row_jacobian)


@wp.func
def point_bias_acceleration(
    env: int,
    body: int,
    point: wp.vec3,
    gravity: wp.vec3,
    link_transform: wp.array2d(dtype=wp.transform),
    link_spatial_velocity: wp.array2d(dtype=wp.spatial_vector),
    link_bias_acceleration: wp.array2d(dtype=wp.spatial_vector),
    projectile_transform: wp.array2d(dtype=wp.transform),
    projectile_velocity: wp.array2d(dtype=float),
):
    """Acceleration of a point fixed to a link or a cube at zero generalised acceleration, gravity left
    out: the velocity-product part J̇ qd that bends the point's path within a step of constant velocity."""
    num_links = link_transform.shape[1]
    if body < num_links:
        velocity = link_spatial_velocity[env, body]
        acceleration = link_bias_acceleration[env, body]
        arm = point - wp.transform_get_translation(link_transform[env, 0])  # spatial vectors are about the root origin
        omega = wp.spatial_top(velocity)
        moving = wp.spatial_bottom(velocity) + wp.cross(omega, arm)
        # The RNEA carries gravity as an upward acceleration of the base (dynamics.bias_forces): take it back out.
        return wp.spatial_bottom(acceleration) + wp.cross(wp.spatial_top(acceleration), arm) + wp.cross(omega, moving) + gravity
    cube = body - num_links
    omega = wp.vec3(projectile_velocity[env, 6 * cube + 3], projectile_velocity[env, 6 * cube + 4], projectile_velocity[env, 6 * cube + 5])
    return wp.cross(omega, wp.cross(omega, point - wp.transform_get_translation(projectile_transform[env, cube])))


@per_env
def contact_rows(
    env: int,
    qd: wp.array2d(dtype=float),
    projectile_velocity: wp.array2d(dtype=float),
    free_velocity: wp.array2d(dtype=float),
    body_a: wp.array(dtype=int),
    body_b: wp.array(dtype=int),
    slot_point_a: wp.array2d(dtype=wp.vec3),
    slot_point_b: wp.array2d(dtype=wp.vec3),
    slot_normal: wp.array2d(dtype=wp.vec3),
    slot_distance: wp.array2d(dtype=float),
    link_parent: wp.array(dtype=int),
    link_dof_start: wp.array(dtype=int),
    link_dof_count: wp.array(dtype=int),
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
    projectile_transform: wp.array2d(dtype=wp.transform),
    link_spatial_velocity: wp.array2d(dtype=wp.spatial_vector),
    link_bias_acceleration: wp.array2d(dtype=wp.spatial_vector),
    gravity: wp.vec3,
    margin: float,
    reach: float,
    h: float,
    time_constant: float,
    damping_ratio: float,
    impedance: float,
    num_dof_rows: int,
    slot_impulse: wp.array2d(dtype=wp.vec3),
    # outputs: contact rows num_dof_rows + 3k (normal), +1, +2 (friction) for the k-th slot in contact
    contact_slot: wp.array2d(dtype=int),
    contact_count: wp.array(dtype=int),
    row_jacobian: wp.array3d(dtype=float),
    row_active: wp.array2d(dtype=int),
    row_reference_velocity: wp.array2d(dtype=float),
    row_impedance: wp.array2d(dtype=float),
    row_impulse: wp.array2d(dtype=float),
    contact_overflow: wp.array(dtype=int),
):
    """Compact into rows, up to the row capacity, the slots that penetrate, are within `margin`, or would
    come within it during this step at their free velocity (a fast hand or cube crosses the margin in one
    step; candidates are the slots within `reach`). A slot that stays in contact keeps its last impulses
    as the warm start. Candidates met with the rows full are dropped, speculative ones first, and added to
    contact_overflow (a running count per env, cleared by its reader)."""
    capacity = contact_slot.shape[1]
    nv = qd.shape[1]
    b = 2.0 / (impedance * time_constant)
    k = 1.0 / (impedance * impedance * time_constant * time_constant * damping_ratio * damping_ratio)
    count = int(0)
    dropped = int(0)
    # Penetrating slots first, then the speculative ones, so that a full row budget drops the latter.
    for phase in range(2):
        for slot in range(body_a.shape[0]):
            distance = slot_distance[env, slot]
            wanted = (phase == 0 and distance < 0.0) or (phase == 1 and distance >= 0.0 and distance < reach)
            if wanted and count >= capacity:
                dropped += 1
            elif wanted:
                first = num_dof_rows + 3 * count
                jacobian_row = 3 * count  # row_jacobian holds the contact rows only
                normal = slot_normal[env, slot]
                contact_jacobian(env, jacobian_row, slot, normal, body_a, body_b, slot_point_a, slot_point_b, link_parent, link_dof_start,
                                 link_dof_count, link_transform, dof_anchor_world, dof_axis_world, projectile_transform,
                                 row_jacobian)
                # A point on a limb swinging at tens of rad/s follows an arc, not its tangent: within one step its
                # distance changes by h·J v + ½h²·n·J̇qd, and the second term (mm per substep) would go unseen.
                bending = wp.dot(normal, point_bias_acceleration(env, body_a[slot], slot_point_a[env, slot], gravity, link_transform,
                                                                 link_spatial_velocity, link_bias_acceleration, projectile_transform,
                                                                 projectile_velocity))
                if body_b[slot] >= 0:
                    bending -= wp.dot(normal, point_bias_acceleration(env, body_b[slot], slot_point_b[env, slot], gravity,
                                                                      link_transform, link_spatial_velocity, link_bias_acceleration,
                                                                      projectile_transform, projectile_velocity))
                bend = 0.5 * h * wp.min(bending, 0.0)  # only arcs curving in: one curving out never loosens a row
                predicted = distance + h * (row_dot(row_jacobian[env], jacobian_row, free_velocity[env], 0) + bend)
                if distance < margin or predicted < margin:
                    t1, t2 = tangent_basis(normal)
                    for r in range(1, 3):
                        contact_jacobian(env, jacobian_row + r, slot, wp.where(r == 1, t1, t2), body_a, body_b, slot_point_a,
                                         slot_point_b, link_parent, link_dof_start, link_dof_count, link_transform,
                                         dof_anchor_world, dof_axis_world, projectile_transform, row_jacobian)
                    normal_velocity = row_dot(row_jacobian[env], jacobian_row, qd[env], 0) + row_dot(
                        row_jacobian[env], jacobian_row, projectile_velocity[env], nv)
                    # MuJoCo-style soft contact when penetrating; speculative (no crossing within the step) otherwise.
                    reference = -distance / h - bend
                    if distance < 0.0:
                        reference = (1.0 - h * b) * normal_velocity - h * k * impedance * distance - bend
                    row_reference_velocity[env, first] = reference
                    row_reference_velocity[env, first + 1] = 0.0
                    row_reference_velocity[env, first + 2] = 0.0
                    warm = slot_impulse[env, slot]
                    for r in range(3):
                        row_active[env, first + r] = 1
                        row_impedance[env, first + r] = impedance
                        row_impulse[env, first + r] = warm[r]
                    contact_slot[env, count] = slot
                    count += 1
    for c in range(count, capacity):
        for r in range(3):
            row_active[env, num_dof_rows + 3 * c + r] = 0
            row_impulse[env, num_dof_rows + 3 * c + r] = 0.0
        contact_slot[env, c] = -1
    contact_count[env] = count
    if dropped > 0:
        contact_overflow[env] = contact_overflow[env] + dropped


@per_env
def store_contact_impulses(
    env: int,
    contact_slot: wp.array2d(dtype=int),
    contact_count: wp.array(dtype=int),
    row_impulse: wp.array2d(dtype=float),
    num_dof_rows: int,
    # output: per slot, the impulses of its rows (zero for slots out of contact)
    slot_impulse: wp.array2d(dtype=wp.vec3),
):
    for slot in range(slot_impulse.shape[1]):
        slot_impulse[env, slot] = wp.vec3(0.0)
    for c in range(contact_count[env]):
        first = num_dof_rows + 3 * c
        slot_impulse[env, contact_slot[env, c]] = wp.vec3(row_impulse[env, first], row_impulse[env, first + 1], row_impulse[env, first + 2])


@per_env
def external_contact_momentum(
    env: int,
    contact_slot: wp.array2d(dtype=int),
    contact_count: wp.array(dtype=int),
    row_impulse: wp.array2d(dtype=float),
    num_dof_rows: int,
    body_a: wp.array(dtype=int),
    body_b: wp.array(dtype=int),
    slot_point_a: wp.array2d(dtype=wp.vec3),
    slot_point_b: wp.array2d(dtype=wp.vec3),
    slot_normal: wp.array2d(dtype=wp.vec3),
    link_mass: wp.array(dtype=float),
    link_moment: wp.array2d(dtype=wp.vec3),
    link_transform: wp.array2d(dtype=wp.transform),
    # in/out: (angular momentum about the centre of mass, linear momentum) after this substep
    target_momentum: wp.array(dtype=wp.spatial_vector),
):
    """Impulses from the terrain and the cubes are external to the character: add them to the momentum
    its substep must end with. (Self-contact impulses come in equal and opposite pairs and cancel.)"""
    num_links = link_mass.shape[0]
    mass = float(0.0)
    moment = wp.vec3(0.0)
    for link in range(num_links):
        mass += link_mass[link]
        moment += link_moment[env, link]
    com = moment / mass + wp.transform_get_translation(link_transform[env, 0])  # link moments are about the root origin
    linear = wp.vec3(0.0)
    angular = wp.vec3(0.0)
    for c in range(contact_count[env]):
        slot = contact_slot[env, c]
        a = body_a[slot]
        b = body_b[slot]
        on_character_a = a < num_links
        on_character_b = b >= 0 and b < num_links
        if on_character_a != on_character_b:
            first = num_dof_rows + 3 * c
            normal = slot_normal[env, slot]
            t1, t2 = tangent_basis(normal)
            impulse = normal * row_impulse[env, first] + t1 * row_impulse[env, first + 1] + t2 * row_impulse[env, first + 2]
            point = slot_point_a[env, slot]
            if on_character_b:  # the character is body b: it takes the opposite impulse
                impulse = -impulse
                point = slot_point_b[env, slot]
            linear += impulse
            angular += wp.cross(point - com, impulse)
    target_momentum[env] = target_momentum[env] + wp.spatial_vector(angular, linear)

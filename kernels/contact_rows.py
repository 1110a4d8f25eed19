"""Contact rows of the constraint solve (constraints.py: rows, softness, A and PGS): for each collision
slot in contact or about to be (contacts.py finds the slots; contact_candidates, then contact_compaction gives
them rows), a normal row and two friction rows with their Jacobians over the character's DOFs and the cubes'
velocities (contact_rows); after the solve, the impulses kept as the
next substep's warm start and those external to the character added to its momentum target.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .constraints import ROW_LANES
from .dynamics import dof_motion
from .threads import per_env, per_lane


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


@wp.func
def body_velocity_along(
    env: int,
    body: int,
    point: wp.vec3,
    direction: wp.vec3,
    link_parent: wp.array(dtype=int),
    link_dof_start: wp.array(dtype=int),
    link_dof_count: wp.array(dtype=int),
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
    projectile_transform: wp.array2d(dtype=wp.transform),
    velocity: wp.array2d(dtype=float),
):
    """directionᵀ J_p v of a point fixed to a link or a cube: add_body_jacobian's row times `velocity` (the
    character's columns, then the cubes'), without writing the row."""
    num_links = link_parent.shape[0]
    value = float(0.0)
    if body < num_links:
        arm = wp.cross(point - wp.transform_get_translation(link_transform[env, 0]), direction)
        current = body
        while current > 0:
            for k in range(link_dof_count[current]):
                motion = dof_motion(env, current, k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
                along = wp.dot(direction, wp.spatial_bottom(motion)) + wp.dot(arm, wp.spatial_top(motion))
                value += along * velocity[env, 6 + link_dof_start[current] + k]
            current = link_parent[current]
        for k in range(6):
            motion = dof_motion(env, 0, k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
            value += (wp.dot(direction, wp.spatial_bottom(motion)) + wp.dot(arm, wp.spatial_top(motion))) * velocity[env, k]
        return value
    cube = body - num_links
    column = velocity.shape[1] - 6 * (projectile_transform.shape[1] - cube)
    arm = wp.cross(point - wp.transform_get_translation(projectile_transform[env, cube]), direction)
    for k in range(3):
        value += direction[k] * velocity[env, column + k] + arm[k] * velocity[env, column + 3 + k]
    return value


@wp.func
def slot_bend(
    env: int,
    slot: int,
    h: float,
    gravity: wp.vec3,
    body_a: wp.array(dtype=int),
    body_b: wp.array(dtype=int),
    slot_point_a: wp.array2d(dtype=wp.vec3),
    slot_point_b: wp.array2d(dtype=wp.vec3),
    slot_normal: wp.array2d(dtype=wp.vec3),
    link_transform: wp.array2d(dtype=wp.transform),
    link_spatial_velocity: wp.array2d(dtype=wp.spatial_vector),
    link_bias_acceleration: wp.array2d(dtype=wp.spatial_vector),
    projectile_transform: wp.array2d(dtype=wp.transform),
    projectile_velocity: wp.array2d(dtype=float),
):
    """½h·n·J̇qd of a slot, arcs curving in only: a point on a limb swinging at tens of rad/s follows an arc, not
    its tangent, and within one step its distance changes by h·J v + ½h²·n·J̇qd, whose second term (mm per
    substep) would go unseen; one curving out never loosens a row."""
    normal = slot_normal[env, slot]
    bending = wp.dot(normal, point_bias_acceleration(env, body_a[slot], slot_point_a[env, slot], gravity, link_transform,
                                                     link_spatial_velocity, link_bias_acceleration, projectile_transform,
                                                     projectile_velocity))
    if body_b[slot] >= 0:
        bending -= wp.dot(normal, point_bias_acceleration(env, body_b[slot], slot_point_b[env, slot], gravity, link_transform,
                                                          link_spatial_velocity, link_bias_acceleration, projectile_transform,
                                                          projectile_velocity))
    return 0.5 * h * wp.min(bending, 0.0)


@per_lane(ROW_LANES)
def contact_candidates(
    env: int,
    lane: int,
    lanes: int,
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
    # output: per slot 1 penetrating, 2 within the margin or coming within it during this step at its free velocity
    # (a fast hand or cube crosses the margin in one step; candidates are the slots within `reach`), else 0
    slot_candidate: wp.array2d(dtype=int),
):
    """Which slots want contact rows; lanes over the slots."""
    for slot in range(lane, body_a.shape[0], lanes):
        distance = slot_distance[env, slot]
        candidate = int(0)
        if distance < 0.0:
            candidate = 1
        elif distance < margin:
            candidate = 2
        elif distance < reach:
            normal = slot_normal[env, slot]
            approach = body_velocity_along(env, body_a[slot], slot_point_a[env, slot], normal, link_parent, link_dof_start,
                                           link_dof_count, link_transform, dof_anchor_world, dof_axis_world,
                                           projectile_transform, free_velocity)
            if body_b[slot] >= 0:
                approach -= body_velocity_along(env, body_b[slot], slot_point_b[env, slot], normal, link_parent, link_dof_start,
                                                link_dof_count, link_transform, dof_anchor_world, dof_axis_world,
                                                projectile_transform, free_velocity)
            bend = slot_bend(env, slot, h, gravity, body_a, body_b, slot_point_a, slot_point_b, slot_normal, link_transform,
                             link_spatial_velocity, link_bias_acceleration, projectile_transform, projectile_velocity)
            if distance + h * (approach + bend) < margin:
                candidate = 2
        slot_candidate[env, slot] = candidate


@per_env
def contact_compaction(
    env: int,
    slot_candidate: wp.array2d(dtype=int),
    num_dof_rows: int,
    # outputs: the k-th contact's slot, the count; the rows past it cleared
    contact_slot: wp.array2d(dtype=int),
    contact_count: wp.array(dtype=int),
    row_active: wp.array2d(dtype=int),
    row_impulse: wp.array2d(dtype=float),
    contact_overflow: wp.array(dtype=int),
):
    """The candidates in slot order, penetrating ones first, up to the row capacity: those met with the rows full are
    dropped, speculative ones first, and added to contact_overflow (a running count per env, cleared by its reader)."""
    capacity = contact_slot.shape[1]
    count = int(0)
    dropped = int(0)
    for phase in range(1, 3):
        for slot in range(slot_candidate.shape[1]):
            if slot_candidate[env, slot] == phase:
                if count < capacity:
                    contact_slot[env, count] = slot
                    count += 1
                else:
                    dropped += 1
    for c in range(count, capacity):
        for r in range(3):
            row_active[env, num_dof_rows + 3 * c + r] = 0
            row_impulse[env, num_dof_rows + 3 * c + r] = 0.0
        contact_slot[env, c] = -1
    contact_count[env] = count
    if dropped > 0:
        contact_overflow[env] = contact_overflow[env] + dropped


@per_lane(ROW_LANES)
def contact_rows(
    env: int,
    lane: int,
    lanes: int,
    qd: wp.array2d(dtype=float),
    projectile_velocity: wp.array2d(dtype=float),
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
    h: float,
    time_constant: float,
    damping_ratio: float,
    impedance: float,
    num_dof_rows: int,
    slot_impulse: wp.array2d(dtype=wp.vec3),
    contact_slot: wp.array2d(dtype=int),
    contact_count: wp.array(dtype=int),
    # outputs: contact rows num_dof_rows + 3k (normal), +1, +2 (friction) for the k-th contact
    row_jacobian: wp.array3d(dtype=float),
    row_active: wp.array2d(dtype=int),
    row_reference_velocity: wp.array2d(dtype=float),
    row_impedance: wp.array2d(dtype=float),
    row_impulse: wp.array2d(dtype=float),
):
    """The rows of each contact of contact_compaction: Jacobians, reference velocities, and the slot's last
    impulses as the warm start (a slot that stays in contact keeps them); lanes over the contacts."""
    nv = qd.shape[1]
    b = 2.0 / (impedance * time_constant)
    k = 1.0 / (impedance * impedance * time_constant * time_constant * damping_ratio * damping_ratio)
    for c in range(lane, contact_count[env], lanes):
        slot = contact_slot[env, c]
        first = num_dof_rows + 3 * c
        jacobian_row = 3 * c  # row_jacobian holds the contact rows only
        normal = slot_normal[env, slot]
        t1, t2 = tangent_basis(normal)
        for r in range(3):
            direction = normal
            if r == 1:
                direction = t1
            elif r == 2:
                direction = t2
            contact_jacobian(env, jacobian_row + r, slot, direction, body_a, body_b, slot_point_a, slot_point_b, link_parent,
                             link_dof_start, link_dof_count, link_transform, dof_anchor_world, dof_axis_world,
                             projectile_transform, row_jacobian)
        normal_velocity = row_dot(row_jacobian[env], jacobian_row, qd[env], 0) + row_dot(
            row_jacobian[env], jacobian_row, projectile_velocity[env], nv)
        bend = slot_bend(env, slot, h, gravity, body_a, body_b, slot_point_a, slot_point_b, slot_normal, link_transform,
                         link_spatial_velocity, link_bias_acceleration, projectile_transform, projectile_velocity)
        # MuJoCo-style soft contact when penetrating; speculative (no crossing within the step) otherwise.
        distance = slot_distance[env, slot]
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

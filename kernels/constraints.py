"""Soft one-sided constraints on velocities, solved by projected Gauss–Seidel (PGS) in the metric of the
step matrix G = H~ + θh ∂C/∂qd (dynamics.py), so that impulses see the stable-PD servos
(mujoco #3443) and the velocity update they are applied with.

A row r has a Jacobian J_r over the nv generalised velocities, a reference velocity v_ref and an
impedance d ∈ (0, 1). With v⁺ = v_free + G⁻¹ Jᵀ λ, A = J G⁻¹ Jᵀ and the regulariser
R_r = (1 − d)/d · A_rr (MuJoCo's solimp), the active rows solve
    u = J v⁺ + R λ − v_ref ≥ 0  ⊥  λ ≥ 0.
Softness is MuJoCo's solref (time constant τ_c, damping ratio ζ) with a constant impedance:
B = 2/(d τ_c), K = 1/(d² τ_c² ζ²); a row penetrated by r < 0 wants J v⁺ ≥ (1 − hB) J v − h K d r (MuJoCo's
reference acceleration −B J v − K d r, times h). A row not yet reached (r ≥ 0) is speculative: it only
forbids crossing within this step, J v⁺ ≥ −r / h.

Joint limits are rows with J = ±e_i (box limits on each Euler angle), so A_rr = (G⁻¹)_ii. The servo's
implicit stiffness h²·kp sits in G, so the limit's stiffness relative to the servo is at least
(h/(ζ τ_c))² d²/(1 − d): with τ_c = 2h, ζ = 1, d = 0.99 about 24·kp, which bounds the static violation
of a servo driving Δ past a limit by Δ/25.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .dynamics import dof_motion, lu_solve

LIMIT_MARGIN = wp.constant(0.01)  # rad: rows within this of their limit after the free step join the solve


@wp.kernel
def joint_limit_rows(
    q: wp.array2d(dtype=float),
    qd: wp.array2d(dtype=float),
    velocity: wp.array2d(dtype=float),
    refine: int,
    dof_lower: wp.array(dtype=float),
    dof_upper: wp.array(dtype=float),
    h: float,
    time_constant: float,
    damping_ratio: float,
    impedance: float,
    # outputs: rows 0 .. num_dofs − 1, one per DOF, for the limit it is at or heading for
    limit_side: wp.array2d(dtype=int),
    row_active: wp.array2d(dtype=int),
    row_reference_velocity: wp.array2d(dtype=float),
    row_impedance: wp.array2d(dtype=float),
    row_impulse: wp.array2d(dtype=float),
):
    """Rows for the joints whose `velocity` (the predicted end-of-step one) takes them to or past a limit.
    A first pass (refine = 0) predicts with the free velocity; a second one (refine = 1) with the velocity
    after the first solve, keeping the rows already active: the impulses of coupled rows can carry a
    joint that was not heading for a limit across it."""
    env = wp.tid()
    b = 2.0 / (impedance * time_constant)
    k = 1.0 / (impedance * impedance * time_constant * time_constant * damping_ratio * damping_ratio)
    for i in range(dof_lower.shape[0]):
        column = 6 + i
        if refine != 0 and row_active[env, i] != 0:
            continue
        angle = q[env, 7 + i]
        # The row guards the limit the joint is at or heading for: at 50 rad/s a 10° range is crossed in one step.
        predicted = angle + h * velocity[env, column]
        side = int(0)
        gap = float(0.0)
        if angle < dof_lower[i] or predicted < dof_lower[i] + LIMIT_MARGIN:
            side = 1
            gap = angle - dof_lower[i]
        elif angle > dof_upper[i] or predicted > dof_upper[i] - LIMIT_MARGIN:
            side = -1
            gap = dof_upper[i] - angle
        sign = float(side)
        if side == 0 or side != limit_side[env, i]:
            row_impulse[env, i] = 0.0  # warm start only a row that stays on the same limit
        reference = -gap / h
        if gap < 0.0:
            reference = (1.0 - h * b) * sign * qd[env, column] - h * k * impedance * gap
        limit_side[env, i] = side  # the row's Jacobian is side · e_column: kept as the side, not as a dense row
        row_active[env, i] = wp.where(side != 0, 1, 0)
        row_reference_velocity[env, i] = reference
        row_impedance[env, i] = impedance


@wp.kernel
def clear_warm_start(
    reset: wp.array(dtype=int),
    # outputs
    limit_side: wp.array2d(dtype=int),
    row_impulse: wp.array2d(dtype=float),
):
    """Rows of envs given a new state start from zero impulse and no limit side."""
    env, r = wp.tid()
    if reset[env] != 0:
        row_impulse[env, r] = 0.0
        if r < limit_side.shape[1]:
            limit_side[env, r] = 0


@wp.func
def projectile_inverse_inertia(mass: float, size: float, column: int):
    """A cube's inverse mass (columns 0-2) or inverse moment of inertia m s²/6 (3-5, the same about every axis)."""
    if column < 3:
        return 1.0 / mass
    return 6.0 / (mass * size * size)


@wp.func
def row_times(
    env: int,
    r: int,
    num_limit_rows: int,
    limit_side: wp.array2d(dtype=int),
    row_jacobian: wp.array3d(dtype=float),
    x: wp.array3d(dtype=float),
    column: int,
):
    """J_r · x[:, column]: a limit row is ±e_(6+r), a contact row a dense row of row_jacobian."""
    if r < num_limit_rows:
        return float(limit_side[env, r]) * x[env, 6 + r, column]
    value = float(0.0)
    for i in range(row_jacobian.shape[2]):
        value += row_jacobian[env, r - num_limit_rows, i] * x[env, i, column]
    return value


@wp.func
def add_row(
    env: int,
    r: int,
    scale: float,
    num_limit_rows: int,
    limit_side: wp.array2d(dtype=int),
    row_jacobian: wp.array3d(dtype=float),
    x: wp.array3d(dtype=float),
):
    """x[:, 0] += scale · J_rᵀ."""
    if r < num_limit_rows:
        x[env, 6 + r, 0] = x[env, 6 + r, 0] + scale * float(limit_side[env, r])
    else:
        for i in range(row_jacobian.shape[2]):
            x[env, i, 0] = x[env, i, 0] + scale * row_jacobian[env, r - num_limit_rows, i]


@wp.func
def inverse_mass_solve(
    env: int,
    factor: wp.array3d(dtype=float),
    dof_parent: wp.array(dtype=int),
    projectile_mass: wp.array2d(dtype=float),
    projectile_size: wp.array2d(dtype=float),
    x: wp.array3d(dtype=float),
):
    """x[:, 0] ← blockdiag(G, cubes' mass matrices)⁻¹ x[:, 0]: the character's columns by the LU of G,
    the cubes' (which follow its nv) by their inverse masses."""
    nv = factor.shape[1]
    lu_solve(factor[env], dof_parent, x[env], 0)
    for i in range(nv, x.shape[1]):
        cube = (i - nv) // 6
        x[env, i, 0] = x[env, i, 0] * projectile_inverse_inertia(projectile_mass[env, cube], projectile_size[env, cube], (i - nv) % 6)


@wp.kernel
def constraint_response(
    dof_parent: wp.array(dtype=int),
    factor: wp.array3d(dtype=float),
    free_velocity: wp.array3d(dtype=float),
    limit_side: wp.array2d(dtype=int),
    row_jacobian: wp.array3d(dtype=float),
    row_active: wp.array2d(dtype=int),
    row_reference_velocity: wp.array2d(dtype=float),
    projectile_mass: wp.array2d(dtype=float),
    projectile_size: wp.array2d(dtype=float),
    num_limit_rows: int,
    # scratch and outputs, over the active rows only, in the order gathered
    response: wp.array3d(dtype=float),
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    row_bias: wp.array2d(dtype=float),
    delassus: wp.array2d(dtype=float),
):
    """Gathers the active rows (row_index[:row_count]) and builds, for those only, their biases
    J v_free − v_ref and the Delassus matrix A = J G⁻¹ Jᵀ, packed n × n (A[a, c] at a·n + c), one response
    column G⁻¹ J_cᵀ at a time in `response` (a (num_envs, columns, 1) scratch)."""
    env = wp.tid()
    n = int(0)
    for r in range(row_active.shape[1]):
        if row_active[env, r] != 0:
            row_index[env, n] = r
            n += 1
    row_count[env] = n
    for c in range(n):
        r = row_index[env, c]
        row_bias[env, c] = row_times(env, r, num_limit_rows, limit_side, row_jacobian, free_velocity, 0) - row_reference_velocity[env, r]
        for i in range(response.shape[1]):
            response[env, i, 0] = 0.0
        add_row(env, r, 1.0, num_limit_rows, limit_side, row_jacobian, response)
        inverse_mass_solve(env, factor, dof_parent, projectile_mass, projectile_size, response)
        for a in range(n):
            delassus[env, a * n + c] = row_times(env, row_index[env, a], num_limit_rows, limit_side, row_jacobian, response, 0)


@wp.kernel
def constrained_velocity(
    dof_parent: wp.array(dtype=int),
    factor: wp.array3d(dtype=float),
    free_velocity: wp.array2d(dtype=float),
    limit_side: wp.array2d(dtype=int),
    row_jacobian: wp.array3d(dtype=float),
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    row_impulse: wp.array2d(dtype=float),
    projectile_mass: wp.array2d(dtype=float),
    projectile_size: wp.array2d(dtype=float),
    num_limit_rows: int,
    # output: the (num_envs, columns, 1) view of the velocity
    velocity: wp.array3d(dtype=float),
):
    """v⁺ = v_free + G⁻¹ (Jᵀ λ): one solve of the summed impulses, not one per row."""
    env = wp.tid()
    for i in range(velocity.shape[1]):
        velocity[env, i, 0] = 0.0
    for a in range(row_count[env]):
        r = row_index[env, a]
        add_row(env, r, row_impulse[env, r], num_limit_rows, limit_side, row_jacobian, velocity)
    inverse_mass_solve(env, factor, dof_parent, projectile_mass, projectile_size, velocity)
    for i in range(velocity.shape[1]):
        velocity[env, i, 0] = velocity[env, i, 0] + free_velocity[env, i]


@wp.kernel
def projected_gauss_seidel(
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    row_bias: wp.array2d(dtype=float),
    row_impedance: wp.array2d(dtype=float),
    delassus: wp.array2d(dtype=float),
    iterations: int,
    num_limit_rows: int,
    friction: float,
    # in/out: the warm start on entry
    row_impulse: wp.array2d(dtype=float),
):
    """Gauss–Seidel sweeps over the active rows (gathered by constraint_response). Limit impulses are
    projected onto λ ≥ 0; a contact's normal impulse onto λ_n ≥ 0 and then its two friction impulses onto
    the disk |λ_t| ≤ μ λ_n (Coulomb)."""
    env = wp.tid()
    n = row_count[env]
    for iteration in range(iterations):
        for a in range(n):
            r = row_index[env, a]
            diagonal = delassus[env, a * n + a]
            impedance = row_impedance[env, r]
            regulariser = (1.0 - impedance) / impedance * diagonal
            impulse = row_impulse[env, r]
            residual = row_bias[env, a] + regulariser * impulse
            for c in range(n):
                residual += delassus[env, a * n + c] * row_impulse[env, row_index[env, c]]
            updated = impulse - residual / (diagonal + regulariser)
            slot = (r - num_limit_rows) % 3
            if r < num_limit_rows:
                row_impulse[env, r] = wp.max(updated, 0.0)
            elif slot == 0:
                # Where friction levers a limb out of the ground (μ|A_nt| > A_nn), sweeps alternate between
                # pressed (friction at μλ_n) and slack (λ_n = 0, friction 0) and stop in either. In the last
                # sweep the normal keeps at least the |λ_t|/μ its friction needs: both phases end pressed.
                lowest = float(0.0)
                if iteration == iterations - 1 and friction > 0.0:
                    lowest = wp.length(wp.vec2(row_impulse[env, r + 1], row_impulse[env, r + 2])) / friction
                row_impulse[env, r] = wp.max(updated, lowest)
            else:
                normal = r - slot
                bound = friction * row_impulse[env, normal]
                row_impulse[env, r] = wp.clamp(updated, -bound, bound)
                if slot == 2:
                    tangent = wp.vec2(row_impulse[env, r - 1], row_impulse[env, r])
                    size = wp.length(tangent)
                    if size > bound and size > 0.0:
                        row_impulse[env, r - 1] = tangent[0] * bound / size
                        row_impulse[env, r] = tangent[1] * bound / size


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


@wp.kernel
def contact_rows(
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
    num_limit_rows: int,
    slot_impulse: wp.array2d(dtype=wp.vec3),
    # outputs: contact rows num_limit_rows + 3k (normal), +1, +2 (friction) for the k-th slot in contact
    contact_slot: wp.array2d(dtype=int),
    contact_count: wp.array(dtype=int),
    row_jacobian: wp.array3d(dtype=float),
    row_active: wp.array2d(dtype=int),
    row_reference_velocity: wp.array2d(dtype=float),
    row_impedance: wp.array2d(dtype=float),
    row_impulse: wp.array2d(dtype=float),
):
    """Compact into rows, up to the row capacity, the slots that penetrate, are within `margin`, or would
    come within it during this step at their free velocity (a fast hand or cube crosses the margin in one
    step; candidates are the slots within `reach`). A slot that stays in contact keeps its last impulses
    as the warm start."""
    env = wp.tid()
    capacity = contact_slot.shape[1]
    nv = qd.shape[1]
    b = 2.0 / (impedance * time_constant)
    k = 1.0 / (impedance * impedance * time_constant * time_constant * damping_ratio * damping_ratio)
    count = int(0)
    # Penetrating slots first, then the speculative ones, so that a full row budget drops the latter.
    for phase in range(2):
        for slot in range(body_a.shape[0]):
            distance = slot_distance[env, slot]
            wanted = (phase == 0 and distance < 0.0) or (phase == 1 and distance >= 0.0 and distance < reach)
            if wanted and count < capacity:
                first = num_limit_rows + 3 * count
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
            row_active[env, num_limit_rows + 3 * c + r] = 0
            row_impulse[env, num_limit_rows + 3 * c + r] = 0.0
        contact_slot[env, c] = -1
    contact_count[env] = count


@wp.kernel
def store_contact_impulses(
    contact_slot: wp.array2d(dtype=int),
    contact_count: wp.array(dtype=int),
    row_impulse: wp.array2d(dtype=float),
    num_limit_rows: int,
    # output: per slot, the impulses of its rows (zero for slots out of contact)
    slot_impulse: wp.array2d(dtype=wp.vec3),
):
    env = wp.tid()
    for slot in range(slot_impulse.shape[1]):
        slot_impulse[env, slot] = wp.vec3(0.0)
    for c in range(contact_count[env]):
        first = num_limit_rows + 3 * c
        slot_impulse[env, contact_slot[env, c]] = wp.vec3(row_impulse[env, first], row_impulse[env, first + 1], row_impulse[env, first + 2])


@wp.kernel
def external_contact_momentum(
    contact_slot: wp.array2d(dtype=int),
    contact_count: wp.array(dtype=int),
    row_impulse: wp.array2d(dtype=float),
    num_limit_rows: int,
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
    env = wp.tid()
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
            first = num_limit_rows + 3 * c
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

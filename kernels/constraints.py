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

Servo rows (after the limit rows, one per DOF, J = e_i) hold the total servo torque τ − g (qd⁺ − qd)
within ±torque_limit (dynamics.stable_pd: g = h kp + kd). The problem solved is the one with a servo near
its limit out of G and acting as a soft row of compliance 1/(h g) and v_ref = qd + τ/g, its impulse p boxed
to ±h·limit: inside the box p = h (τ − g Δ), the same implicit servo, and at the box its torque is the limit
with zero derivative. That problem is convex, so PGS converges on it (a box row added to the servo kept in
G is the same solution but a saddle point, on which Gauss–Seidel cycles against a limit row of the same
DOF). Its step matrix G' = G − h Γ on the servo rows S is never factored: with K = (h Γ)⁻¹ − A_SS, the
Woodbury identity gives J G'⁻¹ Jᵀ = A + A_:S K⁻¹ A_S: and the same for the bias (servo_limits.servo_condensation), and
the servo rows, after the solve, also take back the servo's part in G (constrained_velocity). G keeps the
full gains, so a servo whose unloading would make the step ill-posed can stay in it: where the implicit
Coriolis term θ h ∂C/∂qd leaves a DOF less inertia than its armature without the servo (fast spins near a
gimbal-lock pose; undamped max-gain drive hit it and went NaN), the servo keeps its gains that substep
(servo_limits.servo_rows).
A row costs a Delassus row and column, so a servo has one only while the free or the first solve's
velocity carries it within servo_limits.SERVO_BAND of its limit.

The rows come from three files: joint limits from this one, servos from servo_limits.py, contacts (a
normal and two friction rows per collision slot in contact) from contact_rows.py; this one gathers the
active rows, builds A = J G⁻¹ Jᵀ, runs PGS and applies the impulses.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .dynamics import lower_solve, lower_transpose_solve, upper_solve
from .threads import block_barrier, per_env, per_env_and_block, per_lane

LIMIT_MARGIN = wp.constant(0.01)  # rad: rows within this of their limit after the free step join the solve
PGS_TOLERANCE = wp.constant(1.0e-5)  # relative change of the impulses in a sweep below which PGS stops
ROW_LANES = wp.constant(32)  # threads per env over its gathered rows (one warp on CUDA); launches are (envs, ROW_LANES)
PGS_LANES = 32  # threads per env of the block PGS: one warp, so its barriers are cheap


@per_env
def joint_limit_rows(
    env: int,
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
    rows_added: wp.array(dtype=int),
):
    """Rows for the joints whose `velocity` (the predicted end-of-step one) takes them to or past a limit.
    A first pass (refine = 0) predicts with the free velocity; a second one (refine = 1) with the velocity
    after the first solve, keeping the rows already active: the impulses of coupled rows can carry a
    joint that was not heading for a limit across it. rows_added says whether the pass added any (always
    in the first): where none, the second solve reuses the first's rows and Delassus matrix."""
    added = int(0)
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
        if side != 0:
            added += 1
    rows_added[env] = wp.where(refine == 0 or added > 0, 1, 0)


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
def dof_row_sign(env: int, r: int, limit_side: wp.array2d(dtype=int)):
    """A DOF row's Jacobian is sign · e_(6 + r mod num_dofs): a limit row's side, a servo row's +1."""
    if r < limit_side.shape[1]:
        return float(limit_side[env, r])
    return 1.0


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
    num_dof_rows: int,
    limit_side: wp.array2d(dtype=int),
    row_jacobian: wp.array3d(dtype=float),
    x: wp.array3d(dtype=float),
    column: int,
):
    """J_r · x[:, column]: a limit or servo row is ±e_(6 + r mod num_dofs), a contact row a dense row of row_jacobian."""
    if r < num_dof_rows:
        return dof_row_sign(env, r, limit_side) * x[env, 6 + r % limit_side.shape[1], column]
    value = float(0.0)
    for i in range(row_jacobian.shape[2]):
        value += row_jacobian[env, r - num_dof_rows, i] * x[env, i, column]
    return value


@wp.func
def add_row(
    env: int,
    r: int,
    scale: float,
    num_dof_rows: int,
    limit_side: wp.array2d(dtype=int),
    row_jacobian: wp.array3d(dtype=float),
    x: wp.array3d(dtype=float),
    column: int,
):
    """x[:, column] += scale · J_rᵀ."""
    if r < num_dof_rows:
        dof = 6 + r % limit_side.shape[1]
        x[env, dof, column] = x[env, dof, column] + scale * dof_row_sign(env, r, limit_side)
    else:
        for i in range(row_jacobian.shape[2]):
            x[env, i, column] = x[env, i, column] + scale * row_jacobian[env, r - num_dof_rows, i]


@per_env
def gather_rows(
    env: int,
    row_active: wp.array2d(dtype=int),
    rows_added: wp.array(dtype=int),
    # outputs, over the active rows only, in the order gathered
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
):
    """Gathers the active rows (row_index[:row_count]). Envs whose rows were not added to since their last
    gathering keep it, as do the response and Delassus kernels that follow."""
    if rows_added[env] == 0:
        return
    n = int(0)
    for r in range(row_active.shape[1]):
        if row_active[env, r] != 0:
            row_index[env, n] = r
            n += 1
    row_count[env] = n


@per_lane(ROW_LANES)
def constraint_response(
    env: int,
    lane: int,
    lanes: int,
    dof_parent: wp.array(dtype=int),
    dof_path: wp.array2d(dtype=int),
    dof_depth: wp.array(dtype=int),
    factor: wp.array3d(dtype=float),
    limit_side: wp.array2d(dtype=int),
    row_jacobian: wp.array3d(dtype=float),
    projectile_mass: wp.array2d(dtype=float),
    projectile_size: wp.array2d(dtype=float),
    num_dof_rows: int,
    rows_added: wp.array(dtype=int),
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    free_velocity: wp.array3d(dtype=float),
    row_reference_velocity: wp.array2d(dtype=float),
    # outputs, column c for gathered row c
    row_bias: wp.array2d(dtype=float),
    right_response: wp.array3d(dtype=float),
    left_response: wp.array3d(dtype=float),
    left_support: wp.array3d(dtype=int),
    left_count: wp.array2d(dtype=int),
    right_extent: wp.array2d(dtype=int),
):
    """Gathered row c's bias J_c v_free − v_ref and the two halves of its response: U⁻¹ J_cᵀ (the cubes' columns times their inverse masses)
    dense in right_response[env, :, c], and L⁻ᵀ J_cᵀ (the cubes' columns as they are) as its nonzeros, the
    first left_count[env, c] of left_response[env, :, c] at the columns left_support[env, :, c], and
    right_extent[env, c], one past U⁻¹ J_cᵀ's last nonzero. One thread per (env, lane), a lane taking every
    ROW_LANES-th row, so that an env's rows are solved side by side."""
    if rows_added[env] == 0:
        return
    nv = factor.shape[1]
    for c in range(lane, row_count[env], lanes):
        for i in range(right_response.shape[1]):
            right_response[env, i, c] = 0.0
            left_response[env, i, c] = 0.0
        r = row_index[env, c]
        row_bias[env, c] = row_times(env, r, num_dof_rows, limit_side, row_jacobian, free_velocity, 0) - row_reference_velocity[env, r]
        add_row(env, r, 1.0, num_dof_rows, limit_side, row_jacobian, right_response, c)
        add_row(env, r, 1.0, num_dof_rows, limit_side, row_jacobian, left_response, c)
        upper_solve(factor[env], dof_path, dof_depth, right_response[env], c, 0, 1)  # one lane per row here
        lower_transpose_solve(factor[env], dof_parent, left_response[env], c)
        for i in range(nv, right_response.shape[1]):
            cube = (i - nv) // 6
            right_response[env, i, c] = right_response[env, i, c] * projectile_inverse_inertia(
                projectile_mass[env, cube], projectile_size[env, cube], (i - nv) % 6)
        count = int(0)
        extent = int(0)
        for i in range(left_response.shape[1]):  # compacted in place: entry count <= i is read before it is written
            value = left_response[env, i, c]
            if value != 0.0:
                left_response[env, count, c] = value
                left_support[env, count, c] = i
                count += 1
            if right_response[env, i, c] != 0.0:
                extent = i + 1
        left_count[env, c] = count
        right_extent[env, c] = extent


@wp.func
def first_contact_row(env: int, row_index: wp.array2d(dtype=int), n: int, num_dof_rows: int):
    """The first gathered row of a contact (n if none): DOF rows are gathered first, as rows are in index order."""
    low = int(0)
    high = n
    while low < high:
        middle = (low + high) // 2
        if row_index[env, middle] < num_dof_rows:
            low = middle + 1
        else:
            high = middle
    return low


@per_lane(ROW_LANES)
def delassus_matrix(
    env: int,
    lane: int,
    lanes: int,
    rows_added: wp.array(dtype=int),
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    num_dof_rows: int,
    right_response: wp.array3d(dtype=float),
    left_response: wp.array3d(dtype=float),
    left_support: wp.array3d(dtype=int),
    left_count: wp.array2d(dtype=int),
    right_extent: wp.array2d(dtype=int),
    # output
    delassus: wp.array2d(dtype=float),
):
    """A = J G⁻¹ Jᵀ of the gathered rows, packed n × n by columns (A[a, c] at c·n + a: a column is contiguous, as the
    PGS's residual updates read it): A[a, c] = (L⁻ᵀ J_aᵀ) · (U⁻¹ J_cᵀ)
    over the nonzeros of the former up to the last of the latter (constraint_response; the support is in
    column order, and past U⁻¹ J_cᵀ's extent every term is zero: for rows on two limbs, the later limb's
    DOFs). Lanes over the columns, a contact's three together: each of its row's loads then serves three sums
    (past a column's own extent its terms add exact zeros, so every entry is the one-column sum, bit for bit)."""
    if rows_added[env] == 0:
        return
    n = row_count[env]
    dof_rows = first_contact_row(env, row_index, n, num_dof_rows)
    for group in range(lane, dof_rows + (n - dof_rows) // 3, lanes):
        c = group
        width = 1
        if group >= dof_rows:
            c = dof_rows + 3 * (group - dof_rows)
            width = 3
        extent = right_extent[env, c]
        if width == 3:
            extent = wp.max(extent, wp.max(right_extent[env, c + 1], right_extent[env, c + 2]))
        for a in range(n):
            value = wp.vec3()
            for k in range(left_count[env, a]):
                i = left_support[env, k, a]
                if i >= extent:
                    break
                left = left_response[env, k, a]
                value[0] += left * right_response[env, i, c]
                if width == 3:
                    value[1] += left * right_response[env, i, c + 1]
                    value[2] += left * right_response[env, i, c + 2]
            for j in range(width):
                delassus[env, (c + j) * n + a] = value[j]


@per_lane(ROW_LANES)
def applied_impulses(
    env: int,
    lane: int,
    lanes: int,
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    row_impulse: wp.array2d(dtype=float),
    row_bias: wp.array2d(dtype=float),
    delassus: wp.array2d(dtype=float),
    servo_gain: wp.array2d(dtype=float),
    h: float,
    num_dof_rows: int,
    rows_changed: wp.array(dtype=int),
    # output
    applied_impulse: wp.array2d(dtype=float),
):
    """The impulse each gathered row applies through G, lanes over the rows. A servo row stands in for its
    servo, which G still holds: its impulse in G is p plus h (g Δ − τ) = h g (J v⁺ − v_ref), the latter from
    the condensed rows (servo_condensation)."""
    if rows_changed[env] == 0:
        return
    n = row_count[env]
    dofs = servo_gain.shape[1]
    for a in range(lane, n, lanes):
        r = row_index[env, a]
        impulse = row_impulse[env, r]
        if r >= dofs and r < num_dof_rows:
            error = row_bias[env, a]
            for c in range(n):
                error += delassus[env, c * n + a] * row_impulse[env, row_index[env, c]]
            impulse += h * servo_gain[env, r - dofs] * error
        applied_impulse[env, a] = impulse


@per_lane(ROW_LANES)
def impulse_response(
    env: int,
    lane: int,
    lanes: int,
    rows_changed: wp.array(dtype=int),
    row_count: wp.array(dtype=int),
    right_response: wp.array3d(dtype=float),
    applied_impulse: wp.array2d(dtype=float),
    free_velocity: wp.array2d(dtype=float),
    nv: int,
    # output
    velocity: wp.array2d(dtype=float),
):
    """U⁻¹ Jᵀ λ over the character's columns, lanes over the columns, for constrained_velocity to finish; the
    cubes' columns are final, v_free + M⁻¹ Jᵀ λ."""
    if rows_changed[env] == 0:
        return
    n = row_count[env]
    for i in range(lane, velocity.shape[1], lanes):
        value = float(0.0)
        for a in range(n):
            value += right_response[env, i, a] * applied_impulse[env, a]
        if i >= nv:
            value += free_velocity[env, i]
        velocity[env, i] = value


@per_env
def constrained_velocity(
    env: int,
    dof_parent: wp.array(dtype=int),
    factor: wp.array3d(dtype=float),
    free_velocity: wp.array2d(dtype=float),
    rows_changed: wp.array(dtype=int),
    # in: U⁻¹ Jᵀ λ (impulse_response); out: v⁺, on the (num_envs, columns, 1) view of the velocity
    velocity: wp.array3d(dtype=float),
):
    """v⁺ = v_free + G⁻¹ Jᵀ λ = v_free + L⁻¹ (U⁻¹ Jᵀ λ) over the character's columns: one half-solve of
    the summed impulses, not one per row."""
    if rows_changed[env] == 0:
        return
    lower_solve(factor[env], dof_parent, velocity[env], 0)
    for i in range(factor.shape[1]):
        velocity[env, i, 0] = velocity[env, i, 0] + free_velocity[env, i]


@wp.func
def projected_impulse(
    env: int,
    r: int,
    previous: float,
    residual: float,
    diagonal: float,
    regulariser: float,
    contact: wp.vec3,
    last: bool,
    num_dof_rows: int,
    friction: float,
    servo_gain: wp.array2d(dtype=float),
    dof_torque_limit: wp.array(dtype=float),
    h: float,
):
    """Row r's Gauss–Seidel update from its residual, projected: a limit onto λ ≥ 0; a servo row, regularised by
    its servo's compliance, onto ±h·torque_limit; a contact's normal onto λ_n ≥ 0, its two friction impulses
    onto the disk |λ_t| ≤ μ λ_n (Coulomb). `contact` holds the row's contact impulses (normal, friction 1, 2)
    as they are now. Returns the new impulse and the contact's first friction impulse, rescaled onto the disk
    by its second row (unchanged otherwise)."""
    dofs = servo_gain.shape[1]
    updated = previous - residual / (diagonal + regulariser)
    slot = (r - num_dof_rows) % 3  # a contact's three rows are gathered together: a − slot is its normal
    if r < dofs:
        return wp.vec2(wp.max(updated, 0.0), contact[1])
    if r < num_dof_rows:
        compliance = 1.0 / (h * servo_gain[env, r - dofs])  # the servo's own softness: p = h (τ − g Δ) inside the box
        bound = h * dof_torque_limit[r - dofs]
        return wp.vec2(wp.clamp(previous - (residual + compliance * previous) / (diagonal + compliance), -bound, bound), contact[1])
    if slot == 0:
        # Where friction levers a limb out of the ground (μ|A_nt| > A_nn), sweeps alternate between
        # pressed (friction at μλ_n) and slack (λ_n = 0, friction 0) and stop in either. In the last
        # sweep the normal keeps at least the |λ_t|/μ its friction needs: both phases end pressed.
        lowest = float(0.0)
        if last and friction > 0.0:
            lowest = wp.length(wp.vec2(contact[1], contact[2])) / friction
        return wp.vec2(wp.max(updated, lowest), contact[1])
    bound = friction * contact[0]
    value = wp.clamp(updated, -bound, bound)
    first = contact[1]
    if slot == 2:
        length = wp.length(wp.vec2(first, value))
        if length > bound and length > 0.0:
            first = first * bound / length
            value = value * bound / length
    return wp.vec2(value, first)


@wp.func
def contact_impulses(a: int, r: int, num_dof_rows: int, impulse: wp.array(dtype=float)):
    """The impulses (normal, friction 1, friction 2) of the contact of gathered row a, zero for a DOF row."""
    if r < num_dof_rows:
        return wp.vec3()
    first = a - (r - num_dof_rows) % 3
    return wp.vec3(impulse[first], impulse[first + 1], impulse[first + 2])


@wp.func
def add_column(env: int, lane: int, lanes: int, delassus: wp.array2d(dtype=float), n: int, c: int, change: float,
               residual: wp.array2d(dtype=float)):
    """residual += A[:, c] · change, lanes over the rows: what a change of gathered row c's impulse does to every
    row's residual (each entry the same operations in the same order, whichever lane adds them)."""
    for a in range(lane, n, lanes):
        residual[env, a] = residual[env, a] + delassus[env, c * n + a] * change


@per_env_and_block
def projected_gauss_seidel(
    env: int,
    lane: int,
    lanes: int,
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    row_bias: wp.array2d(dtype=float),
    row_impedance: wp.array2d(dtype=float),
    delassus: wp.array2d(dtype=float),
    iterations: int,
    num_dof_rows: int,
    friction: float,
    servo_gain: wp.array2d(dtype=float),
    dof_torque_limit: wp.array(dtype=float),
    h: float,
    rows_changed: wp.array(dtype=int),
    # scratch: the impulses of the gathered rows, in their order (contiguous loads in the sweeps), and their residuals
    impulse: wp.array2d(dtype=float),
    residual: wp.array2d(dtype=float),
    # in/out: the warm start on entry
    row_impulse: wp.array2d(dtype=float),
):
    """Gauss–Seidel sweeps over the active rows (gathered by gather_rows, servo rows condensed by
    servo_condensation), each row projected by projected_impulse. The residuals b + A λ are kept up to
    date column by column, so a row whose impulse stays (a slack contact, its friction at a zero bound:
    most rows of a character lying on the ground) costs no pass over the others. With lanes (the block PGS),
    every lane computes each row's update from the same values, and the column updates spread over the lanes
    between barriers: the same bits as one thread, in fewer steps."""
    if rows_changed[env] == 0:
        return
    n = row_count[env]
    for a in range(lane, n, lanes):
        impulse[env, a] = row_impulse[env, row_index[env, a]]
        residual[env, a] = row_bias[env, a]
    if lanes > 1:
        block_barrier()
    for c in range(n):
        if impulse[env, c] != 0.0:
            add_column(env, lane, lanes, delassus, n, c, impulse[env, c], residual)
    if lanes > 1:
        block_barrier()
    settled = bool(False)
    for iteration in range(iterations):
        last = settled or iteration == iterations - 1
        change = float(0.0)
        size = float(0.0)
        for a in range(n):
            r = row_index[env, a]
            diagonal = delassus[env, a * n + a]
            impedance = row_impedance[env, r]
            regulariser = (1.0 - impedance) / impedance * diagonal
            previous = impulse[env, a]
            update = projected_impulse(env, r, previous, residual[env, a] + regulariser * previous, diagonal, regulariser,
                                       contact_impulses(a, r, num_dof_rows, impulse[env]), last, num_dof_rows, friction,
                                       servo_gain, dof_torque_limit, h)
            first_friction = impulse[env, wp.max(a - 1, 0)]  # what a contact's second friction row rescales onto the disk
            rescaled = r >= num_dof_rows and (r - num_dof_rows) % 3 == 2 and update[1] != first_friction
            value = wp.where(update[0] != previous, update[0], previous)
            if rescaled or value != previous:
                first_change = update[1] - first_friction
                if lanes > 1:  # every lane has read what this row's update needs before any lane writes
                    block_barrier()
                if rescaled:
                    add_column(env, lane, lanes, delassus, n, a - 1, first_change, residual)
                if value != previous:
                    add_column(env, lane, lanes, delassus, n, a, value - previous, residual)
                if lane == 0:  # impulses are read again only after the barrier
                    if rescaled:
                        impulse[env, a - 1] = update[1]
                    impulse[env, a] = value
                if lanes > 1:
                    block_barrier()
            change = wp.max(change, wp.abs(value - previous))
            size = wp.max(size, wp.abs(value))
        if last:
            break
        # Warm-started solves mostly settle in a few sweeps: once no impulse moves by more than PGS_TOLERANCE
        # of the largest, one more sweep (the last, with its cone fix) ends the solve.
        settled = change <= PGS_TOLERANCE * size
    for a in range(lane, n, lanes):
        row_impulse[env, row_index[env, a]] = impulse[env, a]

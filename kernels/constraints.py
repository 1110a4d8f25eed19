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
Woodbury identity gives J G'⁻¹ Jᵀ = A + A_:S K⁻¹ A_S: and the same for the bias (servo_condensation), and
the servo rows, after the solve, also take back the servo's part in G (constrained_velocity). G keeps the
full gains, so a servo whose unloading would make the step ill-posed can stay in it: where the implicit
Coriolis term θ h ∂C/∂qd leaves a DOF less inertia than its armature without the servo (fast spins near a
gimbal-lock pose; undamped max-gain drive hit it and went NaN), the servo keeps its gains that substep
(servo_rows).
A row costs a Delassus row and column, so a servo has one only while the free or the first solve's
velocity carries it within SERVO_BAND of its limit.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .dynamics import dof_motion, lu_solve

LIMIT_MARGIN = wp.constant(0.01)  # rad: rows within this of their limit after the free step join the solve
PGS_TOLERANCE = wp.constant(1.0e-5)  # relative change of the impulses in a sweep below which PGS stops
SERVO_BAND = wp.constant(0.8)  # of the torque limit: servos predicted past it get rows (the solve moves the prediction)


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
def symmetric_unloaded_factor(
    env: int,
    dofs: int,
    servo_gain: wp.array2d(dtype=float),
    dof_armature: wp.array(dtype=float),
    dof_parent: wp.array(dtype=int),
    H: wp.array3d(dtype=float),
    D: wp.array3d(dtype=float),
    inertia_diagonal: wp.array2d(dtype=float),
    coriolis_step: float,
    h: float,
    unloaded: wp.array3d(dtype=float),
    row_active: wp.array2d(dtype=int),
    row_impulse: wp.array2d(dtype=float),
):
    """Leaf-first elimination of the symmetric part of G' (the servos with rows out of G), returning a
    servo to G where its own DOF falls below its armature; the first DOF that still does, or −1."""
    nv = H.shape[1]
    for i in range(nv):  # on the tree's structural entries
        unloaded[env, i, i] = H[env, i, i] + coriolis_step * D[env, i, i] + inertia_diagonal[env, i]
        if i >= 6 and row_active[env, dofs + i - 6] != 0:
            unloaded[env, i, i] = unloaded[env, i, i] - h * servo_gain[env, i - 6]
        j = dof_parent[i]
        while j >= 0:
            value = H[env, i, j] + 0.5 * coriolis_step * (D[env, i, j] + D[env, j, i])
            unloaded[env, i, j] = value
            unloaded[env, j, i] = value
            j = dof_parent[j]
    for k in range(nv - 1, -1, -1):
        floor = float(0.0)
        if k >= 6:
            floor = dof_armature[k - 6]
            r = dofs + k - 6
            if row_active[env, r] != 0 and unloaded[env, k, k] < floor:
                row_active[env, r] = 0
                row_impulse[env, r] = 0.0
                unloaded[env, k, k] = unloaded[env, k, k] + h * servo_gain[env, k - 6]
        pivot = unloaded[env, k, k]
        if pivot <= floor:
            return k
        i = dof_parent[k]
        while i >= 0:
            factor = unloaded[env, i, k] / pivot
            j = dof_parent[k]
            while j >= 0:
                unloaded[env, i, j] = unloaded[env, i, j] - factor * unloaded[env, k, j]
                j = dof_parent[j]
            i = dof_parent[i]
    return -1


@wp.kernel
def servo_rows(
    qd: wp.array2d(dtype=float),
    velocity: wp.array2d(dtype=float),
    refine: int,
    servo_torque: wp.array2d(dtype=float),
    servo_gain: wp.array2d(dtype=float),
    dof_torque_limit: wp.array(dtype=float),
    dof_armature: wp.array(dtype=float),
    dof_parent: wp.array(dtype=int),
    H: wp.array3d(dtype=float),
    D: wp.array3d(dtype=float),
    inertia_diagonal: wp.array2d(dtype=float),
    coriolis_step: float,
    h: float,
    # scratch
    unloaded: wp.array3d(dtype=float),
    # outputs: rows num_dofs .. 2 num_dofs − 1, one per DOF, and whether the env's solve must run (again)
    row_active: wp.array2d(dtype=int),
    row_reference_velocity: wp.array2d(dtype=float),
    row_impedance: wp.array2d(dtype=float),
    row_impulse: wp.array2d(dtype=float),
    rows_changed: wp.array(dtype=int),
):
    """Rows for the servos whose torque τ − g (v − qd) at `velocity` (the predicted end-of-step one) comes
    within SERVO_BAND of the limit; as for the limit rows, later passes (refine = 1, 2) keep the rows of
    the earlier ones. The third pass only adds the servos that the second solve carried past their limits
    (unloading a servo frees the motion it held, which can load another: 7 servos in a 300-step humanoid
    stress run, up to 1.14× their limits), and only those envs solve again. A new row starts from the
    impulse h·clamp(τ − g Δ) of its prediction.

    The solve then has those servos out of G, and G' = G − h Γ_S must stay positive definite in its
    symmetric part, or the condensed rows are not monotone and PGS diverges. That part is about
    H + θ h dH/dt: at ~100 rad/s near a gimbal-lock pose it can lose the inertia the servos gave. In
    a leaf-first elimination of it (pivots: each DOF's inertia with its subtree free), a servo whose DOF
    keeps less than its armature (the least it has at θ = 0) stays in G; if a DOF still falls below, the
    servos out of G in its subtree go back and the elimination starts again."""
    env = wp.tid()
    dofs = servo_gain.shape[1]
    band = wp.where(refine == 2, 1.0, SERVO_BAND)
    added = int(0)  # rows new to this substep's solves (all of them in the first pass)
    for i in range(dofs):
        r = dofs + i
        if refine == 0 or row_active[env, r] == 0:
            gain = servo_gain[env, i]
            torque = servo_torque[env, i] - gain * (velocity[env, 6 + i] - qd[env, 6 + i])
            limit = dof_torque_limit[i]
            if gain > 0.0 and wp.abs(torque) > band * limit:
                if row_active[env, r] == 0:  # a row kept from the last substep keeps its impulse as the warm start
                    row_impulse[env, r] = h * wp.clamp(torque, -limit, limit)
                row_active[env, r] = 1
                row_reference_velocity[env, r] = qd[env, 6 + i] + servo_torque[env, i] / gain
                row_impedance[env, r] = 1.0  # its regulariser is the servo's compliance (projected_gauss_seidel)
                added += 1
            else:
                row_active[env, r] = 0
                row_impulse[env, r] = 0.0
    rows_changed[env] = wp.where(refine < 2 or added > 0, 1, 0)
    if added == 0:
        return  # the rows kept were checked when they came
    for attempt in range(dofs + 1):  # each failed attempt returns at least one servo to G
        failed = symmetric_unloaded_factor(env, dofs, servo_gain, dof_armature, dof_parent, H, D, inertia_diagonal, coriolis_step, h,
                                           unloaded, row_active, row_impulse)
        if failed < 0:
            return
        returned = int(0)  # the servos out of G below the failing DOF go back
        for i in range(dofs):
            if row_active[env, dofs + i] != 0:
                j = 6 + i
                while j >= 0 and j != failed:
                    j = dof_parent[j]
                if j == failed:
                    row_active[env, dofs + i] = 0
                    row_impulse[env, dofs + i] = 0.0
                    returned += 1
        if returned == 0:
            return  # G's own: no servo out of G to blame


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


@wp.func
def inverse_mass_solve(
    env: int,
    factor: wp.array3d(dtype=float),
    dof_parent: wp.array(dtype=int),
    projectile_mass: wp.array2d(dtype=float),
    projectile_size: wp.array2d(dtype=float),
    x: wp.array3d(dtype=float),
    column: int,
):
    """x[:, column] ← blockdiag(G, cubes' mass matrices)⁻¹ x[:, column]: the character's columns by the LU of G,
    the cubes' (which follow its nv) by their inverse masses."""
    nv = factor.shape[1]
    lu_solve(factor[env], dof_parent, x[env], column)
    for i in range(nv, x.shape[1]):
        cube = (i - nv) // 6
        x[env, i, column] = x[env, i, column] * projectile_inverse_inertia(projectile_mass[env, cube], projectile_size[env, cube], (i - nv) % 6)


@wp.kernel
def gather_rows(
    free_velocity: wp.array3d(dtype=float),
    limit_side: wp.array2d(dtype=int),
    row_jacobian: wp.array3d(dtype=float),
    row_active: wp.array2d(dtype=int),
    row_reference_velocity: wp.array2d(dtype=float),
    num_dof_rows: int,
    rows_changed: wp.array(dtype=int),
    # outputs, over the active rows only, in the order gathered
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    row_bias: wp.array2d(dtype=float),
):
    """Gathers the active rows (row_index[:row_count]) and their biases J v_free − v_ref. Envs whose rows
    did not change since their last solve keep it (as in the kernels that follow)."""
    env = wp.tid()
    if rows_changed[env] == 0:
        return
    n = int(0)
    for r in range(row_active.shape[1]):
        if row_active[env, r] != 0:
            row_index[env, n] = r
            row_bias[env, n] = row_times(env, r, num_dof_rows, limit_side, row_jacobian, free_velocity, 0) - row_reference_velocity[env, r]
            n += 1
    row_count[env] = n


@wp.kernel
def constraint_response(
    dof_parent: wp.array(dtype=int),
    factor: wp.array3d(dtype=float),
    limit_side: wp.array2d(dtype=int),
    row_jacobian: wp.array3d(dtype=float),
    projectile_mass: wp.array2d(dtype=float),
    projectile_size: wp.array2d(dtype=float),
    num_dof_rows: int,
    rows_changed: wp.array(dtype=int),
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    # scratch and output
    response: wp.array3d(dtype=float),
    delassus: wp.array2d(dtype=float),
):
    """Column c of the Delassus matrix A = J G⁻¹ Jᵀ of the gathered rows, packed n × n (A[a, c] at a·n + c),
    from the response column G⁻¹ J_cᵀ in response[env, :, c]: one thread per (env, row), so that an env's
    columns are solved side by side (their loads of an env's factor are shared, their stores adjacent)."""
    env, c = wp.tid()
    n = row_count[env]
    if rows_changed[env] == 0 or c >= n:
        return
    for i in range(response.shape[1]):
        response[env, i, c] = 0.0
    add_row(env, row_index[env, c], 1.0, num_dof_rows, limit_side, row_jacobian, response, c)
    inverse_mass_solve(env, factor, dof_parent, projectile_mass, projectile_size, response, c)
    for a in range(n):
        delassus[env, a * n + c] = row_times(env, row_index[env, a], num_dof_rows, limit_side, row_jacobian, response, c)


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
    num_dof_rows: int,
    row_bias: wp.array2d(dtype=float),
    delassus: wp.array2d(dtype=float),
    servo_gain: wp.array2d(dtype=float),
    h: float,
    rows_changed: wp.array(dtype=int),
    # output: the (num_envs, columns, 1) view of the velocity
    velocity: wp.array3d(dtype=float),
):
    """v⁺ = v_free + G⁻¹ (Jᵀ λ): one solve of the summed impulses, not one per row. A servo row stands in for
    its servo, which G still holds: its impulse in G is p plus h (g Δ − τ) = h g (J v⁺ − v_ref), the latter
    from the condensed rows (servo_condensation)."""
    env = wp.tid()
    if rows_changed[env] == 0:
        return
    n = row_count[env]
    dofs = servo_gain.shape[1]
    for i in range(velocity.shape[1]):
        velocity[env, i, 0] = 0.0
    for a in range(n):
        r = row_index[env, a]
        impulse = row_impulse[env, r]
        if r >= dofs and r < num_dof_rows:
            error = row_bias[env, a]
            for c in range(n):
                error += delassus[env, a * n + c] * row_impulse[env, row_index[env, c]]
            impulse += h * servo_gain[env, r - dofs] * error
        add_row(env, r, impulse, num_dof_rows, limit_side, row_jacobian, velocity, 0)
    inverse_mass_solve(env, factor, dof_parent, projectile_mass, projectile_size, velocity, 0)
    for i in range(velocity.shape[1]):
        velocity[env, i, 0] = velocity[env, i, 0] + free_velocity[env, i]


@wp.kernel
def servo_condensation(
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    servo_gain: wp.array2d(dtype=float),
    h: float,
    num_dof_rows: int,
    rows_changed: wp.array(dtype=int),
    # scratch
    schur: wp.array2d(dtype=float),
    servo_columns: wp.array2d(dtype=float),
    solve: wp.array2d(dtype=float),
    # in/out: the gathered rows in the metric of G on entry, of G' (the servos of the rows out of G) on exit
    row_bias: wp.array2d(dtype=float),
    delassus: wp.array2d(dtype=float),
):
    """[A b] += A_:S K⁻¹ [A_S: b_S] with K = (h Γ)⁻¹ − A_SS over the servo rows S (gathered after the limit
    rows: one block), K factored by LU without pivoting (its leading blocks are those of steps with fewer
    servos out of G, well posed as servo_rows checked)."""
    env = wp.tid()
    if rows_changed[env] == 0:
        return
    n = row_count[env]
    dofs = servo_gain.shape[1]
    first = int(0)
    s = int(0)
    for a in range(n):
        r = row_index[env, a]
        if r >= dofs and r < num_dof_rows:
            if s == 0:
                first = a
            s += 1
    if s == 0:
        return
    for j in range(s):
        for k in range(s):
            schur[env, j * s + k] = -delassus[env, (first + j) * n + first + k]
        gain = servo_gain[env, row_index[env, first + j] - dofs]
        schur[env, j * s + j] = schur[env, j * s + j] + 1.0 / (h * gain)
    for j in range(s):
        for i in range(j + 1, s):
            factor = schur[env, i * s + j] / schur[env, j * s + j]
            schur[env, i * s + j] = factor
            for k in range(j + 1, s):
                schur[env, i * s + k] = schur[env, i * s + k] - factor * schur[env, j * s + k]
    for a in range(n):
        for j in range(s):
            servo_columns[env, a * s + j] = delassus[env, a * n + first + j]
    for c in range(n + 1):  # the columns of A, then b; a column's servo entries are read before it is written
        for j in range(s):
            if c < n:
                solve[env, j] = delassus[env, (first + j) * n + c]
            else:
                solve[env, j] = row_bias[env, first + j]
        for j in range(s):
            for k in range(j):
                solve[env, j] = solve[env, j] - schur[env, j * s + k] * solve[env, k]
        for j in range(s - 1, -1, -1):
            for k in range(j + 1, s):
                solve[env, j] = solve[env, j] - schur[env, j * s + k] * solve[env, k]
            solve[env, j] = solve[env, j] / schur[env, j * s + j]
        for a in range(n):
            update = float(0.0)
            for j in range(s):
                update += servo_columns[env, a * s + j] * solve[env, j]
            if c < n:
                delassus[env, a * n + c] = delassus[env, a * n + c] + update
            else:
                row_bias[env, a] = row_bias[env, a] + update


@wp.kernel
def projected_gauss_seidel(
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
    # scratch: the impulses of the gathered rows, in their order (contiguous loads in the sweeps)
    impulse: wp.array2d(dtype=float),
    # in/out: the warm start on entry
    row_impulse: wp.array2d(dtype=float),
):
    """Gauss–Seidel sweeps over the active rows (gathered by gather_rows, servo rows condensed by
    servo_condensation). Limit impulses are projected onto λ ≥ 0; a servo row's, regularised by its servo's
    compliance, onto ±h·torque_limit; a contact's normal impulse onto λ_n ≥ 0 and then its two friction
    impulses onto the disk |λ_t| ≤ μ λ_n (Coulomb)."""
    env = wp.tid()
    if rows_changed[env] == 0:
        return
    n = row_count[env]
    dofs = servo_gain.shape[1]
    for a in range(n):
        impulse[env, a] = row_impulse[env, row_index[env, a]]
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
            residual = row_bias[env, a] + regulariser * previous
            for c in range(n):
                residual += delassus[env, a * n + c] * impulse[env, c]
            updated = previous - residual / (diagonal + regulariser)
            slot = (r - num_dof_rows) % 3  # a contact's three rows are gathered together: a − slot is its normal
            if r < dofs:
                impulse[env, a] = wp.max(updated, 0.0)
            elif r < num_dof_rows:
                compliance = 1.0 / (h * servo_gain[env, r - dofs])  # the servo's own softness: p = h (τ − g Δ) inside the box
                bound = h * dof_torque_limit[r - dofs]
                impulse[env, a] = wp.clamp(previous - (residual + compliance * previous) / (diagonal + compliance), -bound, bound)
            elif slot == 0:
                # Where friction levers a limb out of the ground (μ|A_nt| > A_nn), sweeps alternate between
                # pressed (friction at μλ_n) and slack (λ_n = 0, friction 0) and stop in either. In the last
                # sweep the normal keeps at least the |λ_t|/μ its friction needs: both phases end pressed.
                lowest = float(0.0)
                if last and friction > 0.0:
                    lowest = wp.length(wp.vec2(impulse[env, a + 1], impulse[env, a + 2])) / friction
                impulse[env, a] = wp.max(updated, lowest)
            else:
                bound = friction * impulse[env, a - slot]
                impulse[env, a] = wp.clamp(updated, -bound, bound)
                if slot == 2:
                    tangent = wp.vec2(impulse[env, a - 1], impulse[env, a])
                    length = wp.length(tangent)
                    if length > bound and length > 0.0:
                        impulse[env, a - 1] = tangent[0] * bound / length
                        impulse[env, a] = tangent[1] * bound / length
            change = wp.max(change, wp.abs(impulse[env, a] - previous))
            size = wp.max(size, wp.abs(impulse[env, a]))
        if last:
            break
        # Warm-started solves mostly settle in a few sweeps: once no impulse moves by more than PGS_TOLERANCE
        # of the largest, one more sweep (the last, with its cone fix) ends the solve.
        settled = change <= PGS_TOLERANCE * size
    for a in range(n):
        row_impulse[env, row_index[env, a]] = impulse[env, a]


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


@wp.kernel
def store_contact_impulses(
    contact_slot: wp.array2d(dtype=int),
    contact_count: wp.array(dtype=int),
    row_impulse: wp.array2d(dtype=float),
    num_dof_rows: int,
    # output: per slot, the impulses of its rows (zero for slots out of contact)
    slot_impulse: wp.array2d(dtype=wp.vec3),
):
    env = wp.tid()
    for slot in range(slot_impulse.shape[1]):
        slot_impulse[env, slot] = wp.vec3(0.0)
    for c in range(contact_count[env]):
        first = num_dof_rows + 3 * c
        slot_impulse[env, contact_slot[env, c]] = wp.vec3(row_impulse[env, first], row_impulse[env, first + 1], row_impulse[env, first + 2])


@wp.kernel
def external_contact_momentum(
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

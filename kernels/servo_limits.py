"""Servo rows of the constraint solve (constraints.py: the problem they pose, its rows, A and PGS):
servo_rows gives a row to each servo whose total torque τ − g (qd⁺ − qd) its predicted velocity carries
near or past the torque limit, keeping in G a servo whose unloading would leave the step ill-posed, and
servo_schur and servo_condensation take those servos out of the gathered rows' metric (G → G', Woodbury).
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .constraints import ROW_LANES
from .dynamics import total_servo_torque
from .threads import block_barrier, per_env, per_env_and_block, per_lane

SERVO_BAND = wp.constant(0.8)  # of the torque limit: servos predicted past it get rows (the solve moves the prediction)


@wp.func
def symmetric_unloaded_factor(
    env: int,
    lane: int,
    lanes: int,
    dofs: int,
    servo_gain: wp.array2d(dtype=float),
    dof_armature: wp.array(dtype=float),
    dof_path: wp.array2d(dtype=int),
    dof_depth: wp.array(dtype=int),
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
    servo to G where its own DOF falls below its armature; the first DOF that still does, or −1. `lanes`
    lanes of a block share each DOF's entries and ancestor pairs (barriers between; the first lane returns
    the servos), with the same bits as one."""
    nv = H.shape[1]
    for i in range(lane, nv, lanes):  # on the tree's structural entries
        unloaded[env, i, i] = H[env, i, i] + coriolis_step * D[env, i, i] + inertia_diagonal[env, i]
        if i >= 6 and row_active[env, dofs + i - 6] != 0:
            unloaded[env, i, i] = unloaded[env, i, i] - h * servo_gain[env, i - 6]
        for m in range(dof_depth[i]):
            j = dof_path[i, m]
            value = H[env, i, j] + 0.5 * coriolis_step * (D[env, i, j] + D[env, j, i])
            unloaded[env, i, j] = value
            unloaded[env, j, i] = value
    if lanes > 1:
        block_barrier()
    for k in range(nv - 1, -1, -1):
        floor = float(0.0)
        if k >= 6:
            floor = dof_armature[k - 6]
            r = dofs + k - 6
            if lane == 0 and row_active[env, r] != 0 and unloaded[env, k, k] < floor:
                row_active[env, r] = 0
                row_impulse[env, r] = 0.0
                unloaded[env, k, k] = unloaded[env, k, k] + h * servo_gain[env, k - 6]
            if lanes > 1:
                block_barrier()
        pivot = unloaded[env, k, k]
        if pivot <= floor:
            return k
        d = dof_depth[k]
        for pair in range(lane, d * d, lanes):
            i = dof_path[k, pair // d]
            j = dof_path[k, pair % d]
            unloaded[env, i, j] = unloaded[env, i, j] - unloaded[env, i, k] / pivot * unloaded[env, k, j]
        if lanes > 1:
            block_barrier()
    return -1


@per_env_and_block
def servo_rows(
    env: int,
    lane: int,
    lanes: int,
    qd: wp.array2d(dtype=float),
    velocity: wp.array2d(dtype=float),
    refine: int,
    after_limit_rows: int,
    servo_torque: wp.array2d(dtype=float),
    servo_gain: wp.array2d(dtype=float),
    dof_torque_limit: wp.array(dtype=float),
    dof_armature: wp.array(dtype=float),
    dof_parent: wp.array(dtype=int),
    dof_path: wp.array2d(dtype=int),
    dof_depth: wp.array(dtype=int),
    H: wp.array3d(dtype=float),
    D: wp.array3d(dtype=float),
    inertia_diagonal: wp.array2d(dtype=float),
    coriolis_step: float,
    h: float,
    # scratch
    unloaded: wp.array3d(dtype=float),
    servo_count: wp.array(dtype=int),
    # outputs: rows num_dofs .. 2 num_dofs − 1, one per DOF, and whether the env's solve must run (again)
    row_active: wp.array2d(dtype=int),
    row_reference_velocity: wp.array2d(dtype=float),
    row_impedance: wp.array2d(dtype=float),
    row_impulse: wp.array2d(dtype=float),
    rows_changed: wp.array(dtype=int),
    rows_added: wp.array(dtype=int),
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
    servos out of G in its subtree go back and the elimination starts again.

    With a block of lanes per env (servo_rows.block) the DOFs' rows and the servos returned to G spread over the
    lanes (each DOF its own entries) and the checks' elimination is shared, the counts summed in servo_count
    between barriers: the same bits as one lane."""
    dofs = servo_gain.shape[1]
    if lane == 0:
        servo_count[env] = 0
    if lanes > 1:
        block_barrier()
    band = wp.where(refine == 2, 1.0, SERVO_BAND)
    added = int(0)  # rows new to this substep's solves (all of them in the first pass)
    for i in range(lane, dofs, lanes):
        r = dofs + i
        if refine == 0 or row_active[env, r] == 0:
            gain = servo_gain[env, i]
            torque = total_servo_torque(env, i, qd, velocity, servo_torque, servo_gain)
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
    if added > 0:
        wp.atomic_add(servo_count, env, added)
    if lanes > 1:
        block_barrier()
    total = servo_count[env]
    if lane == 0:
        rows_changed[env] = wp.where(refine < 2 or total > 0, 1, 0)
        # The second pass rebuilds the Delassus matrix only if it or joint_limit_rows (run before it when
        # after_limit_rows) added rows; without, it sweeps the first's matrix again.
        earlier = refine == 1 and after_limit_rows != 0 and rows_added[env] != 0
        rows_added[env] = wp.where(refine == 0 or total > 0 or earlier, 1, 0)
    if total == 0:
        return  # the rows kept were checked when they came
    for attempt in range(dofs + 1):  # each failed attempt returns at least one servo to G
        failed = symmetric_unloaded_factor(env, lane, lanes, dofs, servo_gain, dof_armature, dof_path, dof_depth, H, D,
                                           inertia_diagonal, coriolis_step, h, unloaded, row_active, row_impulse)
        if failed < 0:
            return
        if lane == 0:  # every lane read the last count before the elimination's first barrier
            servo_count[env] = 0
        if lanes > 1:
            block_barrier()
        returned = int(0)  # the servos out of G below the failing DOF go back
        for i in range(lane, dofs, lanes):
            if row_active[env, dofs + i] != 0:
                j = 6 + i
                while j >= 0 and j != failed:
                    j = dof_parent[j]
                if j == failed:
                    row_active[env, dofs + i] = 0
                    row_impulse[env, dofs + i] = 0.0
                    returned += 1
        if returned > 0:
            wp.atomic_add(servo_count, env, returned)
        if lanes > 1:
            block_barrier()
        if servo_count[env] == 0:
            return  # G's own: no servo out of G to blame


@wp.func
def servo_block(env: int, row_index: wp.array2d(dtype=int), row_count: wp.array(dtype=int), dofs: int, num_dof_rows: int):
    """Where the servo rows sit among the gathered rows (after the limit rows: one block): its first, its size."""
    first = int(0)
    s = int(0)
    for a in range(row_count[env]):
        r = row_index[env, a]
        if r >= dofs and r < num_dof_rows:
            if s == 0:
                first = a
            s += 1
    return wp.vec2i(first, s)


@per_env
def servo_schur(
    env: int,
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    servo_gain: wp.array2d(dtype=float),
    h: float,
    num_dof_rows: int,
    rows_added: wp.array(dtype=int),
    delassus: wp.array2d(dtype=float),
    # outputs (scratch of servo_condensation)
    schur: wp.array2d(dtype=float),
    servo_columns: wp.array2d(dtype=float),
):
    """K = (h Γ)⁻¹ − A_SS over the servo rows S, factored by LU without pivoting (its leading blocks are those of
    steps with fewer servos out of G, well posed as servo_rows checked), and A_:S as it is before the condensation
    changes it."""
    if rows_added[env] == 0:
        return
    n = row_count[env]
    dofs = servo_gain.shape[1]
    block = servo_block(env, row_index, row_count, dofs, num_dof_rows)
    first, s = block[0], block[1]
    for j in range(s):
        for k in range(s):
            schur[env, j * s + k] = -delassus[env, (first + k) * n + first + j]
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
            servo_columns[env, a * s + j] = delassus[env, (first + j) * n + a]


@per_lane(ROW_LANES)
def servo_condensation(
    env: int,
    lane: int,
    lanes: int,
    row_index: wp.array2d(dtype=int),
    row_count: wp.array(dtype=int),
    servo_gain: wp.array2d(dtype=float),
    num_dof_rows: int,
    rows_added: wp.array(dtype=int),
    schur: wp.array2d(dtype=float),
    servo_columns: wp.array2d(dtype=float),
    # scratch: each lane's K⁻¹ column, entry j at j·min(lanes, ROW_LANES) + lane
    solve: wp.array2d(dtype=float),
    # in/out: the gathered rows in the metric of G on entry, of G' (the servos of the rows out of G) on exit
    row_bias: wp.array2d(dtype=float),
    delassus: wp.array2d(dtype=float),
):
    """[A b] += A_:S K⁻¹ [A_S: b_S] (servo_schur's K and A_:S); lanes over the columns of A, then b, each read
    in its servo entries before it is written."""
    if rows_added[env] == 0:
        return
    n = row_count[env]
    block = servo_block(env, row_index, row_count, servo_gain.shape[1], num_dof_rows)
    first, s = block[0], block[1]
    used = wp.min(lanes, ROW_LANES)  # the scratch holds ROW_LANES columns: lanes past them (a fused step's) idle here
    if s == 0 or lane >= used:
        return
    for c in range(lane, n + 1, used):
        for j in range(s):
            if c < n:
                solve[env, j * used + lane] = delassus[env, c * n + first + j]
            else:
                solve[env, j * used + lane] = row_bias[env, first + j]
        for j in range(s):
            for k in range(j):
                solve[env, j * used + lane] = solve[env, j * used + lane] - schur[env, j * s + k] * solve[env, k * used + lane]
        for j in range(s - 1, -1, -1):
            for k in range(j + 1, s):
                solve[env, j * used + lane] = solve[env, j * used + lane] - schur[env, j * s + k] * solve[env, k * used + lane]
            solve[env, j * used + lane] = solve[env, j * used + lane] / schur[env, j * s + j]
        for a in range(n):
            update = float(0.0)
            for j in range(s):
                update += servo_columns[env, a * s + j] * solve[env, j * used + lane]
            if c < n:
                delassus[env, c * n + a] = delassus[env, c * n + a] + update
            else:
                row_bias[env, a] = row_bias[env, a] + update

"""Joint-space dynamics of a free-rooted tree of 1- and 3-DOF Euler joints, one thread per env:
spatial inertias, RNEA bias forces C(q, qd), their velocity derivative D = ∂C/∂qd, recursive CRBA mass
matrix H(q), the stable-PD servo terms, and the LU factor/solve of the step matrix
G = H~ + θ h D, H~ = H + diag(h (kd + d) + h² (kp + k)) with passive damping d and springs k.

Generalised velocities follow MuJoCo: qd[0:3] = world velocity of the root origin, qd[3:6] = root
angular velocity in the root frame, then Euler rates. Spatial vectors are (angular, linear) in world
axes about the root origin (kernels/spatial.py). The columns of an Euler joint are its FK-transported
axes; the axis k is carried by the parent's motion and by the joint's axes j < k, so its apparent
derivative is (v_parent + Σ_{j<k} S_j qd_j) ×ₘ S_k, which adds Σ_{j<k} (S_j × S_k) qd_j qd_k to the bias
acceleration (the term both public Warp solvers once missed).

Why θ h D: with the Coriolis and centrifugal forces explicit (θ = 0, MuJoCo's Euler), semi-implicit
Euler gains energy at ~(h ω)² per step on fast-spinning links; servos at kp_max with kd = 0 and random
targets spin limbs past 100 rad/s and diverge within a second at h = 1/240 s (so does the same update in
float64 from MuJoCo's M and C). θ = 1 is MuJoCo's `implicit` integrator; θ = ½ evaluates C as B(qd, qd⁺),
its bilinear form between the old and the new velocity. G is not symmetric, hence LU, without pivoting
as in MuJoCo (G is H~ plus a perturbation), on the tree sparsity that H and ∂C/∂qd share.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .spatial import force_cross, hinge_motion, inertia_times, motion_cross
from .threads import block_barrier, per_element, per_env, per_env_and_block


@wp.func
def dof_column(link: int, k: int, link_dof_start: wp.array(dtype=int)):
    """Index in qd of the k-th DOF of `link` (the root owns columns 0..5)."""
    if link == 0:
        return k
    return 6 + link_dof_start[link] + k


@wp.func
def dof_count(link: int, link_dof_count: wp.array(dtype=int)):
    if link == 0:
        return 6
    return link_dof_count[link]


@wp.func
def dof_motion(
    env: int,
    link: int,
    k: int,
    link_dof_start: wp.array(dtype=int),
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
):
    """Motion subspace column S of the k-th DOF of `link`, about the root origin."""
    unit = wp.vec3(0.0)
    if link == 0:
        # Free root: world-fixed translations, then rotations about the root-frame axes.
        if k < 3:
            unit[k] = 1.0
            return wp.spatial_vector(wp.vec3(0.0), unit)
        unit[k - 3] = 1.0
        return wp.spatial_vector(wp.quat_rotate(wp.transform_get_rotation(link_transform[env, 0]), unit), wp.vec3(0.0))
    origin = wp.transform_get_translation(link_transform[env, 0])
    dof = link_dof_start[link] + k
    return hinge_motion(dof_axis_world[env, dof], dof_anchor_world[env, dof] - origin)


@per_element
def spatial_inertias(
    env: int,
    link: int,
    link_transform: wp.array2d(dtype=wp.transform),
    link_mass: wp.array(dtype=float),
    link_com: wp.array(dtype=wp.vec3),
    link_inertia: wp.array(dtype=wp.mat33),
    # outputs
    link_moment: wp.array2d(dtype=wp.vec3),
    link_rot_inertia: wp.array2d(dtype=wp.mat33),
):
    pose = link_transform[env, link]
    rot = wp.quat_to_matrix(wp.transform_get_rotation(pose))
    com = wp.transform_point(pose, link_com[link]) - wp.transform_get_translation(link_transform[env, 0])
    mass = link_mass[link]
    # Parallel-axis theorem: inertia about the root origin = about the COM + m (|c|² 1 − c cᵀ).
    shift = mass * (wp.dot(com, com) * wp.identity(n=3, dtype=float) - wp.outer(com, com))
    link_moment[env, link] = mass * com
    link_rot_inertia[env, link] = rot * link_inertia[link] * wp.transpose(rot) + shift


@per_env
def bias_forces(
    env: int,
    qd: wp.array2d(dtype=float),
    gravity: wp.vec3,
    link_parent: wp.array(dtype=int),
    link_dof_start: wp.array(dtype=int),
    link_dof_count: wp.array(dtype=int),
    link_mass: wp.array(dtype=float),
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
    link_moment: wp.array2d(dtype=wp.vec3),
    link_rot_inertia: wp.array2d(dtype=wp.mat33),
    link_force: wp.array2d(dtype=wp.vec3),
    link_torque: wp.array2d(dtype=wp.vec3),
    # scratch and outputs
    link_spatial_velocity: wp.array2d(dtype=wp.spatial_vector),
    link_bias_acceleration: wp.array2d(dtype=wp.spatial_vector),
    link_wrench: wp.array2d(dtype=wp.spatial_vector),
    bias_force: wp.array2d(dtype=float),
):
    """RNEA with qdd = 0: C = inverse dynamics of (q, qd, 0) with gravity, minus Jᵀ of the external
    wrenches, so that H qdd = τ − C."""
    num_links = link_parent.shape[0]
    for link in range(num_links):
        if link == 0:
            linear = wp.spatial_vector(wp.vec3(0.0), wp.vec3(qd[env, 0], qd[env, 1], qd[env, 2]))
            angular = wp.vec3(0.0)
            for k in range(3):
                angular += wp.spatial_top(dof_motion(env, 0, 3 + k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)) * qd[env, 3 + k]
            rotation = wp.spatial_vector(angular, wp.vec3(0.0))
            velocity = linear + rotation
            # Gravity as a fictitious upward acceleration of the base; the root's rotation columns are carried
            # by its translation only (MuJoCo's cdof_dot for a free joint).
            acceleration = wp.spatial_vector(wp.vec3(0.0), -gravity) + motion_cross(linear, rotation)
        else:
            velocity = link_spatial_velocity[env, link_parent[link]]
            acceleration = link_bias_acceleration[env, link_parent[link]]
            for k in range(link_dof_count[link]):
                joint = dof_motion(env, link, k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world) * qd[env, dof_column(link, k, link_dof_start)]
                acceleration += motion_cross(velocity, joint)
                velocity += joint
        link_spatial_velocity[env, link] = velocity
        link_bias_acceleration[env, link] = acceleration
        mass = link_mass[link]
        moment = link_moment[env, link]
        rot_inertia = link_rot_inertia[env, link]
        momentum = inertia_times(mass, moment, rot_inertia, velocity)
        force = link_force[env, link]
        external = wp.spatial_vector(link_torque[env, link] + wp.cross(moment / mass, force), force)
        link_wrench[env, link] = inertia_times(mass, moment, rot_inertia, acceleration) + force_cross(velocity, momentum) - external
    for link in range(num_links - 1, -1, -1):
        wrench = link_wrench[env, link]
        for k in range(dof_count(link, link_dof_count)):
            motion = dof_motion(env, link, k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
            bias_force[env, dof_column(link, k, link_dof_start)] = wp.dot(motion, wrench)
        if link > 0:
            link_wrench[env, link_parent[link]] = link_wrench[env, link_parent[link]] + wrench


@wp.func
def dof_link(j: int, link_dof_start: wp.array(dtype=int), link_dof_count: wp.array(dtype=int)):
    """The link that owns column j of qd."""
    if j < 6:
        return 0
    for link in range(1, link_dof_start.shape[0]):
        if j - 6 >= link_dof_start[link] and j - 6 < link_dof_start[link] + link_dof_count[link]:
            return link
    return -1


@per_env
def composite_inertias(
    env: int,
    link_parent: wp.array(dtype=int),
    link_mass: wp.array(dtype=float),
    link_moment: wp.array2d(dtype=wp.vec3),
    link_rot_inertia: wp.array2d(dtype=wp.mat33),
    # outputs
    composite_mass: wp.array2d(dtype=float),
    composite_moment: wp.array2d(dtype=wp.vec3),
    composite_inertia: wp.array2d(dtype=wp.mat33),
):
    """Subtree inertias, accumulated leaf to root (the first half of CRBA)."""
    num_links = link_parent.shape[0]
    for link in range(num_links):
        composite_mass[env, link] = link_mass[link]
        composite_moment[env, link] = link_moment[env, link]
        composite_inertia[env, link] = link_rot_inertia[env, link]
    for link in range(num_links - 1, 0, -1):
        parent = link_parent[link]
        composite_mass[env, parent] = composite_mass[env, parent] + composite_mass[env, link]
        composite_moment[env, parent] = composite_moment[env, parent] + composite_moment[env, link]
        composite_inertia[env, parent] = composite_inertia[env, parent] + composite_inertia[env, link]


@per_element
def mass_matrix(
    env: int,
    j: int,
    link_parent: wp.array(dtype=int),
    link_subtree_end: wp.array(dtype=int),
    link_dof_start: wp.array(dtype=int),
    link_dof_count: wp.array(dtype=int),
    dof_armature: wp.array(dtype=float),
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
    composite_mass: wp.array2d(dtype=float),
    composite_moment: wp.array2d(dtype=wp.vec3),
    composite_inertia: wp.array2d(dtype=wp.mat33),
    # output
    H: wp.array3d(dtype=float),
):
    """Column j of the CRBA mass matrix, one thread per (env, j): H[i, j] = S_iᵀ I_subtree S_j with the
    subtree of the deeper of the two DOFs, where one DOF is the other's or an ancestor's. Only those entries
    are written: the others are structurally zero and stay as allocated."""
    owner = dof_link(j, link_dof_start, link_dof_count)
    own = j - dof_column(owner, 0, link_dof_start)
    motion = dof_motion(env, owner, own, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
    force = inertia_times(composite_mass[env, owner], composite_moment[env, owner], composite_inertia[env, owner], motion)
    link = owner
    while link >= 0:  # rows at and above j: j's link up to j, then its ancestors
        for a in range(dof_count(link, link_dof_count)):
            if link != owner or a <= own:
                row = dof_column(link, a, link_dof_start)
                value = wp.dot(dof_motion(env, link, a, link_dof_start, link_transform, dof_anchor_world, dof_axis_world), force)
                if row == j and j >= 6:
                    value += dof_armature[j - 6]
                H[env, row, j] = value
        link = link_parent[link]
    for link in range(owner, link_subtree_end[owner]):  # rows below j: j's link after j, then its subtree
        for a in range(dof_count(link, link_dof_count)):
            if link != owner or a > own:
                other = dof_motion(env, link, a, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
                H[env, dof_column(link, a, link_dof_start), j] = wp.dot(
                    motion, inertia_times(composite_mass[env, link], composite_moment[env, link], composite_inertia[env, link], other))


@per_element
def stable_pd(
    env: int,
    column: int,
    q: wp.array2d(dtype=float),
    qd: wp.array2d(dtype=float),
    bias_force: wp.array2d(dtype=float),
    target: wp.array2d(dtype=float),
    stiffness: wp.array2d(dtype=float),
    damping: wp.array2d(dtype=float),
    dof_stiffness_max: wp.array(dtype=float),
    dof_damping_max: wp.array(dtype=float),
    dof_torque_limit: wp.array(dtype=float),
    dof_damping: wp.array(dtype=float),
    dof_spring_stiffness: wp.array(dtype=float),
    dof_spring_ref: wp.array(dtype=float),
    h: float,
    # outputs
    servo_torque: wp.array2d(dtype=float),
    servo_gain: wp.array2d(dtype=float),
    inertia_diagonal: wp.array2d(dtype=float),
    rhs: wp.array2d(dtype=float),
):
    """Stable PD (Tan, Liu, Turk 2011) per DOF: the servo acts on the predicted pose q + h·qd, and its
    implicit part enters H~ = H + diag(h (kd + d) + h² kp). The servo torque over the step is
    τ − g (qd⁺ − qd) with the explicit torque τ = kp (q* − q − h qd) − kd qd, clamped to ±torque_limit, and
    g = h kp + kd; the constraint solve holds that total within the limit by servo rows
    (servo_limits.servo_rows), since the implicit part alone passes it many times over under impacts.
    Passive joint forces are MuJoCo's qfrc_passive: damping −d qd and the spring −k (q − q_ref), the spring
    stable like the servo (on q + h qd, h² k in H~), the damping implicit (h d in H~)."""
    if column < 6:
        inertia_diagonal[env, column] = 0.0
        rhs[env, column] = -bias_force[env, column]
        return
    i = column - 6
    kp = wp.clamp(stiffness[env, i], 0.0, dof_stiffness_max[i])
    kd = wp.clamp(damping[env, i], 0.0, dof_damping_max[i])
    rate = qd[env, column]
    limit = dof_torque_limit[i]
    tau = wp.clamp(kp * (target[env, i] - q[env, 7 + i] - h * rate) - kd * rate, -limit, limit)
    servo_torque[env, i] = tau
    servo_gain[env, i] = h * kp + kd
    spring = dof_spring_stiffness[i]
    inertia_diagonal[env, column] = h * (kd + dof_damping[i]) + h * h * (kp + spring)
    passive = -dof_damping[i] * rate - spring * (q[env, 7 + i] + h * rate - dof_spring_ref[i])
    rhs[env, column] = tau + passive - bias_force[env, column]


@wp.func
def total_servo_torque(
    env: int,
    i: int,
    qd: wp.array2d(dtype=float),
    velocity: wp.array2d(dtype=float),
    servo_torque: wp.array2d(dtype=float),
    servo_gain: wp.array2d(dtype=float),
):
    """DOF i's total servo torque τ − g (v − qd) at the velocity v (stable_pd's τ and g = h kp + kd)."""
    return servo_torque[env, i] - servo_gain[env, i] * (velocity[env, 6 + i] - qd[env, 6 + i])


@per_element
def applied_servo_torque(
    env: int,
    i: int,
    qd: wp.array2d(dtype=float),
    velocity: wp.array2d(dtype=float),
    servo_torque: wp.array2d(dtype=float),
    servo_gain: wp.array2d(dtype=float),
    row_active: wp.array2d(dtype=int),
    row_impulse: wp.array2d(dtype=float),
    h: float,
    # output
    applied_torque: wp.array2d(dtype=float),
):
    """The servo torque the step applied: τ − g (qd⁺ − qd), or its servo row's impulse / h where it acted
    through one (servo rows follow the limit rows, one per DOF; servo_limits.servo_condensation)."""
    r = servo_gain.shape[1] + i
    if row_active[env, r] != 0:
        applied_torque[env, i] = row_impulse[env, r] / h
    else:
        applied_torque[env, i] = total_servo_torque(env, i, qd, velocity, servo_torque, servo_gain)


@per_element
def bias_velocity_derivative(
    env: int,
    j: int,
    qd: wp.array2d(dtype=float),
    link_parent: wp.array(dtype=int),
    link_subtree_end: wp.array(dtype=int),
    link_dof_start: wp.array(dtype=int),
    link_dof_count: wp.array(dtype=int),
    link_mass: wp.array(dtype=float),
    link_transform: wp.array2d(dtype=wp.transform),
    dof_anchor_world: wp.array2d(dtype=wp.vec3),
    dof_axis_world: wp.array2d(dtype=wp.vec3),
    link_moment: wp.array2d(dtype=wp.vec3),
    link_rot_inertia: wp.array2d(dtype=wp.mat33),
    link_spatial_velocity: wp.array2d(dtype=wp.spatial_vector),
    # scratch and output
    dof_bias_acceleration: wp.array3d(dtype=wp.spatial_vector),
    dof_wrench: wp.array3d(dtype=wp.spatial_vector),
    D: wp.array3d(dtype=float),
):
    """Column j of D = ∂C/∂qd by forward-mode RNEA in qd_j (MuJoCo's mjd_rne_vel), one thread per (env, j):
    a link's velocity depends on the DOFs of its ancestors and itself only, ∂V_i/∂qd_j = S_j, so only the
    subtree of j's link carries ∂A_i/∂qd_j and ∂f_i/∂qd_j; their subtree sums give D[c, j] = S_c · Σ ∂f/∂qd_j, for
    c in that subtree or above it (every ancestor of j's link carries the whole subtree's sum); the other entries
    are structurally zero and stay as allocated."""
    owner = dof_link(j, link_dof_start, link_dof_count)
    own = j - dof_column(owner, 0, link_dof_start)  # j is the own-th DOF of its link
    carried = dof_motion(env, owner, own, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
    end = link_subtree_end[owner]
    for link in range(owner, end):
        acceleration = wp.spatial_vector()
        if link == 0:
            # Root: the rotations' bias (0, v) ×ₘ S_k qd_k depends on the translation rates and on qd_k.
            if j < 3:
                for k in range(3, 6):
                    motion = dof_motion(env, 0, k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
                    acceleration += motion_cross(carried, motion * qd[env, k])
            else:
                linear = wp.spatial_vector(wp.vec3(0.0), wp.vec3(qd[env, 0], qd[env, 1], qd[env, 2]))
                acceleration += motion_cross(linear, carried)
        else:
            if link != owner:  # j's link starts from zero: its parent's motion does not depend on qd_j
                acceleration = dof_bias_acceleration[env, link_parent[link], j]
            velocity = link_spatial_velocity[env, link_parent[link]]
            for k in range(link_dof_count[link]):
                motion = dof_motion(env, link, k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
                joint = motion * qd[env, dof_column(link, k, link_dof_start)]
                # A += V_before ×ₘ S_k qd_k, and V_before = Σ S_j qd_j over the ancestors' DOFs and this joint's j < k.
                if owner != link or own < k:
                    acceleration += motion_cross(carried, joint)
                if owner == link and own == k:
                    acceleration += motion_cross(velocity, motion)
                velocity += joint
        mass = link_mass[link]
        moment = link_moment[env, link]
        rot_inertia = link_rot_inertia[env, link]
        velocity = link_spatial_velocity[env, link]
        wrench = (inertia_times(mass, moment, rot_inertia, acceleration)
                  + force_cross(carried, inertia_times(mass, moment, rot_inertia, velocity))
                  + force_cross(velocity, inertia_times(mass, moment, rot_inertia, carried)))
        dof_bias_acceleration[env, link, j] = acceleration
        dof_wrench[env, link, j] = wrench
    for link in range(end - 1, owner, -1):
        parent = link_parent[link]
        dof_wrench[env, parent, j] = dof_wrench[env, parent, j] + dof_wrench[env, link, j]
    for link in range(owner, end):
        for k in range(dof_count(link, link_dof_count)):
            motion = dof_motion(env, link, k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
            D[env, dof_column(link, k, link_dof_start), j] = wp.dot(motion, dof_wrench[env, link, j])
    subtree = dof_wrench[env, owner, j]
    link = link_parent[owner]
    while link >= 0:
        for k in range(dof_count(link, link_dof_count)):
            motion = dof_motion(env, link, k, link_dof_start, link_transform, dof_anchor_world, dof_axis_world)
            D[env, dof_column(link, k, link_dof_start), j] = wp.dot(motion, subtree)
        link = link_parent[link]


@wp.func
def lu_factor(a: wp.array2d(dtype=float), dof_path: wp.array2d(dtype=int), dof_depth: wp.array(dtype=int), lane: int,
              lanes: int):
    """In-place LU without pivoting and without fill-in of a matrix with the tree's sparsity (entries only
    between a DOF and its ancestors, as in H and ∂C/∂qd), eliminating leaves first like MuJoCo's
    mj_factorM: a = U L (solved by upper_solve, then lower_solve) with U unit upper (multipliers above the diagonal) and L lower. Eliminating DOF k
    updates the pairs of its ancestors (model.dof_path), which `lanes` lanes of a block share (a barrier
    after each k; one lane: no barrier); the multipliers are written last, each computed as every update used it."""
    nv = a.shape[0]
    for k in range(nv - 1, -1, -1):
        pivot = a[k, k]
        d = dof_depth[k]
        for pair in range(lane, d * d, lanes):
            i = dof_path[k, pair // d]
            j = dof_path[k, pair % d]
            a[i, j] = a[i, j] - a[i, k] / pivot * a[k, j]
        if lanes > 1:
            block_barrier()
    for k in range(lane, nv, lanes):
        for m in range(dof_depth[k]):
            i = dof_path[k, m]
            a[i, k] = a[i, k] / a[k, k]
    if lanes > 1:
        block_barrier()


@wp.func
def upper_solve(lu: wp.array2d(dtype=float), dof_path: wp.array2d(dtype=int), dof_depth: wp.array(dtype=int),
                x: wp.array2d(dtype=float), column: int, lane: int, lanes: int):
    """x[:, column] ← U⁻¹ x[:, column], the first half of a solve with lu_factor's factor. A row's Jacobian is zero
    off the paths from its links to the root and this half keeps it so: DOFs where x is zero are skipped, leaving
    a path's work. `lanes` lanes of a block share each DOF's ancestors (a barrier after each; one lane: none)."""
    for k in range(lu.shape[0] - 1, -1, -1):
        value = x[k, column]
        if value != 0.0:
            for m in range(lane, dof_depth[k], lanes):
                i = dof_path[k, m]
                x[i, column] = x[i, column] - lu[i, k] * value
        if lanes > 1:
            block_barrier()


@wp.func
def lower_transpose_solve(lu: wp.array2d(dtype=float), dof_parent: wp.array(dtype=int), x: wp.array2d(dtype=float),
                          column: int):
    """x[:, column] ← L⁻ᵀ x[:, column], skipping zeros as upper_solve does: as G⁻¹ = L⁻¹ U⁻¹, an entry of
    J G⁻¹ Jᵀ is the dot product (L⁻ᵀ J_aᵀ) · (U⁻¹ J_cᵀ) of two such path-sparse vectors."""
    for k in range(lu.shape[0] - 1, -1, -1):
        value = x[k, column]
        if value != 0.0:
            value = value / lu[k, k]
            x[k, column] = value
            j = dof_parent[k]
            while j >= 0:
                x[j, column] = x[j, column] - lu[k, j] * value
                j = dof_parent[j]


@wp.func
def lower_solve(lu: wp.array2d(dtype=float), dof_parent: wp.array(dtype=int), x: wp.array2d(dtype=float), column: int):
    """x[:, column] ← L⁻¹ x[:, column], the second half (after upper_solve)."""
    for k in range(lu.shape[0]):
        value = x[k, column]
        j = dof_parent[k]
        while j >= 0:
            value -= lu[k, j] * x[j, column]
            j = dof_parent[j]
        x[k, column] = value / lu[k, k]


@per_element
def implicit_matrix(
    env: int,
    i: int,
    dof_parent: wp.array(dtype=int),
    H: wp.array3d(dtype=float),
    inertia_diagonal: wp.array2d(dtype=float),
    D: wp.array3d(dtype=float),
    coriolis_step: float,
    rhs: wp.array2d(dtype=float),
    # outputs
    factor: wp.array3d(dtype=float),
    free_velocity: wp.array3d(dtype=float),
):
    """DOF i's entries of G = H + diag + θh D (coriolis_step = θh) into `factor`, on the tree's structural entries
    only (i with itself and its ancestors: the factor reads no others), and rhs_i into the free velocity's column,
    for implicit_factor_solve. `free_velocity` is the (num_envs, nv, 1) view of a (num_envs, nv) array."""
    factor[env, i, i] = H[env, i, i] + coriolis_step * D[env, i, i] + inertia_diagonal[env, i]
    j = dof_parent[i]
    while j >= 0:
        factor[env, i, j] = H[env, i, j] + coriolis_step * D[env, i, j]
        factor[env, j, i] = H[env, j, i] + coriolis_step * D[env, j, i]
        j = dof_parent[j]
    free_velocity[env, i, 0] = rhs[env, i]


@per_env_and_block
def implicit_factor_solve(
    env: int,
    lane: int,
    lanes: int,
    dof_parent: wp.array(dtype=int),
    dof_path: wp.array2d(dtype=int),
    dof_depth: wp.array(dtype=int),
    qd: wp.array2d(dtype=float),
    h: float,
    # in/out: G and rhs (implicit_matrix) on entry; the LU of G, for the constraint response, and the free velocity
    factor: wp.array3d(dtype=float),
    free_velocity: wp.array3d(dtype=float),
):
    """The velocity after the step without constraints, qd + h G⁻¹ rhs: G factored and U⁻¹ applied by `lanes` lanes,
    L⁻¹ by the first (each DOF's sum over its ancestors). With a block of lanes per env (implicit_factor_solve.block)
    the elimination's ancestor pairs spread over them, the same bits: a one-thread chain of Σ depth²
    read-modify-writes (5588 for the humanoid) is what the per-env factor waited on at 4096 envs on an H200 (14 % of
    a substep)."""
    lu_factor(factor[env], dof_path, dof_depth, lane, lanes)
    upper_solve(factor[env], dof_path, dof_depth, free_velocity[env], 0, lane, lanes)
    if lane == 0:
        lower_solve(factor[env], dof_parent, free_velocity[env], 0)
        for i in range(factor.shape[1]):
            free_velocity[env, i, 0] = qd[env, i] + h * free_velocity[env, i, 0]

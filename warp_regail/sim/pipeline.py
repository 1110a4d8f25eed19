"""The recorded pipeline of the simulator: each function returns the kernel launches of one stage, in
the order they run (Simulator replays them, on CUDA as one graph per control step).

A substep: RNEA bias C → ∂C/∂qd → CRBA H → [momentum target] → stable PD → G = H~ + θh ∂C/∂qd, its LU and
the free velocity → [cubes' free velocity] → [collision slots → contact candidates, compaction, rows] → 2 × ([joint-limit rows] →
servo rows → constraint response U⁻¹Jᵀ and L⁻ᵀJᵀ → J G⁻¹Jᵀ → servo Schur complement and condensation → PGS → applied impulses →
U⁻¹Jᵀλ → constrained velocity) → [servo rows past their limits → the same solve again, for the envs that got some] → applied servo torque →
[contact impulses kept as warm starts, external ones added to the momentum target] → semi-implicit Euler
of the character [and the cubes] → FK → spatial inertias → [momentum projection]. A control step ends
with link velocities.
"""

from __future__ import annotations

import warp as wp

from ..kernels import constraints, contact_rows, dynamics, integrate, servo_limits
from ..kernels import contacts as contact_kernels
from ..kernels import kinematics as kinematics_kernels

# Joint-limit softness: the stiffest MuJoCo allows (time constant 2h, its refsafe bound), critically damped,
# and a high impedance; with these a servo at kp_max driving up to 1 rad past a limit holds within
# JOINT_LIMIT_TOLERANCE (constraints.py derives the static bound Δ/25; tests check it under dynamics).
LIMIT_DAMPING_RATIO = 1.0
LIMIT_IMPEDANCE = 0.99
CONTACT_DAMPING_RATIO = 1.0
CONTACT_IMPEDANCE = 0.98  # above MuJoCo's default solimp (0.9-0.95): steady penetration scales with (1 - d) / d²
SPECULATIVE_SPEED = 25.0  # m/s: slots approaching faster than this may cross the margin within one step unseen


class Stage:
    """A recorded launch of the pipeline, replayed by `launch()`, and what the fused control step (sim/fused.py)
    inlines of it: the stage's kernel (kernels/threads.py: its `body` and `threads`), its arguments without
    the thread order, and per element its element count."""

    def __init__(self, command, kernel, args: list, count: int = 1, fused=None):
        self.command, self.kernel, self.args, self.count = command, kernel, args, count
        self.fused = fused or kernel  # the kernel whose body the fused step runs (the thread PGS for the block one)

    def launch(self):
        self.command.launch()


def launch(sim, kernel, dim, inputs, outputs=()) -> Stage:
    args = list(inputs) + list(outputs)
    return Stage(wp.launch(kernel, dim=dim, inputs=args, device=sim.device, record_cmd=True, block_dim=sim.block_dim),
                 kernel, args)


def launch_elements(sim, kernel, count, inputs, outputs=()) -> Stage:
    """A kernel of a thread per (env, element), `count` elements per env, in the thread order of the simulator's
    memory layout (kernels/threads.py: env-fastest for env-minor arrays)."""
    args = list(inputs) + list(outputs)
    dim = (count, sim.num_envs) if sim.env_minor else (sim.num_envs, count)
    command = wp.launch(kernel, dim=dim, inputs=args + [int(sim.env_minor)], device=sim.device, record_cmd=True,
                        block_dim=sim.block_dim)
    return Stage(command, kernel, args, count)


def launch_blocks(sim, kernel, num_envs: int, lanes: int, inputs, outputs=(), fused=None) -> Stage:
    """A kernel of a block of `lanes` threads per env (wp.launch_tiled; one lane on the CPU unless
    wp.config.enable_cpu_blocks)."""
    args = list(inputs) + list(outputs)
    command = wp.launch_tiled(kernel, dim=num_envs, inputs=args, device=sim.device, record_cmd=True, block_dim=lanes)
    return Stage(command, kernel, args, fused=fused)


def launch_eliminating(sim, kernel, inputs, outputs) -> Stage:
    """A stage whose lanes share an env's work (threads.per_env_and_block: the tree eliminations, the PGS): one thread
    per env, or with the block PGS ("block", CUDA's default) a block of constraints.PGS_LANES threads per env (the
    same bits on the CPU; on CUDA two kernels, which NVRTC may contract differently)."""
    if sim.pgs == "thread":
        return launch(sim, kernel, sim.num_envs, inputs, outputs)
    return launch_blocks(sim, kernel.block, sim.num_envs, constraints.PGS_LANES, inputs, outputs, fused=kernel)


def record_kinematics(sim) -> list:
    """FK and spatial inertias at the current q."""
    m, s, n = sim.model, sim.state, sim.num_envs
    return [
        launch(sim, kinematics_kernels.forward_kinematics, n,
               [s.q, m.link_parent, m.link_pos, m.link_rot, m.dof_anchor, m.link_dof_start, m.link_dof_count, m.dof_axis],
               [s.link_transform, s.dof_anchor_world, s.dof_axis_world]),
        launch_elements(sim, dynamics.spatial_inertias, m.num_links,
               [s.link_transform, m.link_mass, m.link_com, m.link_inertia], [s.link_moment, s.link_rot_inertia]),
    ]


def record_dynamics(sim) -> list:
    """C, ∂C/∂qd and H at the current state (kinematics already evaluated)."""
    m, s, c, n = sim.model, sim.state, sim.control, sim.num_envs
    return [
        launch(sim, dynamics.bias_forces, n,
               [s.qd, sim.gravity, m.link_parent, m.link_dof_start, m.link_dof_count, m.link_mass, s.link_transform,
               s.dof_anchor_world, s.dof_axis_world, s.link_moment, s.link_rot_inertia, c.link_force, c.link_torque],
               [s.link_spatial_velocity, s.link_bias_acceleration, s.link_wrench, s.bias_force]),
        launch_elements(sim, dynamics.bias_velocity_derivative, sim.character.nv,
               [s.qd, m.link_parent, m.link_subtree_end, m.link_dof_start, m.link_dof_count, m.link_mass, s.link_transform,
               s.dof_anchor_world, s.dof_axis_world, s.link_moment, s.link_rot_inertia, s.link_spatial_velocity],
               [s.dof_bias_acceleration, s.dof_wrench, s.bias_velocity_derivative]),
        launch(sim, dynamics.composite_inertias, n, [m.link_parent, m.link_mass, s.link_moment, s.link_rot_inertia],
               [s.composite_mass, s.composite_moment, s.composite_inertia]),
        launch_elements(sim, dynamics.mass_matrix, sim.character.nv,
               [m.link_parent, m.link_subtree_end, m.link_dof_start, m.link_dof_count, m.dof_armature, s.link_transform, s.dof_anchor_world,
               s.dof_axis_world, s.composite_mass, s.composite_moment, s.composite_inertia],
               [s.mass_matrix]),
    ]


def record_substep(sim) -> list:
    """One substep; expects the kinematics of the current q and leaves those of the new one."""
    m, s, c, n, h = sim.model, sim.state, sim.control, sim.num_envs, sim.timestep
    launches = record_dynamics(sim)
    if sim.conserve_momentum:
        launches.append(launch(sim, integrate.momentum_target, n,
                               [sim.gravity, h, m.link_mass, s.link_moment, s.link_rot_inertia, s.link_spatial_velocity,
                               c.link_force, c.link_torque],
                               [sim.target_momentum]))
    launches += [
        launch_elements(sim, dynamics.stable_pd, sim.character.nv,
               [s.q, s.qd, s.bias_force, c.target, c.stiffness, c.damping, m.dof_stiffness_max, m.dof_damping_max,
               m.dof_torque_limit, m.dof_damping, m.dof_spring_stiffness, m.dof_spring_ref, h],
               [sim.servo_torque, sim.servo_gain, sim.inertia_diagonal, sim.rhs]),
        launch_elements(sim, dynamics.implicit_matrix, sim.character.nv,
               [m.dof_parent, s.mass_matrix, sim.inertia_diagonal, s.bias_velocity_derivative, sim.implicit_coriolis * h, sim.rhs],
               [sim.factor, sim._free_velocity_column]),
        launch_eliminating(sim, dynamics.implicit_factor_solve, [m.dof_parent, m.dof_path, m.dof_depth, s.qd, h],
                           [sim.factor, sim._free_velocity_column]),
    ]
    if sim.num_projectiles:
        launches.append(launch_elements(sim, integrate.projectile_free_velocity, sim.num_projectiles,
                               [sim.gravity, h, sim.projectile_velocity_array, sim.projectile_active_array],
                               [sim.free_velocity]))
    velocity = sim.free_velocity
    servos = sim.character.num_dofs > 0
    if sim.contacts:
        launches += record_contacts(sim)
    if servos or sim.contacts:
        launches += record_solve(sim)
        velocity = sim.velocity
    if servos:
        launches.append(launch_elements(sim, dynamics.applied_servo_torque, sim.character.num_dofs,
                               [s.qd, velocity, sim.servo_torque, sim.servo_gain, sim.row_active, sim.row_impulse, h],
                               [sim.applied_torque_array]))
    if sim.contacts:
        launches.append(launch(sim, contact_rows.store_contact_impulses, n,
                               [sim.contact_slot, sim.contact_count, sim.row_impulse, sim.num_dof_rows],
                               [sim.slot_impulse]))
        if sim.conserve_momentum:
            launches.append(launch(sim, contact_rows.external_contact_momentum, n,
                                   [sim.contact_slot, sim.contact_count, sim.row_impulse, sim.num_dof_rows,
                                   sim.slots.body_a, sim.slots.body_b, sim.slot_point_a, sim.slot_point_b,
                                   sim.slot_normal, m.link_mass, s.link_moment, s.link_transform],
                                   [sim.target_momentum]))
    launches.append(launch(sim, integrate.integrate, n, [h, velocity], [s.q, s.qd]))
    if sim.num_projectiles:
        launches.append(launch_elements(sim, integrate.integrate_projectiles, sim.num_projectiles,
                               [h, velocity, sim.projectile_active_array],
                               [sim.projectile_velocity_array, sim.projectile_transform_array]))
    launches += record_kinematics(sim)
    if sim.conserve_momentum:
        launches.append(launch(sim, integrate.momentum_projection, n,
                               [sim.target_momentum, m.link_parent, m.link_dof_start, m.link_dof_count,
                               m.link_mass, s.link_transform, s.dof_anchor_world, s.dof_axis_world, s.link_moment,
                               s.link_rot_inertia],
                               [s.link_spatial_velocity, s.qd]))
    return launches


def record_solve(sim) -> list:
    """The constraint solve of a substep that has rows (servos or contacts), into sim.velocity: 2 × ([joint-
    limit rows] → servo rows → constraint response U⁻¹Jᵀ and L⁻ᵀJᵀ → J G⁻¹Jᵀ → servo Schur complement and condensation → PGS →
    applied impulses → U⁻¹Jᵀλ → constrained velocity), the first pass predicted from the free velocity, the
    second from the first's (its Delassus matrix rebuilt only where it added rows, else the first's swept
    again); with servos a third for the servo rows past their limits (the same solve again, for the envs
    that got some)."""
    m, s, n, h = sim.model, sim.state, sim.num_envs, sim.timestep
    servos = sim.character.num_dofs > 0
    limits = sim.joint_limits and servos
    launches = []
    passes = ((0, sim.free_velocity), (1, sim.velocity)) + (((2, sim.velocity),) if servos else ())
    for refine, predicted in passes:
        if limits and refine < 2:
            launches.append(launch(sim, constraints.joint_limit_rows, n,
                                   [s.q, s.qd, predicted, refine, m.dof_lower, m.dof_upper, h, sim.limit_time_constant,
                                   LIMIT_DAMPING_RATIO, LIMIT_IMPEDANCE],
                                   [sim.limit_side, sim.row_active, sim.row_reference_velocity, sim.row_impedance,
                                   sim.row_impulse, sim.rows_added]))
        if servos:
            launches.append(launch_eliminating(sim, servo_limits.servo_rows,
                                   [s.qd, predicted, refine, int(limits), sim.servo_torque, sim.servo_gain, m.dof_torque_limit,
                                   m.dof_armature, m.dof_parent, m.dof_path, m.dof_depth, s.mass_matrix,
                                   s.bias_velocity_derivative, sim.inertia_diagonal, sim.implicit_coriolis * h, h,
                                   sim.servo_unloaded, sim.servo_count],
                                   [sim.row_active, sim.row_reference_velocity, sim.row_impedance, sim.row_impulse,
                                   sim.rows_changed, sim.rows_added]))
        launches += [
            launch(sim, constraints.gather_rows, n, [sim.row_active, sim.rows_added], [sim.row_index, sim.row_count]),
            launch(sim, constraints.constraint_response, (n, constraints.ROW_LANES),
                   [m.dof_parent, m.dof_path, m.dof_depth, sim.factor, sim.limit_side, sim.row_jacobian, sim.projectile_mass,
                   sim.projectile_size, sim.num_dof_rows, sim.rows_added, sim.row_index, sim.row_count,
                   sim._free_velocity_column, sim.row_reference_velocity],
                   [sim.row_bias, sim.right_response, sim.left_response, sim.left_support, sim.left_count, sim.right_extent]),
            launch(sim, constraints.delassus_matrix, (n, constraints.ROW_LANES),
                   [sim.rows_added, sim.row_index, sim.row_count, sim.num_dof_rows, sim.right_response, sim.left_response, sim.left_support,
                   sim.left_count, sim.right_extent], [sim.delassus]),
        ]
        if servos:
            launches += [
                launch(sim, servo_limits.servo_schur, n,
                       [sim.row_index, sim.row_count, sim.servo_gain, h, sim.num_dof_rows, sim.rows_added, sim.delassus],
                       [sim.servo_schur, sim.servo_columns]),
                launch(sim, servo_limits.servo_condensation, (n, constraints.ROW_LANES),
                       [sim.row_index, sim.row_count, sim.servo_gain, sim.num_dof_rows, sim.rows_added, sim.servo_schur,
                       sim.servo_columns, sim.servo_solve],
                       [sim.row_bias, sim.delassus]),
            ]
        launches += [
            launch_eliminating(sim, constraints.projected_gauss_seidel,
                               [sim.row_index, sim.row_count, sim.row_bias, sim.row_impedance, sim.delassus,
                               sim.pgs_iterations, sim.num_dof_rows, sim.friction, sim.servo_gain, m.dof_torque_limit,
                               h, sim.rows_changed, sim.gathered_impulse, sim.gathered_residual], [sim.row_impulse]),
            launch(sim, constraints.applied_impulses, (n, constraints.ROW_LANES),
                   [sim.row_index, sim.row_count, sim.row_impulse, sim.row_bias, sim.delassus, sim.servo_gain, h,
                   sim.num_dof_rows, sim.rows_changed], [sim.applied_impulse]),
            launch(sim, constraints.impulse_response, (n, constraints.ROW_LANES),
                   [sim.rows_changed, sim.row_count, sim.right_response, sim.applied_impulse, sim.free_velocity,
                   sim.character.nv], [sim.velocity]),
            launch(sim, constraints.constrained_velocity, n,
                   [m.dof_parent, sim.factor, sim.free_velocity, sim.rows_changed], [sim._velocity_column]),
        ]
    return launches


def contact_reach(sim) -> float:
    """The distance within which a slot can become a contact row this substep (contact_rows' candidates)."""
    return sim.contact_margin + SPECULATIVE_SPEED * sim.timestep


def record_collision(sim) -> list:
    """Collision slots at the current poses."""
    s, n, sl = sim.state, sim.num_envs, sim.slots
    use_heightfield, heights, cell, offsets = sim._heightfield
    slot_outputs = [sim.slot_point_a, sim.slot_point_b, sim.slot_normal, sim.slot_distance]
    launches = [launch_elements(sim, contact_kernels.ground_contacts, sl.num_ground,
                       [s.link_transform, sl.ground_link, sl.ground_point, sl.ground_radius, use_heightfield,
                       sim.ground_normal, sim.ground_offset, heights, cell, offsets], slot_outputs)]
    if sl.num_pairs:
        launches.append(launch_elements(sim, contact_kernels.pair_contacts, sl.num_pairs,
                               [s.link_transform, sl.pair_link_a, sl.pair_link_b, sl.segment_start, sl.segment_end,
                               sl.segment_radius, sl.shape_kind, sl.shape_transform, sl.shape_size, sl.ranges["self"].start,
                               contact_reach(sim)],
                               slot_outputs))
    if sim.num_projectiles:
        launches.append(launch_elements(sim, contact_kernels.projectile_contacts, sim.num_projectiles * sl.projectile_entries,
                               [s.link_transform, sim.projectile_transform_array, sim.projectile_size,
                               sim.projectile_active_array, sl.projectile_kind, sl.projectile_link, sl.projectile_corner,
                               sl.projectile_segment_start, sl.projectile_segment_end, sl.projectile_segment_radius,
                               sl.projectile_shape_kind, sl.projectile_shape_transform, sl.projectile_shape_size,
                               use_heightfield, sim.ground_normal, sim.ground_offset, heights, cell, offsets,
                               sl.ranges["projectile"].start],
                               slot_outputs))
    return launches


def record_contacts(sim) -> list:
    """Collision slots at the current poses, then the contact rows of the slots within reach."""
    m, s, n, sl = sim.model, sim.state, sim.num_envs, sim.slots
    bodies = [sl.body_a, sl.body_b, sim.slot_point_a, sim.slot_point_b, sim.slot_normal, sim.slot_distance, m.link_parent,
              m.link_dof_start, m.link_dof_count, s.link_transform, s.dof_anchor_world, s.dof_axis_world,
              sim.projectile_transform_array, s.link_spatial_velocity, s.link_bias_acceleration, sim.gravity]
    lanes = (n, constraints.ROW_LANES)
    rows = [
        launch(sim, contact_rows.contact_candidates, lanes,
               [sim.projectile_velocity_array, sim.free_velocity] + bodies + [sim.contact_margin, contact_reach(sim), sim.timestep],
               [sim.slot_candidate]),
        launch(sim, contact_rows.contact_compaction, n, [sim.slot_candidate, sim.num_dof_rows],
               [sim.contact_slot, sim.contact_count, sim.row_active, sim.row_impulse, sim.contact_overflow]),
        launch(sim, contact_rows.contact_rows, lanes,
               [s.qd, sim.projectile_velocity_array] + bodies + [sim.timestep, sim.contact_time_constant,
               CONTACT_DAMPING_RATIO, CONTACT_IMPEDANCE, sim.num_dof_rows, sim.slot_impulse, sim.contact_slot, sim.contact_count],
               [sim.row_jacobian, sim.row_active, sim.row_reference_velocity, sim.row_impedance, sim.row_impulse]),
    ]
    # Every substep's distances enter the running minimum: a control step's last pose alone misses most.
    deepest = launch_elements(sim, contact_kernels.track_deepest, sim.slot_distance.shape[1], [sim.slot_distance], [sim.slot_deepest])
    return record_collision(sim) + [deepest] + rows


def record_velocities(sim) -> list:
    m, s = sim.model, sim.state
    return [
        launch(sim, kinematics_kernels.link_velocities, sim.num_envs,
               [s.qd, m.link_parent, m.link_dof_start, m.link_dof_count, s.link_transform, s.dof_anchor_world,
               s.dof_axis_world],
               [s.link_linear_velocity, s.link_angular_velocity]),
    ]

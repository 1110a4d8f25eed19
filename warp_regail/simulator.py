"""One control step = `substeps` physics substeps of the kernel pipeline, on every env at once:

    RNEA bias C → ∂C/∂qd → CRBA H → [momentum target] → stable PD → LU of G = H~ + θh ∂C/∂qd and the free
    velocity → [cubes' free velocity] → [collision slots → contact rows] → 2 × (joint-limit rows →
    constraint response G⁻¹Jᵀ, J G⁻¹Jᵀ → PGS → constrained velocity) → [contact impulses kept as warm
    starts, external ones added to the momentum target] → semi-implicit Euler of the character [and
    the cubes] → FK → spatial inertias → [momentum projection]

then link velocities, so that poses and velocities describe the final state. All
buffers are allocated here; a step allocates nothing. On CUDA the control step is captured once in a
CUDA graph and replayed; on CPU the recorded launches are replayed directly. Everything runs on Warp's
current stream: a torch loop on CUDA that reads the zero-copy views should run inside
`wp.ScopedStream(wp.stream_from_torch(device))` (or synchronise) so that both are ordered.

Projectile cubes are free rigid bodies whose velocities (world linear, world angular; 6 per cube) follow
the character's nv in the velocity vectors of the constraint solve, so that one PGS handles their
contacts with the terrain and with the links in the same metric.
"""

from __future__ import annotations

import numpy as np
import torch
import warp as wp

from .character import Character, load_character
from .contacts import ContactSlots
from .kernels import constraints, dynamics, integrate
from .kernels import contacts as contact_kernels
from .kernels import kinematics as kinematics_kernels
from .model import Control, Model, State
from .terrain import Terrain, TerrainConfig

# Joint-limit softness: the stiffest MuJoCo allows (time constant 2h, its refsafe bound), critically damped,
# and a high impedance; with these a servo at kp_max driving up to 1 rad past a limit holds within
# JOINT_LIMIT_TOLERANCE (constraints.py derives the static bound Δ/25; tests check it under dynamics).
LIMIT_DAMPING_RATIO = 1.0
LIMIT_IMPEDANCE = 0.99
CONTACT_TIME_CONSTANT = 0.01  # s: half MuJoCo's default solref; with 0.02 s servos at kp_max pushed a hand 4 cm into the ground
CONTACT_DAMPING_RATIO = 1.0
CONTACT_IMPEDANCE = 0.98  # above MuJoCo's default solimp (0.9-0.95): steady penetration scales with (1 - d) / d²
CONTACT_MARGIN = 0.02  # m: slots this close to touching become (speculative) rows
MAX_CONTACTS = 48  # per env: fixed rows keep the step graph-capturable (a ragdoll lying on rough ground uses ~35)
PROJECTILE_CONTACTS = 16  # more rows per cube
SPECULATIVE_SPEED = 25.0  # m/s: slots approaching faster than this may cross the margin within one step unseen
JOINT_LIMIT_TOLERANCE = 0.05  # rad
PGS_ITERATIONS = 20


def _as_array(value, shape: tuple, name: str) -> np.ndarray | torch.Tensor:
    if isinstance(value, torch.Tensor):
        value = value.detach()
    else:
        value = np.asarray(value, dtype=np.float32)
    if tuple(value.shape) != shape:
        raise ValueError(f"{name} has shape {tuple(value.shape)}, expected {shape}")
    return value


def _assign(destination: wp.array, value):
    if isinstance(value, torch.Tensor):
        wp.copy(destination, wp.from_torch(value.to(torch.float32).contiguous(), dtype=destination.dtype))
    else:
        destination.assign(value.astype(np.float32))


class Simulator:
    """Articulated characters in generalised coordinates (MuJoCo's qpos/qvel layout), num_envs copies.

    `timestep` is the physics substep h (s); a control step is `substeps` of them. `fixed_gains` is the
    paper's ablation: every servo at half its maximal stiffness and damping, whatever set_targets says.
    `implicit_coriolis` θ puts θ·h·∂C/∂qd into the step matrix G (kernels/dynamics.py): 0 is MuJoCo's Euler
    integrator, 1 its `implicit` one (Newton linearisation), ½ (default) evaluates the Coriolis and
    centrifugal forces as B(qd, qd⁺), the bilinear form of C between the old and new velocity, which is the
    energy-consistent choice and the one that stays stable with undamped servos at kp_max (measured).
    `conserve_momentum` restores Newton's total momentum after each substep (integrate.momentum_projection);
    without it, and with servos off, a substep is exactly MuJoCo's integrator of the same θ.
    `projectiles` cubes per env (contacts only) are parked until set_projectiles throws them.
    """

    def __init__(self, character: Character | str, num_envs: int, device: str | None = None, timestep: float = 1.0 / 240.0,
                 substeps: int = 8, fixed_gains: bool = False, gravity: bool = True, joint_limits: bool = True,
                 implicit_coriolis: float = 0.5, conserve_momentum: bool = True, limit_time_constant: float | None = None,
                 pgs_iterations: int = PGS_ITERATIONS, contacts: bool = False, terrain: Terrain | None = None,
                 ground_normal=(0.0, 0.0, 1.0), ground_offset: float = 0.0, friction: float = 1.0, self_collision: bool = True,
                 contact_time_constant: float = CONTACT_TIME_CONSTANT, contact_margin: float = CONTACT_MARGIN,
                 max_contacts: int | None = None, projectiles: int = 0):
        if isinstance(character, str):
            character = load_character(character)
        if num_envs < 1 or substeps < 1 or timestep <= 0.0:
            raise ValueError(f"need num_envs >= 1, substeps >= 1, timestep > 0 (got {num_envs}, {substeps}, {timestep})")
        self.character = character
        self.num_envs = num_envs
        self.timestep = float(timestep)
        self.substeps = int(substeps)
        self.fixed_gains = fixed_gains
        self.joint_limits = joint_limits
        self.conserve_momentum = conserve_momentum
        if not 0.0 <= implicit_coriolis <= 1.0:
            raise ValueError(f"implicit_coriolis must be in [0, 1], got {implicit_coriolis}")
        self.implicit_coriolis = float(implicit_coriolis)
        self.limit_time_constant = 2.0 * self.timestep if limit_time_constant is None else float(limit_time_constant)
        if self.limit_time_constant < 2.0 * self.timestep * (1.0 - 1e-6):
            raise ValueError(f"limit_time_constant {self.limit_time_constant} s is below 2·timestep = {2 * self.timestep} s (unstable)")
        self.pgs_iterations = int(pgs_iterations)
        self.gravity = wp.vec3(*(character.gravity if gravity else (0.0, 0.0, 0.0)))
        self.model = Model.from_character(character, num_envs, device)
        self.device = self.model.device
        self.state = State.zeros(self.model)
        self.control = Control.zeros(self.model)
        n, nv, dofs = num_envs, character.nv, max(character.num_dofs, 1)
        self.contacts = contacts
        if projectiles < 0 or (projectiles and not contacts):
            raise ValueError(f"projectiles ({projectiles}) must be >= 0 and need contacts=True")
        self.num_projectiles = int(projectiles)
        if max_contacts is None:
            max_contacts = MAX_CONTACTS + PROJECTILE_CONTACTS * self.num_projectiles
        if contacts:
            if contact_time_constant < 2.0 * self.timestep * (1.0 - 1e-6):
                raise ValueError(f"contact_time_constant {contact_time_constant} s is below 2·timestep = {2 * self.timestep} s (unstable)")
            if friction < 0.0 or max_contacts < 1 or contact_margin < 0.0:
                raise ValueError(f"need friction >= 0, max_contacts >= 1, contact_margin >= 0 (got {friction}, {max_contacts}, {contact_margin})")
        self.friction, self.contact_time_constant, self.contact_margin = float(friction), float(contact_time_constant), float(contact_margin)
        normal = np.asarray(ground_normal, dtype=np.float64)
        self.ground_normal, self.ground_offset = wp.vec3(*(normal / np.linalg.norm(normal))), float(ground_offset)
        self.terrain = terrain
        self.num_limit_rows = dofs  # one joint-limit row per DOF, then three rows (normal, two friction) per contact
        rows = dofs + (3 * max_contacts if contacts else 0)
        columns = nv + 6 * self.num_projectiles  # the character's velocities, then each cube's

        def zeros(shape, dtype=float):
            return wp.zeros(shape, dtype=dtype, device=self.device)

        self.applied_torque_array = zeros((n, dofs))
        self.inertia_diagonal = zeros((n, nv))
        self.rhs = zeros((n, nv))
        self.factor = zeros((n, nv, nv))
        self.free_velocity = zeros((n, columns))
        self._free_velocity_column = self.free_velocity.reshape((n, columns, 1))  # the solve works on a column
        self.velocity = zeros((n, columns))
        self.limit_side = zeros((n, dofs), int)
        self.row_jacobian = zeros((n, rows, columns))
        self.row_active = zeros((n, rows), int)
        self.row_reference_velocity = zeros((n, rows))
        self.row_impedance = zeros((n, rows))
        self.row_impulse = zeros((n, rows))
        self.row_index = zeros((n, rows), int)
        self.row_bias = zeros((n, rows))
        self.response = zeros((n, columns, rows))
        self.delassus = zeros((n, rows, rows))
        self.target_momentum = zeros(n, wp.spatial_vector)
        k = self.num_projectiles
        self.projectile_transform_array = wp.array(np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (n, k, 1)).astype(np.float32),
                                                   dtype=wp.transform, device=self.device)
        self.projectile_velocity_array = zeros((n, 6 * k))
        self.projectile_size, self.projectile_mass = wp.ones((n, k), dtype=float, device=self.device), wp.ones((n, k), dtype=float, device=self.device)
        self.projectile_active_array = zeros((n, k), int)
        if contacts:
            self.slots = ContactSlots.from_character(character, self.device, self_collision, k)
            slots = self.slots.num_slots
            # Per slot: point on body a, point on body b, normal from b to a, signed distance (ContactSlots.ranges).
            self.slot_point_a, self.slot_point_b = zeros((n, slots), wp.vec3), zeros((n, slots), wp.vec3)
            self.slot_normal, self.slot_distance = zeros((n, slots), wp.vec3), zeros((n, slots))
            self.contact_slot, self.contact_count = zeros((n, max_contacts), int), zeros(n, int)
            self.slot_impulse = zeros((n, slots), wp.vec3)
            self.slot_deepest = wp.full((n, slots), contact_kernels.FAR, dtype=float, device=self.device)
            flat = terrain or Terrain(TerrainConfig(kind="flat", size_m=1.0, cell_m=0.5), n, self.device)
            self._heightfield = (int(terrain is not None), flat.heights, flat.cell, flat.offsets)
        if fixed_gains:
            self.control.stiffness.assign(np.tile(0.5 * character.dof_array("stiffness_max"), (n, 1)).astype(np.float32))
            self.control.damping.assign(np.tile(0.5 * character.dof_array("damping_max"), (n, 1)).astype(np.float32))
        self._kinematics = self._record_kinematics()
        self._dynamics = self._record_dynamics()
        self._substep = self._record_substep()
        self._velocities = self._record_velocities()
        self._collision = self._record_collision() if contacts else []
        self._control_step = self._substep * self.substeps + self._velocities
        self._graph = None
        self._stepped = False
        self._views = {}
        self._run(self._kinematics + self._velocities)

    # -- recorded launches
    def _launch(self, kernel, dim, inputs, outputs=()):
        return wp.launch(kernel, dim=dim, inputs=inputs, outputs=list(outputs), device=self.device, record_cmd=True)

    def _record_kinematics(self) -> list:
        """FK and spatial inertias at the current q."""
        m, s, n = self.model, self.state, self.num_envs
        return [
            self._launch(kinematics_kernels.forward_kinematics, n,
                         [s.q, m.link_parent, m.link_pos, m.link_rot, m.link_anchor, m.link_dof_start, m.link_dof_count, m.dof_axis],
                         [s.link_transform, s.joint_anchor_world, s.dof_axis_world]),
            self._launch(dynamics.spatial_inertias, (n, m.num_links),
                         [s.link_transform, m.link_mass, m.link_com, m.link_inertia], [s.link_moment, s.link_rot_inertia]),
        ]

    def _record_dynamics(self) -> list:
        """C, ∂C/∂qd and H at the current state (kinematics already evaluated)."""
        m, s, c, n = self.model, self.state, self.control, self.num_envs
        return [
            self._launch(dynamics.bias_forces, n,
                         [s.qd, self.gravity, m.link_parent, m.link_dof_start, m.link_dof_count, m.link_mass, s.link_transform,
                          s.joint_anchor_world, s.dof_axis_world, s.link_moment, s.link_rot_inertia, c.link_force, c.link_torque],
                         [s.link_spatial_velocity, s.link_bias_acceleration, s.link_wrench, s.bias_force]),
            self._launch(dynamics.bias_velocity_derivative, n,
                         [s.qd, m.link_parent, m.link_dof_start, m.link_dof_count, m.link_mass, s.link_transform,
                          s.joint_anchor_world, s.dof_axis_world, s.link_moment, s.link_rot_inertia, s.link_spatial_velocity],
                         [s.dof_bias_acceleration, s.dof_wrench, s.bias_velocity_derivative]),
            self._launch(dynamics.mass_matrix, n,
                         [m.link_parent, m.link_dof_start, m.link_dof_count, m.link_mass, m.dof_armature, s.link_transform,
                          s.joint_anchor_world, s.dof_axis_world, s.link_moment, s.link_rot_inertia],
                         [s.composite_mass, s.composite_moment, s.composite_inertia, s.mass_matrix]),
        ]

    def _record_substep(self) -> list:
        """One substep; expects the kinematics of the current q and leaves those of the new one."""
        m, s, c, n, h = self.model, self.state, self.control, self.num_envs, self.timestep
        launches = self._record_dynamics()
        if self.conserve_momentum:
            launches.append(self._launch(integrate.momentum_target, n,
                                         [self.gravity, h, m.link_mass, s.link_moment, s.link_rot_inertia, s.link_spatial_velocity,
                                          c.link_force, c.link_torque],
                                         [self.target_momentum]))
        launches += [
            self._launch(dynamics.stable_pd, (n, self.character.nv),
                         [s.q, s.qd, s.bias_force, c.target, c.stiffness, c.damping, m.dof_stiffness_max, m.dof_damping_max,
                          m.dof_torque_limit, m.dof_damping, h],
                         [self.applied_torque_array, self.inertia_diagonal, self.rhs]),
            self._launch(dynamics.implicit_factor_solve, n,
                         [m.dof_parent, s.mass_matrix, self.inertia_diagonal, s.bias_velocity_derivative, self.implicit_coriolis * h, self.rhs,
                          s.qd, h],
                         [self.factor, self._free_velocity_column]),
        ]
        if self.num_projectiles:
            launches.append(self._launch(integrate.projectile_free_velocity, (n, self.num_projectiles),
                                         [self.gravity, h, self.projectile_velocity_array, self.projectile_active_array],
                                         [self.free_velocity]))
        velocity = self.free_velocity
        limits = self.joint_limits and self.character.num_dofs > 0
        if self.contacts:
            launches += self._record_contacts()
        if limits or self.contacts:
            for refine, predicted in ((0, self.free_velocity), (1, self.velocity)):
                if limits:
                    launches.append(self._launch(constraints.joint_limit_rows, n,
                                                 [s.q, s.qd, predicted, refine, m.dof_lower, m.dof_upper, h, self.limit_time_constant,
                                                  LIMIT_DAMPING_RATIO, LIMIT_IMPEDANCE],
                                                 [self.limit_side, self.row_jacobian, self.row_active, self.row_reference_velocity,
                                                  self.row_impedance, self.row_impulse]))
                launches += [
                    self._launch(constraints.constraint_response, n,
                                 [m.dof_parent, self.factor, self.row_jacobian, self.row_active, self.projectile_mass,
                                  self.projectile_size],
                                 [self.response, self.delassus]),
                    self._launch(constraints.projected_gauss_seidel, n,
                                 [self.free_velocity, self.row_jacobian, self.row_active, self.row_reference_velocity,
                                  self.row_impedance, self.delassus, self.pgs_iterations, self.num_limit_rows, self.friction],
                                 [self.row_index, self.row_bias, self.row_impulse]),
                    self._launch(constraints.constrained_velocity, (n, self.velocity.shape[1]),
                                 [self.free_velocity, self.row_active, self.row_impulse, self.response], [self.velocity]),
                ]
            velocity = self.velocity
        if self.contacts:
            launches.append(self._launch(constraints.store_contact_impulses, n,
                                         [self.contact_slot, self.contact_count, self.row_impulse, self.num_limit_rows],
                                         [self.slot_impulse]))
            if self.conserve_momentum:
                launches.append(self._launch(constraints.external_contact_momentum, n,
                                             [self.contact_slot, self.contact_count, self.row_impulse, self.num_limit_rows,
                                              self.slots.body_a, self.slots.body_b, self.slot_point_a, self.slot_point_b,
                                              self.slot_normal, m.link_mass, s.link_moment, s.link_transform],
                                             [self.target_momentum]))
        launches.append(self._launch(integrate.integrate, n, [h, velocity], [s.q, s.qd]))
        if self.num_projectiles:
            launches.append(self._launch(integrate.integrate_projectiles, (n, self.num_projectiles),
                                         [h, velocity, self.projectile_active_array],
                                         [self.projectile_velocity_array, self.projectile_transform_array]))
        launches += self._record_kinematics()
        if self.conserve_momentum:
            launches.append(self._launch(integrate.momentum_projection, n,
                                         [self.target_momentum, m.link_parent, m.link_dof_start, m.link_dof_count,
                                          m.link_mass, s.link_transform, s.joint_anchor_world, s.dof_axis_world, s.link_moment,
                                          s.link_rot_inertia],
                                         [s.link_spatial_velocity, s.qd]))
        return launches

    def _record_collision(self) -> list:
        """Collision slots at the current poses."""
        m, s, n, sl = self.model, self.state, self.num_envs, self.slots
        use_heightfield, heights, cell, offsets = self._heightfield
        slot_outputs = [self.slot_point_a, self.slot_point_b, self.slot_normal, self.slot_distance]
        launches = [self._launch(contact_kernels.ground_contacts, (n, sl.num_ground),
                                 [s.link_transform, sl.ground_link, sl.ground_point, sl.ground_radius, use_heightfield,
                                  self.ground_normal, self.ground_offset, heights, cell, offsets], slot_outputs)]
        if sl.num_pairs:
            launches.append(self._launch(contact_kernels.pair_contacts, (n, sl.num_pairs),
                                         [s.link_transform, sl.pair_link_a, sl.pair_link_b, sl.segment_start, sl.segment_end,
                                          sl.segment_radius, sl.shape_kind, sl.shape_transform, sl.shape_size, sl.ranges["self"].start],
                                         slot_outputs))
        if self.num_projectiles:
            launches.append(self._launch(contact_kernels.projectile_contacts, (n, self.num_projectiles, sl.projectile_entries),
                                         [s.link_transform, self.projectile_transform_array, self.projectile_size,
                                          self.projectile_active_array, sl.projectile_kind, sl.projectile_link, sl.projectile_corner,
                                          sl.projectile_segment_start, sl.projectile_segment_end, sl.projectile_segment_radius,
                                          sl.projectile_shape_kind, sl.projectile_shape_transform, sl.projectile_shape_size,
                                          use_heightfield, self.ground_normal, self.ground_offset, heights, cell, offsets,
                                          sl.ranges["projectile"].start],
                                         slot_outputs))
        return launches

    def _record_contacts(self) -> list:
        """Collision slots at the current poses, then the contact rows of the slots within reach."""
        m, s, n, sl = self.model, self.state, self.num_envs, self.slots
        reach = self.contact_margin + SPECULATIVE_SPEED * self.timestep
        rows = self._launch(constraints.contact_rows, n,
                            [s.qd, self.projectile_velocity_array, self.free_velocity, sl.body_a, sl.body_b, self.slot_point_a,
                             self.slot_point_b, self.slot_normal, self.slot_distance, m.link_parent, m.link_dof_start,
                             m.link_dof_count, s.link_transform, s.joint_anchor_world, s.dof_axis_world,
                             self.projectile_transform_array, s.link_spatial_velocity, s.link_bias_acceleration, self.gravity,
                             self.contact_margin, reach, self.timestep, self.contact_time_constant,
                             CONTACT_DAMPING_RATIO, CONTACT_IMPEDANCE, self.num_limit_rows, self.slot_impulse],
                            [self.contact_slot, self.contact_count, self.row_jacobian, self.row_active, self.row_reference_velocity,
                             self.row_impedance, self.row_impulse])
        # Every substep's distances enter the running minimum: a control step's last pose alone misses most.
        deepest = self._launch(contact_kernels.track_deepest, self.slot_distance.shape, [self.slot_distance], [self.slot_deepest])
        return self._record_collision() + [deepest, rows]

    def _record_velocities(self) -> list:
        m, s = self.model, self.state
        return [
            self._launch(kinematics_kernels.link_velocities, self.num_envs,
                         [s.qd, m.link_parent, m.link_dof_start, m.link_dof_count, s.link_transform, s.joint_anchor_world,
                          s.dof_axis_world],
                         [s.link_linear_velocity, s.link_angular_velocity]),
        ]

    @staticmethod
    def _run(launches: list):
        for launch in launches:
            launch.launch()

    # -- stepping
    def substep(self):
        """One physics substep of length `timestep`, then poses and velocities of the new state."""
        self._run(self._substep + self._velocities)

    def step(self):
        """One control step: `substeps` physics substeps (one CUDA graph launch on CUDA after the first)."""
        if self._graph is None and self._stepped and wp.get_device(self.device).is_cuda:
            with wp.ScopedCapture(device=self.device, force_module_load=False) as capture:
                self._run(self._control_step)
            self._graph = capture.graph
        if self._graph is not None:
            wp.capture_launch(self._graph)
            return
        self._run(self._control_step)  # the first step loads every module, so that a later capture records launches only
        self._stepped = True

    # -- input
    def set_state(self, q, qd):
        """Generalised coordinates (num_envs, nq) and velocities (num_envs, nv), numpy or torch."""
        c = self.character
        q, qd = _as_array(q, (self.num_envs, c.nq), "q"), _as_array(qd, (self.num_envs, c.nv), "qd")
        _assign(self.state.q, q)
        _assign(self.state.qd, qd)
        self.row_impulse.zero_()  # constraint warm starts belong to the old state
        self.limit_side.zero_()
        self._run(self._kinematics + self._velocities)

    def collide(self):
        """Collision slots (contact_distance) at the current poses, outside the step: for checking a placement."""
        if not self.contacts:
            raise ValueError("collide needs a simulator with contacts=True")
        self._run(self._collision)

    def refresh(self):
        """Poses and velocities from q and qd, after writing them through the views."""
        self._run(self._kinematics + self._velocities)

    def reset_envs(self, reset):
        """After writing new q / qd for some envs through the views: forget those envs' constraint warm
        starts and bring every env's poses and velocities up to date. `reset` (num_envs,) is nonzero for
        the envs that were reset: a Warp int array, or numpy / torch."""
        if not isinstance(reset, wp.array):
            values = reset.detach().cpu().numpy() if isinstance(reset, torch.Tensor) else np.asarray(reset)
            reset = wp.array(values.astype(np.int32), dtype=int, device=self.device)
        if reset.shape != (self.num_envs,):
            raise ValueError(f"reset has shape {reset.shape}, expected ({self.num_envs},)")
        wp.launch(constraints.clear_warm_start, dim=self.row_impulse.shape, inputs=[reset], outputs=[self.limit_side, self.row_impulse],
                  device=self.device)
        self._run(self._kinematics + self._velocities)

    def set_targets(self, target, stiffness=None, damping=None):
        """Servo targets q* (rad), stiffness kp (N·m/rad) and damping kd (N·m·s/rad), each (num_envs, num_dofs).
        Gains are clamped to [0, max] per DOF; with fixed_gains they are ignored (half of max is used)."""
        shape = (self.num_envs, self.character.num_dofs)
        values = {"target": target} if self.fixed_gains else {"target": target, "stiffness": stiffness, "damping": damping}
        for name, value in values.items():
            if value is not None:
                _assign(getattr(self.control, name), _as_array(value, shape, name))

    def set_external_wrench(self, force, torque=None):
        """World-frame force (N) at each link's centre of mass and torque (N·m), each (num_envs, num_links, 3)."""
        shape = (self.num_envs, self.character.num_links, 3)
        force = _as_array(force, shape, "force")
        torque = np.zeros(shape, np.float32) if torque is None else _as_array(torque, shape, "torque")
        _assign(self.control.link_force, force)
        _assign(self.control.link_torque, torque)

    def set_projectiles(self, position, velocity, size, mass, angular_velocity=None, active=None):
        """Throw the cubes: centre position (m), velocity (m/s) and angular velocity (rad/s) in the world
        frame, each (num_envs, projectiles, 3); edge length (m) and mass (kg), each (num_envs, projectiles);
        `active` (num_envs, projectiles) is nonzero for the cubes in play (default: all), the others are parked."""
        k = self.num_projectiles
        if k == 0:
            raise ValueError("this simulator has no projectiles (Simulator(..., projectiles=K))")
        shape = (self.num_envs, k)

        def host(value, shape_of, name):
            value = _as_array(value, shape_of, name)
            return value.cpu().numpy() if isinstance(value, torch.Tensor) else value

        position, velocity = host(position, shape + (3,), "position"), host(velocity, shape + (3,), "velocity")
        spin = np.zeros(shape + (3,)) if angular_velocity is None else host(angular_velocity, shape + (3,), "angular_velocity")
        size, mass = host(size, shape, "size"), host(mass, shape, "mass")
        active = np.ones(shape) if active is None else host(active, shape, "active")
        if not (np.all(size > 0.0) and np.all(mass > 0.0)):
            raise ValueError("projectile size and mass must be > 0")
        identity = np.tile([0.0, 0.0, 0.0, 1.0], shape + (1,))
        self.projectile_transform_array.assign(np.concatenate([position, identity], axis=-1).astype(np.float32))
        self.projectile_velocity_array.assign(np.concatenate([velocity, spin], axis=-1).reshape(self.num_envs, 6 * k).astype(np.float32))
        self.projectile_size.assign(size.astype(np.float32))
        self.projectile_mass.assign(mass.astype(np.float32))
        self.projectile_active_array.assign((active != 0).astype(np.int32))

    # -- zero-copy torch views
    def _view(self, name: str, array: wp.array) -> torch.Tensor:
        if name not in self._views:
            self._views[name] = wp.to_torch(array)
        return self._views[name]

    @property
    def q(self) -> torch.Tensor:
        return self._view("q", self.state.q)

    @property
    def qd(self) -> torch.Tensor:
        return self._view("qd", self.state.qd)

    @property
    def link_transform(self) -> torch.Tensor:
        """(num_envs, num_links, 7): position, then quaternion x, y, z, w (Warp's order)."""
        return self._view("link_transform", self.state.link_transform)

    @property
    def link_linear_velocity(self) -> torch.Tensor:
        return self._view("link_linear_velocity", self.state.link_linear_velocity)

    @property
    def link_angular_velocity(self) -> torch.Tensor:
        return self._view("link_angular_velocity", self.state.link_angular_velocity)

    @property
    def applied_torque(self) -> torch.Tensor:
        """(num_envs, num_dofs) explicit servo torque of the last substep, clamped to ±torque_limit (N·m)."""
        return self._view("applied_torque", self.applied_torque_array)

    @property
    def projectile_transform(self) -> torch.Tensor:
        """(num_envs, projectiles, 7): cube centre, then quaternion x, y, z, w."""
        return self._view("projectile_transform", self.projectile_transform_array)

    @property
    def projectile_velocity(self) -> torch.Tensor:
        """(num_envs, projectiles, 6): world linear, then world angular velocity."""
        return self._view("projectile_velocity", self.projectile_velocity_array).view(self.num_envs, self.num_projectiles, 6)

    @property
    def projectile_active(self) -> torch.Tensor:
        return self._view("projectile_active", self.projectile_active_array)

    def contact_distance(self, kind: str = "ground") -> torch.Tensor:
        """(num_envs, slots) signed distances (m, negative = penetration) of one kind of collision slot
        ("ground", "self" or "projectile") at the poses the last substep started from."""
        self._check_kind(kind)
        return self._view("slot_distance", self.slot_distance)[:, self.slots.ranges[kind]]

    def deepest_contact_distance(self, kind: str = "ground") -> torch.Tensor:
        """(num_envs, slots) the least signed distance (m) each slot of one kind reached at the start of any
        substep since `clear_deepest` (or since construction)."""
        self._check_kind(kind)
        return self._view("slot_deepest", self.slot_deepest)[:, self.slots.ranges[kind]]

    def clear_deepest(self):
        self.slot_deepest.fill_(contact_kernels.FAR)

    def _check_kind(self, kind: str):
        if not self.contacts:
            raise ValueError("contact distances need a simulator with contacts=True")
        if kind not in self.slots.ranges:
            raise ValueError(f"unknown slot kind {kind!r}; expected one of {sorted(self.slots.ranges)}")

    # -- validation (numpy, float64; these launch outside the recorded step)
    def mass_matrix(self) -> np.ndarray:
        """H(q) with armature, (num_envs, nv, nv): MuJoCo's mj_fullM."""
        self._run(self._kinematics + self._dynamics)
        return self.state.mass_matrix.numpy().astype(np.float64)

    def bias_forces(self) -> np.ndarray:
        """C(q, qd) with gravity minus Jᵀ·external wrenches, (num_envs, nv): MuJoCo's qfrc_bias − xfrc term."""
        self._run(self._kinematics + self._dynamics)
        return self.state.bias_force.numpy().astype(np.float64)

    def forward_acceleration(self, tau) -> np.ndarray:
        """qdd = H⁻¹(τ − C) for generalised forces τ (num_envs, nv), without servos or constraints."""
        tau = _as_array(tau, (self.num_envs, self.character.nv), "tau")
        tau = tau.cpu().numpy() if isinstance(tau, torch.Tensor) else tau
        rhs = (np.asarray(tau, np.float64) - self.bias_forces()).astype(np.float32)
        n, nv = self.num_envs, self.character.nv
        qdd = wp.zeros((n, nv, 1), dtype=float, device=self.device)

        def zeros(*shape):
            return wp.zeros(shape, dtype=float, device=self.device)

        # The step's solve with no servo terms, θ = 0, qd = 0 and h = 1 returns H⁻¹ rhs.
        wp.launch(dynamics.implicit_factor_solve, dim=n, device=self.device,
                  inputs=[self.model.dof_parent, self.state.mass_matrix, zeros(n, nv), self.state.bias_velocity_derivative, 0.0,
                          wp.array(rhs, dtype=float, device=self.device), zeros(n, nv), 1.0],
                  outputs=[zeros(n, nv, nv), qdd])
        return qdd.numpy()[..., 0].astype(np.float64)

    def bias_velocity_derivative(self) -> np.ndarray:
        """∂C/∂qd, (num_envs, nv, nv): the term MuJoCo's implicit integrator puts into its step matrix."""
        self._run(self._kinematics + self._dynamics)
        return self.state.bias_velocity_derivative.numpy().astype(np.float64)

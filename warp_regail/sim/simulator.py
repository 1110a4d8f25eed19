"""The simulator: `num_envs` copies of a character, all buffers allocated once (a step allocates
nothing), one control step = `substeps` physics substeps of the recorded pipeline (pipeline.py), then
link velocities, so that poses and velocities describe the final state. On CUDA the control step is
captured once in a CUDA graph and replayed; on CPU the recorded launches are replayed directly.
Everything runs on Warp's current stream: a torch loop on CUDA that reads the zero-copy views should run
inside `wp.ScopedStream(wp.stream_from_torch(device))` (or synchronise) so that both are ordered.

Projectile cubes are free rigid bodies whose velocities (world linear, world angular; 6 per cube) follow
the character's nv in the velocity vectors of the constraint solve, so that one PGS handles their
contacts with the terrain and with the links in the same metric. The validation helpers (H, C, q̈,
∂C/∂qd against MuJoCo) are in oracle.py.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import torch
import warp as wp

from ..assets.character import Character
from ..assets.reader import load_character
from .contacts import ContactSlots
from .fused import control_step_kernel
from ..kernels import constraints
from ..kernels import contacts as contact_kernels
from . import pipeline
from .model import Control, Model, State, per_env_zeros
from .oracle import Oracle, as_array
from .terrain import Terrain, TerrainConfig

CONTACT_TIME_CONSTANT = 0.01  # s: half MuJoCo's default solref; with 0.02 s servos at kp_max pushed a hand 4 cm into the ground
CONTACT_MARGIN = 0.02  # m: slots this close to touching become (speculative) rows
MAX_CONTACTS = 48  # per env: fixed rows keep the step graph-capturable (a ragdoll lying on rough ground uses ~35)
PROJECTILE_CONTACTS = 16  # more rows per cube
JOINT_LIMIT_TOLERANCE = 0.05  # rad: what the joint-limit rows hold (pipeline.LIMIT_*)
PGS_ITERATIONS = 20
BLOCK_DIM_CUDA = 32  # threads per block on CUDA: ×2.25 over 256 at 4096 envs without contacts on an H100 (issue 13)
BLOCK_DIM_DEFAULT = 256  # Warp's default (the only block size its CPU backend knows of)
MAX_LANES = 1024  # Simulator(lanes=...): a CUDA block's most threads
WARP_THREADS = 32  # Simulator(lanes=L < 32): 32 // L envs share a block, one warp, whose barrier is cheap
RANGES_PER_THREAD = 4  # Simulator(threads=...): env ranges per thread, for balance (envs differ in cost)
PGS_VARIANTS = ("thread", "block")  # Simulator(pgs=...): one thread per env, or a block of threads per env


def _column(array: wp.array) -> wp.array:
    """A (envs, k) array as (envs, k, 1), in its own memory order (reshape needs a contiguous one)."""
    return wp.array(ptr=array.ptr, dtype=array.dtype, shape=array.shape + (1,), strides=array.strides + (array.strides[1],),
                    device=array.device)


def _assign(destination: wp.array, value):
    if isinstance(value, torch.Tensor):
        wp.copy(destination, wp.from_torch(value.to(torch.float32).contiguous(), dtype=destination.dtype))
    else:
        destination.assign(value.astype(np.float32))


class Simulator(Oracle):
    """Articulated characters in generalised coordinates (MuJoCo's qpos/qvel layout), num_envs copies.

    `timestep` is the physics substep h (s); a control step is `substeps` of them. `fixed_gains` is the
    paper's ablation: every servo at half its maximal stiffness and damping, whatever set_targets says.
    `implicit_coriolis` θ puts θ·h·∂C/∂qd into the step matrix G (kernels/dynamics.py): 0 is MuJoCo's Euler
    integrator, 1 its `implicit` one (Newton linearisation), ½ (default) evaluates the Coriolis and
    centrifugal forces as B(qd, qd⁺), the bilinear form of C between the old and new velocity, which is the
    energy-consistent choice and the one that stays stable with undamped servos at kp_max (measured).
    `conserve_momentum` restores Newton's total momentum after each substep (integrate.momentum_projection);
    without it, and with servos off, a substep is exactly MuJoCo's integrator of the same θ.
    `contact_time_constant` None is CONTACT_TIME_CONSTANT, or 2·timestep where that is longer (stability).
    `projectiles` cubes per env (contacts only) are parked until set_projectiles throws them.
    `block_dim` is the threads per block of every recorded launch; None: BLOCK_DIM_CUDA on CUDA (one thread
    per env runs long, so small blocks spread the envs over more SMs), Warp's default on CPU.
    `pgs` picks the PGS kernel (None: "block" on CUDA, where one thread's dependent loads of n² Delassus
    entries per sweep are what a solve waits on, "thread" on CPU, where a block is one lane anyway):
    "thread" (one thread per env) or "block" (constraints.PGS_LANES threads per env
    share each changed row's residual updates and the tree eliminations; the same bits on the CPU, within float
    rounding on CUDA; one lane on CPU unless wp.config.enable_cpu_blocks was set when the simulator was built).
    `env_minor` stores the per-env arrays with the env index fastest (model.per_env_zeros) and runs the kernels
    of a thread per (env, element) env-fastest (kernels/threads.py); the arrays the solve's lanes of one env
    index by row stay env-major. The same step, bitwise, in another memory order (issue 13: a warp of one
    thread per env then loads one run of consecutive addresses instead of 32 scattered ones).
    `fused` runs a control step as one kernel, a thread per env running every stage's body in order (sim/fused.py,
    generated from the recorded launches; the thread PGS in place of the block one): bitwise the same step on the
    CPU, one launch instead of ~50 per substep; one compiled kernel per set of stages that run (contacts, cubes...),
    shared by characters and rates (about 9 s on a CPU, cached after).
    `substep()` still replays the separate launches. `lanes` (fused) runs it with that many threads per env instead
    of one (sim/fused.py: elements and row items over the lanes, a barrier after each stage; the same bits), in
    blocks of one warp (WARP_THREADS // lanes envs) or of one env (lanes ≥ WARP_THREADS, the only blocks that run
    the block PGS); on the CPU one lane unless wp.config.enable_cpu_blocks. `max_registers` (fused, CUDA) caps the
    fused kernel's registers per thread. `threads` (fused, CPU) splits the envs of a control step into
    RANGES_PER_THREAD ranges per thread, each stepped by a launch of its own, `threads` at a time: the same step,
    on as many cores.
    """

    def __init__(self, character: Character | str, num_envs: int, device: str | None = None, timestep: float = 1.0 / 240.0,
                 substeps: int = 8, fixed_gains: bool = False, gravity: bool = True, joint_limits: bool = True,
                 implicit_coriolis: float = 0.5, conserve_momentum: bool = True, limit_time_constant: float | None = None,
                 pgs_iterations: int = PGS_ITERATIONS, contacts: bool = False, terrain: Terrain | None = None,
                 ground_normal=(0.0, 0.0, 1.0), ground_offset: float = 0.0, friction: float = 1.0, self_collision: bool = True,
                 contact_time_constant: float | None = None, contact_margin: float = CONTACT_MARGIN,
                 max_contacts: int | None = None, projectiles: int = 0, block_dim: int | None = None,
                 pgs: str | None = None, env_minor: bool = False, fused: bool = False, threads: int = 1,
                 lanes: int | None = None, max_registers: int | None = None):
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
        if pgs is None:
            pgs = "block" if wp.get_device(device).is_cuda else "thread"
        if pgs not in PGS_VARIANTS:
            raise ValueError(f"pgs must be one of {PGS_VARIANTS}, got {pgs!r}")
        self.pgs = pgs
        self.gravity = wp.vec3(*(character.gravity if gravity else (0.0, 0.0, 0.0)))
        self.model = Model.from_character(character, num_envs, device)
        self.device = self.model.device
        if block_dim is not None and not 1 <= block_dim <= 1024:
            raise ValueError(f"block_dim must be in [1, 1024], got {block_dim}")
        if block_dim is None:
            block_dim = BLOCK_DIM_CUDA if wp.get_device(self.device).is_cuda else BLOCK_DIM_DEFAULT
        self.block_dim = int(block_dim)
        self.env_minor = bool(env_minor)
        self.state = State.zeros(self.model, self.env_minor)
        self.control = Control.zeros(self.model, self.env_minor)
        n, dofs = num_envs, max(character.num_dofs, 1)
        self.contacts = contacts
        if projectiles < 0 or (projectiles and not contacts):
            raise ValueError(f"projectiles ({projectiles}) must be >= 0 and need contacts=True")
        self.num_projectiles = int(projectiles)
        if max_contacts is None:
            max_contacts = MAX_CONTACTS + PROJECTILE_CONTACTS * self.num_projectiles
        if contact_time_constant is None:  # the stiffest stable soft contact at this h, at most CONTACT_TIME_CONSTANT
            contact_time_constant = max(CONTACT_TIME_CONSTANT, 2.0 * self.timestep)
        if contacts:
            if contact_time_constant < 2.0 * self.timestep * (1.0 - 1e-6):
                raise ValueError(f"contact_time_constant {contact_time_constant} s is below 2·timestep = {2 * self.timestep} s (unstable)")
            if friction < 0.0 or max_contacts < 1 or contact_margin < 0.0:
                raise ValueError(f"need friction >= 0, max_contacts >= 1, contact_margin >= 0 (got {friction}, {max_contacts}, {contact_margin})")
        self.friction, self.contact_time_constant, self.contact_margin = float(friction), float(contact_time_constant), float(contact_margin)
        normal = np.asarray(ground_normal, dtype=np.float64)
        self.ground_normal, self.ground_offset = wp.vec3(*(normal / np.linalg.norm(normal))), float(ground_offset)
        self.terrain = terrain
        self.num_dof_rows = 2 * dofs  # per DOF a joint-limit row, then per DOF a servo row; then three (normal, two friction) per contact
        self._allocate_solver(self.num_dof_rows, 3 * max_contacts if contacts else 0)
        if contacts:
            self._allocate_contacts(max_contacts, self_collision)
        if fixed_gains:
            self.control.stiffness.assign(np.tile(0.5 * character.dof_array("stiffness_max"), (n, 1)).astype(np.float32))
            self.control.damping.assign(np.tile(0.5 * character.dof_array("damping_max"), (n, 1)).astype(np.float32))
        self._kinematics = pipeline.record_kinematics(self)
        self._dynamics = pipeline.record_dynamics(self)
        self._substep = pipeline.record_substep(self)
        self._velocities = pipeline.record_velocities(self)
        self._collision = pipeline.record_collision(self) if contacts else []
        self._control_step = self._substep * self.substeps + self._velocities
        self.fused, self.threads, self._pool, self.lanes, self.envs_per_block = bool(fused), int(threads), None, None, 1
        if self.threads != 1 and not (self.fused and not wp.get_device(self.device).is_cuda and 1 <= self.threads <= num_envs):
            raise ValueError(f"threads={threads} needs fused=True, the CPU and 1 <= threads <= num_envs ({num_envs})")
        self.max_registers = max_registers
        if max_registers is not None and not (self.fused and 16 <= max_registers <= 255):
            raise ValueError(f"max_registers={max_registers} needs fused=True and 16 <= max_registers <= 255")
        if lanes is not None and not (self.fused and 1 <= lanes <= MAX_LANES):
            raise ValueError(f"lanes={lanes} needs fused=True and 1 <= lanes <= {MAX_LANES}")
        if lanes is not None and self.threads > 1:  # measured with the first block PGS's tiles: an abort
            raise ValueError(f"threads={threads} with lanes={lanes}: Warp's CPU blocks share one shared-memory arena, "
                             "so their launches cannot run side by side")
        if self.fused:
            # A block is a warp of envs' lanes, or one env's; on the CPU a block is one lane unless Warp runs it as fibers.
            one_lane = not wp.get_device(self.device).is_cuda and not wp.config.enable_cpu_blocks
            block_lanes = None if lanes is None else 1 if one_lane else lanes
            self.lanes = block_lanes  # the lanes that run: one on such a CPU, whatever was asked
            self.envs_per_block = 1 if block_lanes is None or one_lane else max(1, WARP_THREADS // block_lanes)
            kernel, args = control_step_kernel(self._substep, self._velocities, self.substeps, block_lanes, self.envs_per_block,
                                               max_registers)
            # With threads, more ranges than threads: a thread that drew cheap envs (standing, few rows) takes the next range.
            ranges = 1 if self.threads == 1 else min(num_envs, RANGES_PER_THREAD * self.threads)
            bounds = np.linspace(0, num_envs, ranges + 1).round().astype(int)
            per_block = self.envs_per_block
            self._control_step = [
                pipeline.launch(self, kernel, int(end - first), [int(first), int(end), 0] + args) if block_lanes is None
                else pipeline.launch_blocks(self, kernel, -(-int(end - first) // per_block), block_lanes * per_block,
                                            [int(first), int(end), block_lanes] + args)
                for first, end in zip(bounds[:-1], bounds[1:])]
            if self.threads > 1:  # Warp's CPU launches release the GIL: the env ranges run side by side
                self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="warp_regail-step")
        self._graph = None
        self._stepped = False
        self._views = {}
        self._run(self._kinematics + self._velocities)

    # -- memory: every buffer a step uses, allocated once
    def _zeros(self, shape, dtype=float, env_minor: bool | None = None) -> wp.array:
        """Per-env zeros in the simulator's layout (env_minor None), or env-major (False)."""
        return per_env_zeros(shape, dtype, self.device, self.env_minor if env_minor is None else env_minor)

    def _allocate_solver(self, dof_rows: int, contact_rows: int):
        """Servo, factor and constraint-row scratch; the velocity columns are the character's nv, then 6 per cube.
        Rows are the limit rows and the servo rows (one each per DOF), then the contact rows; only the contact
        rows have dense Jacobians."""
        n, nv, dofs, k = self.num_envs, self.character.nv, max(self.character.num_dofs, 1), self.num_projectiles
        columns = nv + 6 * k
        zeros = self._zeros

        def lanes(shape, dtype=float):  # arrays the solve's lanes of one env index by row: env-major in any layout
            return self._zeros(shape, dtype, env_minor=False)
        self.servo_torque = zeros((n, dofs))  # the explicit part τ, clamped
        self.servo_gain = zeros((n, dofs))  # g = h kp + kd: the servo torque's derivative in −qd⁺
        self.applied_torque_array = zeros((n, dofs))
        self.inertia_diagonal = zeros((n, nv))
        self.rhs = zeros((n, nv))
        self.factor = zeros((n, nv, nv))
        self.free_velocity = zeros((n, columns))
        self._free_velocity_column = _column(self.free_velocity)  # the solve works on a column
        self.velocity = zeros((n, columns))
        self.limit_side = zeros((n, dofs), int)
        self._velocity_column = _column(self.velocity)
        rows = dof_rows + contact_rows
        self.row_jacobian = zeros((n, max(contact_rows, 1), columns))
        self.row_active = zeros((n, rows), int)
        self.row_reference_velocity = zeros((n, rows))
        self.row_impedance = zeros((n, rows))
        self.row_impulse = zeros((n, rows))
        self.row_index = lanes((n, rows), int)  # the active rows, gathered once per solve, and their count
        self.row_count = zeros(n, int)
        self.row_bias = lanes((n, rows))
        self.gathered_impulse = lanes((n, rows))  # PGS works on the gathered rows' impulses and residuals
        self.gathered_residual = lanes((n, rows))
        self.applied_impulse = lanes((n, rows))  # ... and what each applies through G (constraints.applied_impulses)
        self.right_response = lanes((n, columns, rows))  # column a: U⁻¹ J_aᵀ of gathered row a (constraints.py)
        self.left_response = lanes((n, columns, rows))  # ... and the nonzeros of L⁻ᵀ J_aᵀ, at left_support
        self.left_support = lanes((n, columns, rows), int)
        self.left_count = lanes((n, rows), int)
        self.right_extent = lanes((n, rows), int)  # ... and one past the last nonzero of U⁻¹ J_aᵀ
        self.delassus = lanes((n, rows * rows))  # packed row_count × row_count
        self.servo_schur = zeros((n, dofs * dofs))  # K = (h Γ)⁻¹ − A_SS over the servo rows, and its LU
        self.servo_columns = zeros((n, rows * dofs))  # A_:S before condensation
        self.servo_solve = lanes((n, constraints.ROW_LANES * dofs))  # a column of K⁻¹ [A_S: b_S] per lane
        self.servo_unloaded = zeros((n, nv, nv))  # the symmetric part of G without the servos of the rows, eliminated
        self.servo_count = zeros(n, int)  # servo_rows' rows added, or servos returned to G, from its first lane to the rest
        self.rows_changed = wp.ones(n, dtype=int, device=self.device)  # the envs whose solve runs (servo_rows' last pass)
        self.rows_added = wp.ones(n, dtype=int, device=self.device)  # ... and whose rows are gathered and A built anew
        self.target_momentum = zeros(n, wp.spatial_vector)
        self.projectile_transform_array = wp.array(np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (n, k, 1)).astype(np.float32),
                                                   dtype=wp.transform, device=self.device)
        self.projectile_velocity_array = lanes((n, 6 * k))  # env-major: its torch view is reshaped per cube
        self.projectile_size, self.projectile_mass = wp.ones((n, k), dtype=float, device=self.device), wp.ones((n, k), dtype=float, device=self.device)
        self.projectile_active_array = lanes((n, k), int)

    def _allocate_contacts(self, max_contacts: int, self_collision: bool):
        """Collision slots and their per-slot results, and the heightfield (a flat one stands in for a plane)."""
        n, k, zeros, terrain = self.num_envs, self.num_projectiles, self._zeros, self.terrain
        self.slots = ContactSlots.from_character(self.character, self.device, self_collision, k)
        slots = self.slots.num_slots
        # Per slot: point on body a, point on body b, normal from b to a, signed distance (ContactSlots.ranges).
        self.slot_point_a, self.slot_point_b = zeros((n, slots), wp.vec3), zeros((n, slots), wp.vec3)
        self.slot_normal, self.slot_distance = zeros((n, slots), wp.vec3), zeros((n, slots))
        self.contact_slot, self.contact_count = zeros((n, max_contacts), int), zeros(n, int)
        self.contact_overflow = zeros(n, int)  # contact candidates dropped with the rows full, summed over substeps
        self.slot_impulse = zeros((n, slots), wp.vec3)
        self.slot_candidate = self._zeros((n, slots), int, env_minor=False)  # indexed by the lanes over slots
        self.slot_deepest = zeros((n, slots))
        self.slot_deepest.fill_(contact_kernels.FAR)
        flat = terrain or Terrain(TerrainConfig(kind="flat", size_m=1.0, cell_m=0.5), n, self.device)
        self._heightfield = (int(terrain is not None), flat.heights, flat.cell, flat.offsets)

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
        if self._pool is not None and self._stepped:
            list(self._pool.map(pipeline.Stage.launch, self._control_step))
        else:
            self._run(self._control_step)  # the first step loads every module, so that a later capture records launches only
        self._stepped = True

    @property
    def control_step_launches(self) -> list:
        """The recorded launches of one control step, in the order they run (for profiling)."""
        return self._control_step

    # -- input
    def set_state(self, q, qd):
        """Generalised coordinates (num_envs, nq) and velocities (num_envs, nv), numpy or torch."""
        c = self.character
        q, qd = as_array(q, (self.num_envs, c.nq), "q"), as_array(qd, (self.num_envs, c.nv), "qd")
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
                _assign(getattr(self.control, name), as_array(value, shape, name))

    def set_external_wrench(self, force, torque=None):
        """World-frame force (N) at each link's centre of mass and torque (N·m), each (num_envs, num_links, 3)."""
        shape = (self.num_envs, self.character.num_links, 3)
        force = as_array(force, shape, "force")
        torque = np.zeros(shape, np.float32) if torque is None else as_array(torque, shape, "torque")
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
            value = as_array(value, shape_of, name)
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
        """(num_envs, num_dofs) servo torque applied over the last substep (N·m), explicit and implicit parts
        together, held within ±torque_limit by the servo rows (up to the solve's convergence)."""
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
        ("ground", "self" or "projectile") at the poses the last substep started from. A self pair beyond the
        contact rows' reach may report less than its distance, never less than that reach (kernels/contacts.py)."""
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


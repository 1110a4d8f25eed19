"""Character x num_envs -> device arrays. `Model` is constant topology and inertia, `State` the
per-env coordinates and everything derived from them; both are plain containers of Warp arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from ..assets.character import Character


def per_env_zeros(shape, dtype, device, env_minor: bool = False) -> wp.array:
    """Zeros of `shape` (envs first). Env-major by default (an env's entries contiguous); with `env_minor` the
    env index varies fastest in memory, so the 32 envs of a warp running one thread each read one run of
    consecutive addresses per load instead of 32 scattered ones (issue 13). Kernels index both the same way."""
    shape = (shape,) if isinstance(shape, int) else tuple(shape)
    if not env_minor or len(shape) == 1:
        return wp.zeros(shape, dtype=dtype, device=device)
    storage = wp.zeros(shape[1:] + shape[:1], dtype=dtype, device=device)
    return storage.transpose((len(shape) - 1,) + tuple(range(len(shape) - 1)))


def subtree_ends(parents: np.ndarray, name: str) -> np.ndarray:
    """One past the last link of each link's subtree, whose links must follow it (depth-first order, as an MJCF
    file's nesting gives): the dynamics kernels visit a subtree as one range of link indices."""
    size = np.ones(len(parents), dtype=np.int32)
    for link in range(len(parents) - 1, 0, -1):
        if not 0 <= parents[link] < link:
            raise ValueError(f"{name}: link {link}'s parent {parents[link]} does not come before it")
        size[parents[link]] += size[link]
    ends = np.arange(len(parents), dtype=np.int32) + size
    for link in range(1, len(parents)):
        if ends[link] > ends[parents[link]]:
            raise ValueError(f"{name}: links are not in depth-first order (link {link}'s subtree runs past its parent's)")
    return ends


def _wxyz_to_xyzw(quat) -> np.ndarray:
    return np.array([quat[1], quat[2], quat[3], quat[0]], dtype=np.float32)


@dataclass
class Model:
    character: Character
    num_envs: int
    device: str
    link_parent: wp.array
    link_subtree_end: wp.array  # (num_links,) one past the last link of each link's subtree (links in depth-first order)
    link_pos: wp.array
    link_rot: wp.array
    link_dof_start: wp.array
    link_dof_count: wp.array
    dof_axis: wp.array
    dof_anchor: wp.array  # (num_dofs,) pivot of each hinge in its link frame (m)
    dof_parent: wp.array  # (nv,) the previous DOF on the path to the root (-1 for the first root DOF)
    dof_path: wp.array  # (nv, deepest) each DOF's ancestors, its parent first, -1 past its depth
    dof_depth: wp.array  # (nv,) how many ancestors each DOF has
    link_mass: wp.array
    link_com: wp.array
    link_inertia: wp.array
    dof_armature: wp.array  # (num_dofs,) kg·m²
    dof_damping: wp.array  # (num_dofs,) passive damping N·m·s/rad
    dof_spring_stiffness: wp.array  # (num_dofs,) passive spring N·m/rad
    dof_spring_ref: wp.array  # (num_dofs,) the spring's rest angle (rad)
    dof_lower: wp.array  # (num_dofs,) Euler limits (rad)
    dof_upper: wp.array
    dof_stiffness_max: wp.array  # (num_dofs,) N·m/rad
    dof_damping_max: wp.array  # (num_dofs,) N·m·s/rad
    dof_torque_limit: wp.array  # (num_dofs,) N·m

    @property
    def num_links(self) -> int:
        return self.character.num_links

    @classmethod
    def from_character(cls, character: Character, num_envs: int, device: str | None = None) -> "Model":
        device = str(wp.get_device(device))
        links = character.links
        dof_start = np.zeros(len(links), dtype=np.int32)
        dof_count = np.zeros(len(links), dtype=np.int32)
        for joint in character.joints:
            dof_start[joint.link] = joint.dof_start
            dof_count[joint.link] = joint.num_dofs
        axes = np.concatenate([joint.axes for joint in character.joints]) if character.joints else np.zeros((0, 3))
        anchors = np.concatenate([joint.anchors for joint in character.joints]) if character.joints else np.zeros((0, 3))
        last_dof = np.full(len(links), 5)  # the last DOF at or above each link; the root's are 0..5
        dof_parent = np.arange(-1, character.nv - 1)
        for index, link in enumerate(links[1:], start=1):
            last_dof[index] = last_dof[link.parent]
            if link.joint >= 0:
                joint = character.joints[link.joint]
                dof_parent[6 + joint.dof_start] = last_dof[link.parent]
                last_dof[index] = 6 + joint.dof_start + joint.num_dofs - 1

        def array(values, dtype):
            return wp.array(np.asarray(values), dtype=dtype, device=device)

        paths = [[] for _ in range(character.nv)]
        for k in range(character.nv):
            if dof_parent[k] >= 0:
                paths[k] = [dof_parent[k]] + paths[dof_parent[k]]
        depth = np.array([len(path) for path in paths], dtype=np.int32)
        dof_path = np.full((character.nv, max(1, depth.max(initial=0))), -1, dtype=np.int32)
        for k, path in enumerate(paths):
            dof_path[k, :len(path)] = path
        parents = np.array([link.parent for link in links], dtype=np.int32)

        def dofs(attribute):
            values = character.dof_array(attribute) if character.joints else np.zeros(0)
            return array(values.astype(np.float32), float)

        return cls(
            character=character,
            num_envs=num_envs,
            device=device,
            link_parent=array(parents, int),
            link_subtree_end=array(subtree_ends(parents, character.name), int),
            link_pos=array(np.array([link.pos for link in links], dtype=np.float32), wp.vec3),
            link_rot=array(np.array([_wxyz_to_xyzw(link.quat) for link in links]), wp.quat),
            link_dof_start=array(dof_start, int),
            link_dof_count=array(dof_count, int),
            dof_axis=array(axes.astype(np.float32), wp.vec3),
            dof_anchor=array(anchors.astype(np.float32), wp.vec3),
            dof_parent=array(dof_parent.astype(np.int32), int),
            dof_path=array(dof_path, int),
            dof_depth=array(depth, int),
            link_mass=array(np.array([link.mass for link in links], dtype=np.float32), float),
            link_com=array(np.array([link.com for link in links], dtype=np.float32), wp.vec3),
            link_inertia=array(np.array([link.inertia for link in links], dtype=np.float32), wp.mat33),
            dof_armature=dofs("armature"),
            dof_damping=dofs("damping"),
            dof_spring_stiffness=dofs("spring_stiffness"),
            dof_spring_ref=dofs("spring_ref"),
            dof_lower=dofs("lower"),
            dof_upper=dofs("upper"),
            dof_stiffness_max=dofs("stiffness_max"),
            dof_damping_max=dofs("damping_max"),
            dof_torque_limit=dofs("torque_limit"),
        )


@dataclass
class State:
    q: wp.array  # (num_envs, nq)
    qd: wp.array  # (num_envs, nv)
    link_transform: wp.array  # (num_envs, num_links) world pose of each link frame
    dof_anchor_world: wp.array  # (num_envs, num_dofs) world pivot of each hinge
    dof_axis_world: wp.array  # (num_envs, num_dofs) transported Euler axes in world
    link_linear_velocity: wp.array  # (num_envs, num_links) world velocity of the link origin (m/s)
    link_angular_velocity: wp.array  # (num_envs, num_links) world angular velocity (rad/s)
    # Dynamics, in world axes about the root origin (a moving reference point keeps float32 moment arms short).
    link_moment: wp.array  # (num_envs, num_links) first mass moment m·(com − root origin) (kg·m)
    link_rot_inertia: wp.array  # (num_envs, num_links) rotational inertia about the root origin (kg·m²)
    link_spatial_velocity: wp.array  # (num_envs, num_links) (angular, linear at the root origin)
    link_bias_acceleration: wp.array  # (num_envs, num_links) spatial acceleration at qdd = 0, minus gravity
    link_wrench: wp.array  # (num_envs, num_links) RNEA wrench (torque about the root origin, force)
    composite_mass: wp.array  # (num_envs, num_links) mass of the subtree (kg)
    composite_moment: wp.array  # (num_envs, num_links)
    composite_inertia: wp.array  # (num_envs, num_links)
    mass_matrix: wp.array  # (num_envs, nv, nv) H(q) including armature (MuJoCo's mj_fullM)
    bias_force: wp.array  # (num_envs, nv) C(q, qd) with gravity, minus Jᵀ·external wrenches (N, N·m)
    bias_velocity_derivative: wp.array  # (num_envs, nv, nv) ∂C/∂qd
    dof_bias_acceleration: wp.array  # (num_envs, num_links, nv) ∂(link bias acceleration)/∂qd_j
    dof_wrench: wp.array  # (num_envs, num_links, nv) ∂(subtree RNEA wrench)/∂qd_j

    @classmethod
    def zeros(cls, model: Model, env_minor: bool = False) -> "State":
        """At the rest pose; `env_minor`: stored as per_env_zeros says."""
        n, c = model.num_envs, model.character
        q = per_env_zeros((n, c.nq), float, model.device, env_minor)
        q.assign(np.tile(c.rest_q().astype(np.float32), (n, 1)))

        def zeros(shape, dtype):
            return per_env_zeros(shape, dtype, model.device, env_minor)

        return cls(
            q=q,
            qd=zeros((n, c.nv), float),
            link_transform=zeros((n, c.num_links), wp.transform),
            dof_anchor_world=zeros((n, max(c.num_dofs, 1)), wp.vec3),
            dof_axis_world=zeros((n, max(c.num_dofs, 1)), wp.vec3),
            link_linear_velocity=zeros((n, c.num_links), wp.vec3),
            link_angular_velocity=zeros((n, c.num_links), wp.vec3),
            link_moment=zeros((n, c.num_links), wp.vec3),
            link_rot_inertia=zeros((n, c.num_links), wp.mat33),
            link_spatial_velocity=zeros((n, c.num_links), wp.spatial_vector),
            link_bias_acceleration=zeros((n, c.num_links), wp.spatial_vector),
            link_wrench=zeros((n, c.num_links), wp.spatial_vector),
            composite_mass=zeros((n, c.num_links), float),
            composite_moment=zeros((n, c.num_links), wp.vec3),
            composite_inertia=zeros((n, c.num_links), wp.mat33),
            mass_matrix=zeros((n, c.nv, c.nv), float),
            bias_force=zeros((n, c.nv), float),
            bias_velocity_derivative=zeros((n, c.nv, c.nv), float),
            dof_bias_acceleration=zeros((n, c.num_links, c.nv), wp.spatial_vector),
            dof_wrench=zeros((n, c.num_links, c.nv), wp.spatial_vector),
        )


@dataclass
class Control:
    """What the caller sets each control step: servo targets and gains per DOF, external link wrenches."""

    target: wp.array  # (num_envs, num_dofs) q* (rad)
    stiffness: wp.array  # (num_envs, num_dofs) kp (N·m/rad), clamped to [0, stiffness_max] by the servo kernel
    damping: wp.array  # (num_envs, num_dofs) kd (N·m·s/rad), clamped to [0, damping_max]
    link_force: wp.array  # (num_envs, num_links) world force at the link's centre of mass (N)
    link_torque: wp.array  # (num_envs, num_links) world torque (N·m)

    @classmethod
    def zeros(cls, model: Model, env_minor: bool = False) -> "Control":
        n, c = model.num_envs, model.character

        def zeros(shape, dtype):
            return per_env_zeros(shape, dtype, model.device, env_minor)

        return cls(
            target=zeros((n, max(c.num_dofs, 1)), float),
            stiffness=zeros((n, max(c.num_dofs, 1)), float),
            damping=zeros((n, max(c.num_dofs, 1)), float),
            link_force=zeros((n, c.num_links), wp.vec3),
            link_torque=zeros((n, c.num_links), wp.vec3),
        )

"""Features stage: Φ, the character height, goals and goal deviations, task rewards, and the
observation each consumer (policy, discriminator, critic) reads, all in preallocated device buffers
that torch views without copies. The same `Features.compute` serves the simulation and the clip's
kinematic frames (expert pipeline, Δg = 0)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import warp as wp

from ..assets.character import Character
from ..kernels import features as kernels
from ..kernels import rewards as reward_kernels
from ..sim.model import Model, State
from ..sim.terrain import Terrain, TerrainConfig

LINK_FIELDS = ["tangent.x", "tangent.y", "tangent.z", "normal.x", "normal.y", "normal.z",
               "velocity.x", "velocity.y", "velocity.z", "tangent.up", "normal.up", "velocity.up"]
ROOT_FRAME_FIELDS = LINK_FIELDS[:9] + ["position.x", "position.y", "position.z"]
GOAL_FIELDS = ["velocity.forward", "velocity.left", "facing.forward", "facing.left",
               "gaze.x", "gaze.y", "gaze.z", "hand.x", "hand.y", "hand.z"]
GOAL_GROUPS = {"velocity": (0, 2), "facing": (2, 4), "gaze": (4, 7), "hand": (7, 10)}
RAY_FIELDS = ["ray.distance", "ray.normal.forward", "ray.normal.left", "ray.normal.up"]
RAY_AHEAD_M = 0.4  # the terrain ray starts this far ahead of the feet, along the heading


@dataclass
class ObservationConfig:
    """What each consumer sees; the ablation switches of the paper's §6.1 live here."""

    velocity: str = "relative"  # "relative" (§4.2) or "absolute" (ablation)
    pose_frame: str = "parent"  # "parent" (ReGAIL §4.1) or "root" (AMP-style baseline)
    up_projections: bool = True  # §4.3
    discriminator_goal_deviation: bool = True  # ablation: no Δg in the discriminator
    discriminator_removed_links: tuple = ()  # the reach task removes the arm links (§5.4)
    discriminator_removed_goals: tuple = ()  # ... and the hand's Δg ("hand")
    goals: tuple = ("velocity", "facing", "gaze", "hand")  # goal groups of the task
    terrain_ray: bool = True  # the policy sees the distance and normal of one ray ahead of the feet

    def __post_init__(self):
        if self.velocity not in ("relative", "absolute"):
            raise ValueError(f"observation velocity must be 'relative' or 'absolute', got '{self.velocity}'")
        if self.pose_frame not in ("parent", "root"):
            raise ValueError(f"observation pose_frame must be 'parent' or 'root', got '{self.pose_frame}'")
        for group in tuple(self.goals) + tuple(self.discriminator_removed_goals):
            if group not in GOAL_GROUPS:
                raise ValueError(f"unknown goal group '{group}' (known: {', '.join(GOAL_GROUPS)})")


def _bank_names(character: Character, config: ObservationConfig) -> list:
    """Names of the virtual bank columns: Φ, height, Δg, goal values (the gather kernel's order)."""
    fields = ROOT_FRAME_FIELDS if config.pose_frame == "root" else LINK_FIELDS
    names = [f"{link.name}.{f}" for link in character.links for f in fields]
    names.append("height")
    names += [f"deviation.{g}" for g in GOAL_FIELDS]
    names += [f"goal.{g}" for g in GOAL_FIELDS]
    names += RAY_FIELDS
    return names


def observation_columns(character: Character, config: ObservationConfig) -> dict:
    """Bank column names for each consumer."""
    names = _bank_names(character, config)
    root = character.links[0].name
    pose = [n for n in names[: character.num_links * kernels.LINK_FEATURES]]
    if config.pose_frame == "parent":
        # speed and direction are goals, not imitation features (§4): the root's horizontal velocity is left out
        pose = [n for n in pose if n not in (f"{root}.velocity.x", f"{root}.velocity.y")]
        if not config.up_projections:
            pose = [n for n in pose if not n.endswith(".up")]
    goal_names = [GOAL_FIELDS[i] for g in config.goals for i in range(*GOAL_GROUPS[g])]
    deviation = [f"deviation.{g}" for g in goal_names]
    goals = [f"goal.{g}" for g in goal_names]
    removed_links = set(config.discriminator_removed_links)
    unknown = removed_links - {link.name for link in character.links}
    if unknown:
        raise ValueError(f"discriminator_removed_links: character '{character.name}' has no link {sorted(unknown)}")
    discriminator_pose = [n for n in pose if n.split(".")[0] not in removed_links]
    discriminator_deviation = []
    if config.discriminator_goal_deviation:
        removed = {GOAL_FIELDS[i] for g in config.discriminator_removed_goals for i in range(*GOAL_GROUPS[g])}
        discriminator_deviation = [d for d in deviation if d[len("deviation."):] not in removed]
    # the terrain ray goes to the policy only (§6, rough terrain)
    policy = pose + ["height"] + deviation + goals + (RAY_FIELDS if config.terrain_ray else [])
    return {
        "policy": policy,
        "critic": policy,
        "discriminator": discriminator_pose + ["height"] + discriminator_deviation,
        "bank": names,
    }


@dataclass
class Goals:
    """Per-env goals in device arrays: velocity (m/s) and facing as horizontal world vectors, gaze a
    world direction, hand target a point in the heading frame relative to the root (m)."""

    velocity: wp.array
    facing: wp.array
    gaze: wp.array
    hand: wp.array

    @classmethod
    def zeros(cls, num_envs: int, device: str) -> "Goals":
        forward = np.tile(np.array([1.0, 0.0, 0.0], dtype=np.float32), (num_envs, 1))
        return cls(*(wp.array(forward, dtype=wp.vec3, device=device) for _ in range(2)),
                   gaze=wp.array(forward, dtype=wp.vec3, device=device),
                   hand=wp.zeros(num_envs, dtype=wp.vec3, device=device))


class Features:
    """Owns the feature buffers of `model.num_envs` characters and launches the feature kernels."""

    def __init__(self, model: Model, config: ObservationConfig | None = None, up=(0.0, 0.0, 1.0),
                 fall_fraction: float = 0.7, terrain: Terrain | None = None, speed_error_scale: float = 0.0):
        """`speed_error_scale`: r_v's form (kernels/rewards.py task_rewards): 0 for eq. 2 clamped, k > 0 for
        ASE's exp(−k (error² + 0.1 sideways²))."""
        self.model = model
        self.character = character = model.character
        self.config = config or ObservationConfig()
        self.up = wp.vec3(*(np.asarray(up, dtype=np.float64) / np.linalg.norm(up)))
        self.fall_fraction, self.speed_error_scale = fall_fraction, speed_error_scale
        self.height_max = standing_height(character)
        n, device = model.num_envs, model.device
        self.terrain = terrain or Terrain(TerrainConfig(kind="flat"), n, device)
        self.ray = wp.zeros((n, len(RAY_FIELDS)), dtype=float, device=device)
        self.goals = Goals.zeros(n, device)
        self.pose = wp.zeros((n, character.num_links * kernels.LINK_FEATURES), dtype=float, device=device)
        self.height = wp.zeros(n, dtype=float, device=device)
        self.goal_state = wp.zeros((n, kernels.GOAL_VALUES), dtype=float, device=device)
        self.goal_local = wp.zeros((n, kernels.GOAL_VALUES), dtype=float, device=device)
        self.deviation = wp.zeros((n, kernels.GOAL_VALUES), dtype=float, device=device)
        self.rewards = wp.zeros((n, reward_kernels.REWARD_TERMS), dtype=float, device=device)
        self.fallen = wp.zeros(n, dtype=int, device=device)
        self.previous_hand = wp.zeros(n, dtype=wp.vec3, device=device)
        self.previous_target = wp.zeros(n, dtype=wp.vec3, device=device)
        self.first_step = wp.ones(n, dtype=int, device=device)
        self.feet = wp.array(np.array(character.feet, dtype=np.int32), dtype=int, device=device)
        self.hand = character.hands[0] if character.hands else -1
        self.columns = observation_columns(character, self.config)
        index = {name: i for i, name in enumerate(self.columns["bank"])}
        self._gather = {}
        self.observations = {}
        for consumer in ("policy", "critic", "discriminator"):
            columns = np.array([index[name] for name in self.columns[consumer]], dtype=np.int32)
            self._gather[consumer] = wp.array(columns, dtype=int, device=device)
            self.observations[consumer] = wp.zeros((n, len(columns)), dtype=float, device=device)

    def compute(self, state: State, expert: bool = False):
        """Φ, height, goal deviations and the three observations from the state's link poses and
        velocities (kinematics must have run). `expert` zeroes Δg: the clip follows every goal."""
        m, n, c = self.model, self.model.num_envs, self.character
        if self.config.pose_frame == "parent":
            velocity_mode = kernels.VELOCITY_ABSOLUTE if self.config.velocity == "absolute" else kernels.VELOCITY_RELATIVE
            wp.launch(kernels.relative_features, dim=(n, c.num_links),
                      inputs=[m.link_parent, m.link_com, state.link_transform, state.link_linear_velocity,
                              state.link_angular_velocity, self.up, velocity_mode],
                      outputs=[self.pose], device=m.device)
        else:
            wp.launch(kernels.root_frame_features, dim=(n, c.num_links),
                      inputs=[m.link_com, state.link_transform, state.link_linear_velocity,
                              state.link_angular_velocity, self.up],
                      outputs=[self.pose], device=m.device)
        wp.launch(kernels.character_height, dim=n,
                  inputs=[state.link_transform, self.feet, c.head, wp.vec3(*c.head_top), self.up],
                  outputs=[self.height], device=m.device)
        g = self.goals
        wp.launch(kernels.goal_deviation, dim=n,
                  inputs=[state.link_transform, state.link_linear_velocity, g.velocity, g.facing, g.gaze, g.hand,
                          c.head, c.neck, wp.vec3(*c.gaze_axis), self.hand, self.up, int(expert)],
                  outputs=[self.goal_state, self.goal_local, self.deviation], device=m.device)
        t = self.terrain
        wp.launch(kernels.terrain_ray, dim=n,
                  inputs=[state.link_transform, self.feet, t.heights, t.cell, t.offsets, RAY_AHEAD_M, self.up],
                  outputs=[self.ray], device=m.device)
        for consumer, columns in self._gather.items():
            observation = self.observations[consumer]
            wp.launch(kernels.gather_columns, dim=observation.shape,
                      inputs=[self.pose, self.height, self.deviation, self.goal_local, self.ray, columns],
                      outputs=[observation], device=m.device)

    def compute_rewards(self):
        """Task rewards r_v, r_d, gaze, r_h (eq. 2-4) and the fall flag (eq. 5) after `compute`."""
        wp.launch(reward_kernels.task_rewards, dim=self.model.num_envs,
                  inputs=[self.goal_state, self.goal_local, self.height, self.height_max, self.fall_fraction,
                          self.previous_hand, self.previous_target, self.first_step, self.speed_error_scale],
                  outputs=[self.rewards, self.fallen], device=self.model.device)

    def torch(self, name: str) -> torch.Tensor:
        """Zero-copy torch view of an observation ('policy', 'critic', 'discriminator') or a buffer."""
        array = self.observations[name] if name in self.observations else getattr(self, name)
        return wp.to_torch(array)


def expert_observations(character: Character, q: np.ndarray, qd: np.ndarray, config: ObservationConfig,
                        device: str | None = None) -> torch.Tensor:
    """The discriminator's expert data: the clip's kinematic frames through the same kernels, Δg = 0."""
    from ..sim.kinematics import forward_kinematics, link_velocities

    model = Model.from_character(character, len(q), device)
    state = State.zeros(model)
    state.q.assign(np.asarray(q, dtype=np.float32))
    state.qd.assign(np.asarray(qd, dtype=np.float32))
    forward_kinematics(model, state)
    link_velocities(model, state)
    features = Features(model, config)
    features.compute(state, expert=True)
    return features.torch("discriminator").clone()


def standing_height(character: Character) -> float:
    """h_max of eq. 5: the character's height standing upright, in its rest pose (m)."""
    from ..sim.kinematics import evaluate

    if character.head < 0 or not character.feet:
        raise ValueError(f"character '{character.name}' needs regail_head and regail_feet custom fields")
    poses = evaluate(character, character.rest_q()[None], device="cpu")
    pos, quat = poses["link_pos"][0], poses["link_quat"][0]
    from ..assets.rotations import quat_to_matrix

    top = pos[character.head] + quat_to_matrix(quat[character.head]) @ character.head_top
    return float(top[2] - min(pos[f][2] for f in character.feet))

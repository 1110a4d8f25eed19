"""Vectorised ReGAIL environment: batched reset and step on torch tensors on the simulation device.

One control step: actions -> servo targets and gains (kernel) -> simulator substeps -> features
(Φ, Δg, observations) -> task rewards and falls -> goal schedules -> reference-state
initialisation of the envs that are done. Terminations (falls) and timeouts stay apart so the
learner bootstraps only the latter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
import warp as wp

from ..assets.character import Character
from .features import Features, ObservationConfig, expert_observations
from ..kernels import control as control_kernels
from ..assets.motion import Clip
from ..sim.simulator import Simulator
from .goals import GoalRanges, GoalSchedule
from ..sim.terrain import Terrain, TerrainConfig

REWARD_OF_GOAL = {"velocity": 0, "facing": 1, "gaze": 2, "hand": 3}  # columns of Features.rewards


@dataclass
class EnvSettings:
    """What the environment needs from a run's config (config.EnvConfig and TaskConfig)."""

    num_envs: int
    control_hz: float = 30.0
    episode_seconds: float = 10.0
    fixed_gains: bool = False
    terrain: TerrainConfig = None
    goals: GoalRanges = None
    observation: ObservationConfig = None
    fall_fraction: float = 0.7
    fall_penalty: float = 1.0
    speed_error_scale: float = 0.0  # r_v's form, Features(speed_error_scale=...): 0 for eq. 2 clamped
    timestep: float = 1.0 / 240.0
    projectiles: int = 0  # cubes per env for play's throws (Simulator.set_projectiles)
    first_env: int = 0  # index of the first env in the run when these are one rank's share (terrain spots)
    pgs: str | None = None  # Simulator(pgs=...): None = its default for the device
    env_minor: bool = False  # Simulator(env_minor=...)
    fused: bool = False  # Simulator(fused=...)
    threads: int = 1  # Simulator(threads=...)
    lanes: int | None = None  # Simulator(lanes=...)
    block_dim: int | None = None  # Simulator(block_dim=...): None = its default for the device


def action_layout(character: Character, fixed_gains: bool) -> tuple:
    """Per DOF the action column of its target and of its joint's stiffness (damping follows);
    -1 for the gain column under fixed gains. Returns (dof_action, dof_gain_action, num_actions)."""
    dof_action, dof_gain_action, column = [], [], 0
    for joint in character.joints:
        gains = column + joint.num_dofs
        for k in range(joint.num_dofs):
            dof_action.append(column + k)
            dof_gain_action.append(-1 if fixed_gains else gains)
        column = gains + (0 if fixed_gains else 2)
    return np.array(dof_action, np.int32), np.array(dof_gain_action, np.int32), column


class Env:
    def __init__(self, character: Character, clip: Clip, settings: EnvSettings, device: str | None = None, seed: int = 0):
        self.character, self.settings, self.seed = character, settings, seed
        n = settings.num_envs
        substeps = max(1, round(1.0 / (settings.control_hz * settings.timestep)))
        self.dt = substeps * settings.timestep
        terrain_config = settings.terrain or TerrainConfig()
        self.terrain = Terrain(terrain_config, n, device, settings.first_env)
        # Flat ground is the plane z = 0; rough ground the heightfield (the two agree exactly when flat).
        self.sim = Simulator(character, n, device, timestep=settings.timestep, substeps=substeps, fixed_gains=settings.fixed_gains,
                             contacts=True, terrain=self.terrain if terrain_config.kind != "flat" else None,
                             projectiles=settings.projectiles, pgs=settings.pgs, env_minor=settings.env_minor,
                             fused=settings.fused, threads=settings.threads, lanes=settings.lanes,
                             block_dim=settings.block_dim)
        self.device = self.sim.device
        self.torch_device = wp.device_to_torch(self.device)
        if wp.get_device(self.device).is_cuda:  # torch works on Warp's stream: no races with the kernels, and graphs capture
            torch.cuda.set_stream(wp.stream_to_torch(wp.get_stream(self.device)))
        observation = settings.observation or ObservationConfig()
        self.features = Features(self.sim.model, observation, fall_fraction=settings.fall_fraction, terrain=self.terrain,
                                 speed_error_scale=settings.speed_error_scale)
        self.schedule = GoalSchedule(self.features.goals, settings.goals or GoalRanges(), seed)
        self.reward_columns = torch.tensor([REWARD_OF_GOAL[g] for g in observation.goals], device=self.torch_device, dtype=torch.long)

        dof_action, dof_gain_action, self.num_actions = action_layout(character, settings.fixed_gains)
        array = lambda values, dtype: wp.array(values, dtype=dtype, device=self.device)
        self._dof_action, self._dof_gain_action = array(dof_action, int), array(dof_gain_action, int)
        self._dof_lower = array(character.dof_array("lower").astype(np.float32), float)
        self._dof_upper = array(character.dof_array("upper").astype(np.float32), float)
        self._stiffness_max = array(character.dof_array("stiffness_max").astype(np.float32), float)
        self._damping_max = array(character.dof_array("damping_max").astype(np.float32), float)
        self.actions = wp.zeros((n, self.num_actions), dtype=float, device=self.device)

        # The clip on the device: reference state initialisation draws frames from it.
        self.clip_q = torch.tensor(clip.q(), dtype=torch.float32, device=self.torch_device)
        self.clip_qd = torch.tensor(clip.qd(), dtype=torch.float32, device=self.torch_device)
        self.expert = expert_observations(character, clip.q(), clip.qd(), observation, self.device)
        origins = np.zeros((n, 3))
        self.ground_height = torch.tensor(self.terrain.surface(origins)[0], dtype=torch.float32, device=self.torch_device)
        self.generator = torch.Generator(device=self.torch_device).manual_seed(seed)
        self.time = torch.zeros(n, device=self.torch_device)
        self.q = self.sim.q  # zero-copy views
        self.qd = self.sim.qd

    def rest_action(self, gain: float = 0.5) -> torch.Tensor:
        """The action that holds the rest pose (every Euler target 0) with gains at `gain` in [-1, 1]
        (0.5: 75% of max): where the learner starts its policy mean, so that the first episodes stand
        instead of collapsing into the middle of every joint range."""
        lower, upper = self.character.dof_array("lower"), self.character.dof_array("upper")
        action = np.full(self.num_actions, gain, dtype=np.float32)
        dof_action, _, _ = action_layout(self.character, self.settings.fixed_gains)
        action[dof_action] = np.clip(2.0 * (0.0 - lower) / (upper - lower) - 1.0, -1.0, 1.0)
        return torch.tensor(action, device=self.torch_device)

    def leg_dofs(self) -> torch.Tensor:
        """DOFs of the joints between the root and a foot: where the gains decide standing (diagnostics)."""
        links, legs = self.character.links, set()
        for foot in self.character.feet:
            while foot > 0:
                legs.add(foot)
                foot = links[foot].parent
        dofs = [j.dof_start + k for j in self.character.joints if j.link in legs for k in range(j.num_dofs)]
        return torch.tensor(dofs, dtype=torch.long, device=self.torch_device)

    # -- observations
    def observations(self) -> dict:
        return {name: self.features.torch(name) for name in ("policy", "critic", "discriminator")}

    def expert_observations(self, count: int) -> torch.Tensor:
        rows = torch.randint(0, self.expert.shape[0], (count,), device=self.torch_device, generator=self.generator)
        return self.expert[rows]

    # -- reset and step
    def reset(self) -> dict:
        self._reset(torch.ones(self.settings.num_envs, dtype=torch.bool, device=self.torch_device))
        self.observe()
        return self.observations()

    def _reset(self, done: torch.Tensor):
        """Reference state initialisation of the envs flagged in `done`: a random clip frame at a random
        heading, on the ground, with first goals that agree with it. Masked writes on the device: no
        host synchronisation, so the step stays asynchronous on CUDA (a draw is made for every env)."""
        n = self.settings.num_envs
        frame = torch.randint(0, self.clip_q.shape[0], (n,), device=self.torch_device, generator=self.generator)
        heading = torch.rand(n, device=self.torch_device, generator=self.generator) * (2 * math.pi)
        q, qd = self.clip_q[frame], self.clip_qd[frame].clone()
        cos, sin = torch.cos(heading), torch.sin(heading)
        half_cos, half_sin = torch.cos(heading / 2), torch.sin(heading / 2)
        w, qx, qy, qz = q[:, 3], q[:, 4], q[:, 5], q[:, 6]
        # every episode starts at the env's origin, where its terrain tile begins; yaw ⊗ root orientation
        root = torch.stack([torch.zeros_like(w), torch.zeros_like(w), q[:, 2] + self.ground_height,
                            half_cos * w - half_sin * qz, half_cos * qx - half_sin * qy,
                            half_cos * qy + half_sin * qx, half_cos * qz + half_sin * w], dim=1)
        q = torch.cat([root, q[:, 7:]], dim=1)
        vx, vy = qd[:, 0].clone(), qd[:, 1].clone()
        qd[:, 0], qd[:, 1] = cos * vx - sin * vy, sin * vx + cos * vy  # the body-frame angular velocity is unchanged
        mask = done[:, None]
        self.q.copy_(torch.where(mask, q, self.q))
        self.qd.copy_(torch.where(mask, qd, self.qd))
        self.time.masked_fill_(done, 0.0)
        first_step = self.features.torch("first_step")
        first_step.copy_(torch.where(done, torch.ones_like(first_step), first_step))  # eq. 4 has no previous frame yet
        reset = wp.from_torch(done.to(torch.int32))
        self.sim.reset_envs(reset)
        self.schedule.reset(reset, self.sim.state, self.character)

    def observe(self):
        self.features.compute(self.sim.state)

    def step(self, actions: torch.Tensor):
        """Returns observations, task rewards, terminated, truncated and info: the critic and
        discriminator observations of the states reached, before the resets (a timeout bootstraps
        from the former, r_D scores the latter), and the reward terms for logging."""
        n = self.settings.num_envs
        if actions.shape != (n, self.num_actions):
            raise ValueError(f"actions have shape {tuple(actions.shape)}, expected ({n}, {self.num_actions})")
        wp.copy(self.actions, wp.from_torch(actions.detach().to(torch.float32).contiguous()))
        control = self.sim.control
        wp.launch(control_kernels.actions_to_servo, dim=(n, self.character.num_dofs),
                  inputs=[self.actions, self._dof_action, self._dof_gain_action, self._dof_lower, self._dof_upper,
                          self._stiffness_max, self._damping_max],
                  outputs=[control.target, control.stiffness, control.damping], device=self.device)
        self.sim.step()
        self.observe()
        self.features.compute_rewards()
        terms = self.features.torch("rewards")
        fallen = self.features.torch("fallen").bool()
        nonfinite = ~torch.isfinite(self.q).all(dim=1) | ~torch.isfinite(self.qd).all(dim=1)
        rewards = terms[:, self.reward_columns].sum(dim=1) - self.settings.fall_penalty * fallen.float()
        rewards = torch.where(nonfinite, torch.zeros_like(rewards), rewards)
        self.time += self.dt
        terminated = fallen | nonfinite
        truncated = (self.time >= self.settings.episode_seconds) & ~terminated
        info = {"final_critic": self.features.torch("critic").clone(),
                "final_discriminator": self.features.torch("discriminator").clone(),
                "reward_terms": terms.clone(), "episode_seconds": self.time.clone(),  # ages at the step's end, before resets
                "goal_deviation": self.features.torch("deviation").clone()}
        self.schedule.update(self.dt, self.sim.state.link_transform)
        self._reset(terminated | truncated)
        self.observe()
        return self.observations(), rewards, terminated, truncated, info

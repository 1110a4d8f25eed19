"""The training loop: rollouts from the env, r_D from the discriminator, PPO and GAIL updates,
TensorBoard scalars, atomic checkpoints. Everything stays on the simulation device."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import torch
import warp as wp

from .assets.reader import load_character
from .config import Config, config_dict, save_config
from .task.env import Env, EnvSettings
from .assets.motion import bundled_clip_path, load_any_clip, load_clip
from .learn.checkpoint import load_checkpoint, save_checkpoint
from .learn.gail import GAIL, total_reward
from .learn.networks import ActorCritic
from .learn.ppo import PPO
from .learn.storage import RolloutStorage

CHECKPOINT = "checkpoint.pt"
POLICY = "policy.pt"  # a shipped policy (train.py ship): the actor-critic with its normalisers, for play and eval
# Files beside checkpoint.pt, so that none passes 16 MB at 4096 envs (the GPU machine returns no larger file):
# 14, 10.5, 15, 9 and 11 MB for the humanoid recipe; the main file keeps normalisers, RNG and counters.
CHECKPOINT_PARTS = {"networks": ("actor_critic", "discriminator", "discriminator_optimizer"), "ppo": ("ppo_optimizer",),
                    "replay": ("replay",), "env": ("env",), "contacts": ("env_contacts",)}
CONTACT_STATE = ("slot_impulse",)  # the largest env array: contact warm starts


class EnvState:
    """A runner's env arrays as a checkpoint object (state_dict / load_state_dict), or part of them."""

    def __init__(self, runner, names):
        self.runner, self.names = runner, names

    def state_dict(self) -> dict:
        return {name: value for name, value in self.runner._env_state().items() if self.names(name)}

    def load_state_dict(self, state: dict):
        self.runner._pending_env_state.update(state)


def raise_mismatch(name: str):
    from .errors import InputError

    raise InputError(f"checkpoint does not match this run: its environment state has no '{name}'")


def source_commit() -> str | None:
    """The git commit of the code that runs (None outside a git checkout); checkpoints record it."""
    try:
        result = subprocess.run(["git", "-C", os.path.dirname(os.path.abspath(__file__)), "rev-parse", "HEAD"],
                                capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return result.stdout.strip() if result.returncode == 0 else None


def training_clip(config: Config, character):
    """The run's reference clip: config.clip in any format (imported, its seam blended; an unusable clip
    is a one-line error), else the character's bundled walk."""
    if config.clip:
        return load_any_clip(config.clip, character)
    path = bundled_clip_path(character)
    if path is None:
        from .errors import InputError

        raise InputError(f"character {config.character} has no bundled clip: give one (train.py train --clip FILE, "
                         "or clip=FILE)")
    return load_clip(path, character)


def make_env(config: Config, num_envs: int | None = None, seed: int | None = None, projectiles: int = 0) -> Env:
    character = load_character(config.character)
    clip = training_clip(config, character)
    e, t = config.env, config.task
    settings = EnvSettings(num_envs=num_envs or e.num_envs, control_hz=e.control_hz, episode_seconds=e.episode_seconds,
                           fixed_gains=e.fixed_gains, terrain=e.terrain, goals=t.goals, observation=t.observation,
                           fall_fraction=t.fall_fraction, fall_penalty=t.fall_penalty, projectiles=projectiles)
    return Env(character, clip, settings, config.device, config.seed if seed is None else seed)


class Runner:
    def __init__(self, config: Config, run_dir: str):
        self.config, self.run_dir = config, run_dir
        torch.manual_seed(config.seed)
        self.env = make_env(config)
        self.device = self.env.torch_device
        observations = self.env.reset()
        sizes = {name: tensor.shape[1] for name, tensor in observations.items()}
        self.observations = observations
        self.actor_critic = ActorCritic(sizes["policy"], sizes["critic"], self.env.num_actions, config.networks,
                                        config.normalizer).to(self.device)
        with torch.no_grad():  # the policy's mean starts at the rest pose (Env.rest_action)
            self.actor_critic.policy.mean[-1].bias.copy_(self.env.rest_action())
        self.ppo = PPO(self.actor_critic, config.ppo)
        self.gail = GAIL(sizes["discriminator"], config.networks, config.normalizer, config.gail, self.device)
        self.storage = RolloutStorage(config.train.rollout_steps, self.env.settings.num_envs, sizes, self.env.num_actions, self.device)
        self.iteration, self.samples = 0, 0
        self._leg_dofs = self.env.leg_dofs()
        self.writer, self.commit = None, source_commit()
        self.resumed_at = 0  # the sample count this session's logs start after

    # -- checkpoints
    def stateful(self) -> dict:
        return {**self.ppo.stateful(), **self.gail.stateful(), "env": EnvState(self, lambda name: name not in CONTACT_STATE),
                "env_contacts": EnvState(self, lambda name: name in CONTACT_STATE)}

    def save(self):
        extra = {"iteration": self.iteration, "samples": self.samples, "config": config_dict(self.config), "commit": self.commit}
        save_checkpoint(os.path.join(self.run_dir, CHECKPOINT), self.stateful(), extra, parts=CHECKPOINT_PARTS)

    def load(self, path: str):
        self._pending_env_state = {}
        extra = load_checkpoint(path, self.stateful())
        self.iteration, self.samples = extra["iteration"], extra["samples"]
        self._restore_env_state(self._pending_env_state)

    def _env_arrays(self) -> dict:
        """The device arrays a resumed run needs to continue the same episodes bit for bit."""
        env, goals = self.env, self.env.features.goals
        arrays = {"q": env.sim.state.q, "qd": env.sim.state.qd, "target": env.sim.control.target,
                  "stiffness": env.sim.control.stiffness, "damping": env.sim.control.damping,
                  "goal_velocity": goals.velocity, "goal_facing": goals.facing, "goal_gaze": goals.gaze, "goal_hand": goals.hand,
                  "goal_timer": env.schedule.timer, "goal_draws": env.schedule.draws,
                  "previous_hand": env.features.previous_hand, "previous_target": env.features.previous_target,
                  "first_step": env.features.first_step, "row_impulse": env.sim.row_impulse, "limit_side": env.sim.limit_side}
        if env.sim.contacts:
            arrays["slot_impulse"] = env.sim.slot_impulse
        return arrays

    def _env_state(self) -> dict:
        state = {name: wp.to_torch(array).clone().cpu() for name, array in self._env_arrays().items()}
        state["time"] = self.env.time.clone().cpu()
        state["generator"] = self.env.generator.get_state()
        return state

    def _restore_env_state(self, state: dict):
        for name, array in self._env_arrays().items():
            if name not in state:
                raise_mismatch(name)
            wp.to_torch(array).copy_(state[name].to(self.device))
        self.env.time.copy_(state["time"].to(self.device))
        self.env.generator.set_state(state["generator"])
        self.env.sim.refresh()
        self.env.observe()
        self.observations = self.env.observations()

    # -- training
    def iterate(self) -> dict:
        """One rollout and one update; returns scalars for logging (one host synchronisation for all)."""
        c, env, storage = self.config, self.env, self.storage
        start = time.perf_counter()
        env.schedule.samples = self.samples  # where the goal curriculum stands
        control, legs = env.sim.control, self._leg_dofs
        gain_max = [wp.to_torch(a)[legs] for a in (env._stiffness_max, env._damping_max)]
        r_v, deviation, gains = [], [], []
        episodes = torch.zeros(3, device=self.device)  # completed episodes: count, summed length (s), falls
        for _ in range(c.train.rollout_steps):
            act = self.actor_critic.act(self.observations)
            self.observations, task_rewards, terminated, truncated, info = env.step(act["actions"].clamp(-1.0, 1.0))
            storage.add(**act, discriminator=info["final_discriminator"], task_rewards=task_rewards, terminated=terminated,
                        truncated=truncated, next_values=self.actor_critic.value(info["final_critic"]))
            done = (terminated | truncated).float()
            episodes += torch.stack([done.sum(), (done * info["episode_seconds"]).sum(), terminated.float().sum()])
            r_v.append(info["reward_terms"][:, 0])
            deviation.append(info["goal_deviation"][:, 0:2].norm(dim=1))
            gains.append(torch.stack([(wp.to_torch(control.stiffness)[:, legs] / gain_max[0]).mean(),
                                      (wp.to_torch(control.damping)[:, legs] / gain_max[1]).mean()]))
        simulation = time.perf_counter() - start
        disc_reward = self.gail.reward(storage.discriminator)
        storage.rewards.copy_(total_reward(disc_reward, storage.task_rewards, c.task.w_gail, c.task.w_task))
        ppo_statistics = self.ppo.update(storage)
        experts = env.expert_observations(storage.discriminator.shape[0] * storage.discriminator.shape[1])
        gail_statistics = self.gail.update(storage.discriminator, experts)
        storage.clear()
        self.iteration += 1
        self.samples += c.train.rollout_steps * env.settings.num_envs
        r_v, gains = torch.stack(r_v), torch.stack(gains).mean(0)
        count, length, falls = episodes.tolist()
        values = torch.stack([disc_reward.mean(), storage.task_rewards.mean(), storage.rewards.mean(), r_v.mean(),
                              r_v.quantile(0.05), torch.stack(deviation).mean(), gains[0], gains[1]]).tolist()
        total = time.perf_counter() - start
        names = ("disc_reward", "task_reward", "reward_per_step", "r_v", "r_v_p5", "goal_deviation_m_s", "leg_kp_fraction",
                 "leg_kd_fraction")
        statistics = dict(zip(names, values))
        statistics.update({"episode_seconds": length / count if count else float("nan"),  # of the episodes that ended
                           "fall_rate": falls / count if count else float("nan"), "episodes_completed": count,
                           "samples_per_s": c.train.rollout_steps * env.settings.num_envs / total,
                           "simulation_s": simulation, "learner_s": total - simulation})
        statistics.update({f"ppo/{k}": v for k, v in ppo_statistics.items()})
        statistics.update({f"gail/{k}": v for k, v in gail_statistics.items()})
        return statistics

    def log(self, statistics: dict):
        if self.writer is None:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:  # tensorboard is an install requirement; a bare machine still gets metrics.jsonl
                print("warp-regail: tensorboard is not installed; scalars go to metrics.jsonl only", file=sys.stderr)
                SummaryWriter = None
            # purge_step: TensorBoard drops what an earlier, killed session logged after this run's checkpoint
            self.writer = SummaryWriter(self.run_dir, purge_step=self.resumed_at + 1) if SummaryWriter else False
        if self.writer:
            for name, value in statistics.items():
                self.writer.add_scalar(name, value, self.samples)
            self.writer.flush()
        with open(os.path.join(self.run_dir, "metrics.jsonl"), "a") as f:  # the same scalars, for scripts
            f.write(json.dumps({"iteration": self.iteration, "samples": self.samples, **statistics}) + "\n")

    def _start_logs(self):
        """Keep metrics.jsonl's rows up to the checkpoint's iteration (TensorBoard: purge_step): a run killed
        after it logged more, and a half-written last row, would otherwise show twice once resumed."""
        self.resumed_at = self.samples
        path = os.path.join(self.run_dir, "metrics.jsonl")
        if not os.path.exists(path):
            return
        kept = []
        with open(path) as f:
            for line in f:
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    break
                if row["iteration"] > self.iteration:
                    break
                kept.append(line)
        with open(path, "w") as f:
            f.writelines(kept)

    def train(self, max_samples: int, progress=None, stop=lambda: False):
        os.makedirs(self.run_dir, exist_ok=True)
        save_config(self.config, os.path.join(self.run_dir, "config.yaml"))
        self._start_logs()
        while self.samples < max_samples and not stop():
            statistics = self.iterate()
            self.log(statistics)
            if progress:
                progress(self, statistics)
            if self.iteration % self.config.train.checkpoint_every == 0:
                self.save()
        self.save()

"""The training loop: rollouts from the env, r_D from the discriminator, PPO and GAIL updates,
TensorBoard scalars, atomic checkpoints. Everything stays on the simulation device. In a run of
several ranks (learn/distributed.py) each runner owns its share of the envs; rank 0 writes the files."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import time

import torch
import warp as wp

from .assets.reader import load_character
from .config import Config, apply_stage, config_dict, save_config
from .task.env import Env, EnvSettings
from .assets.motion import bundled_clip_path, load_any_clip, load_clip
from .errors import InputError
from .learn import distributed
from .learn.checkpoint import load_checkpoint, rng_state, save_checkpoint, set_rng_state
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
# What each rank of a multi-process run holds of its own (the learner is the same on every rank): a
# checkpoint keeps rank k's as '<name>.rank<k>', beside rank 0's under the plain names.
RANK_STATE = ("env", "env_contacts", "replay")


class EnvState:
    """A runner's env arrays as a checkpoint object (state_dict / load_state_dict), or part of them."""

    def __init__(self, runner, names):
        self.runner, self.names = runner, names

    def state_dict(self) -> dict:
        return {name: value for name, value in self.runner._env_state().items() if self.names(name)}

    def load_state_dict(self, state: dict):
        self.runner._pending_env_state.update(state)


class RNG:
    """The python, numpy and torch generators of this process as a checkpoint object."""

    state_dict, load_state_dict = staticmethod(rng_state), staticmethod(set_rng_state)


class Stored:
    """A state gathered from another rank, for rank 0 to save."""

    def __init__(self, state):
        self.state = state

    def state_dict(self):
        return self.state


def raise_mismatch(name: str):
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
        raise InputError(f"character {config.character} has no bundled clip: give one (train.py train --clip FILE, "
                         "or clip=FILE)")
    return load_clip(path, character)


def make_env(config: Config, num_envs: int | None = None, seed: int | None = None, projectiles: int = 0,
             device: str | None = None, first_env: int = 0) -> Env:
    character = load_character(config.character)
    device = device or config.device
    settings = env_settings(config, num_envs or config.env.num_envs, device.startswith("cuda"), projectiles, first_env)
    return Env(character, training_clip(config, character), settings, device, config.seed if seed is None else seed)


def env_settings(config: Config, num_envs: int, cuda: bool, projectiles: int = 0, first_env: int = 0) -> EnvSettings:
    """What a run's env is built with on CUDA or on the CPU."""
    e, t = config.env, config.task
    # CUDA runs the pipeline's graph, which spreads an env's stages over lanes, unless env.lanes asks for the fused step
    fused = e.lanes > 0 if cuda else e.fused
    lanes = e.lanes if cuda and e.lanes else None
    # 0: this process's share of the cores (torchrun's ranks on this machine split them), at most one per env
    cores = max(1, (os.cpu_count() or 1) // int(os.environ.get("LOCAL_WORLD_SIZE", "1")))
    threads = min(e.threads or cores, num_envs) if fused else 1
    return EnvSettings(num_envs=num_envs, control_hz=e.control_hz, timestep=1.0 / e.physics_hz,
                       episode_seconds=e.episode_seconds,
                       fixed_gains=e.fixed_gains, terrain=e.terrain, goals=t.goals, observation=t.observation,
                       fall_fraction=t.fall_fraction, fall_penalty=t.fall_penalty, projectiles=projectiles,
                       speed_error_scale=t.speed_error_scale if t.speed_reward == "exp" else 0.0,
                       first_env=first_env, pgs=None if e.pgs == "auto" else e.pgs, env_minor=e.env_minor,
                       fused=fused, threads=threads, lanes=lanes)


def policy_file(run_dir: str) -> str | None:
    """The file that holds the actor-critic of a training run (its checkpoint) or of a shipped policy; None: neither."""
    return next((os.path.join(run_dir, name) for name in (CHECKPOINT, POLICY) if os.path.isfile(os.path.join(run_dir, name))), None)


def last_checkpoint(run_dir: str) -> str:
    """Where a stopped run stands, for its message: the iteration and samples its checkpoint holds."""
    path = os.path.join(run_dir, CHECKPOINT)
    if not os.path.exists(path):
        return "it wrote no checkpoint"
    extra = load_checkpoint(path, {}, restore_rng=False)
    return f"its last checkpoint {path} holds iteration {extra['iteration']} ({extra['samples']} samples)"


def rank_share(config: Config, ranks: int) -> tuple:
    """One rank's envs and discriminator settings in a run of `ranks`: its share of the envs, of the
    discriminator's minibatches and of the replay, so that N ranks of E envs are one run of N·E envs."""
    g = config.gail
    counts = {"env.num_envs": config.env.num_envs, "gail.minibatch_size": g.minibatch_size,
              "gail.replay_capacity": g.replay_capacity, "gail.replay_samples_per_iteration": g.replay_samples_per_iteration}
    for name, count in counts.items():
        if count % ranks:
            raise InputError(f"config {name}={count} does not split over {ranks} ranks: make it a multiple of {ranks}")
    return config.env.num_envs // ranks, dataclasses.replace(
        g, minibatch_size=g.minibatch_size // ranks, replay_capacity=g.replay_capacity // ranks,
        replay_samples_per_iteration=g.replay_samples_per_iteration // ranks)


class Runner:
    def __init__(self, config: Config, run_dir: str):
        self.config, self.run_dir = config, run_dir
        self.rank, self.world = distributed.rank(), distributed.world_size()
        num_envs, gail = rank_share(config, self.world)
        seed = config.seed + self.rank  # each rank its own envs and samples; rank 0 draws what a single process does
        torch.manual_seed(seed)
        self.env = make_env(config, num_envs, seed, device=distributed.local_device(config.device), first_env=self.rank * num_envs)
        self.device = self.env.torch_device
        torch.set_float32_matmul_precision("high")  # TF32 on GPUs that have it (the learner's matmuls); no effect on the CPU
        observations = self.env.reset()
        sizes = {name: tensor.shape[1] for name, tensor in observations.items()}
        self.observations = observations
        self.actor_critic = ActorCritic(sizes["policy"], sizes["critic"], self.env.num_actions, config.networks,
                                        config.normalizer).to(self.device)
        with torch.no_grad():  # the policy's mean starts at the rest pose (Env.rest_action)
            self.actor_critic.policy.mean[-1].bias.copy_(self.env.rest_action())
        self.ppo = PPO(self.actor_critic, config.ppo)
        self.gail = GAIL(sizes["discriminator"], config.networks, config.normalizer, gail, self.device)
        distributed.broadcast_(self.actor_critic, self.gail.discriminator)  # every rank starts from rank 0's networks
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
        """Rank 0 writes the checkpoint: the learner, the same on every rank, with its own RANK_STATE and
        RNG under the plain names, and every other rank's, gathered, as '<name>.rank<k>'."""
        objects, parts = self.stateful(), dict(CHECKPOINT_PARTS)
        own = None if self.rank == 0 else {**{name: objects[name].state_dict() for name in RANK_STATE}, "rng": rng_state()}
        states = distributed.gather(own)
        if self.rank:
            return
        for k, state in enumerate(states[1:], start=1):
            objects.update({f"{name}.rank{k}": Stored(value) for name, value in state.items()})
            parts.update({f"{part}.rank{k}": tuple(f"{name}.rank{k}" for name in names)
                          for part, names in CHECKPOINT_PARTS.items() if set(names) <= set(RANK_STATE)})
        extra = {"iteration": self.iteration, "samples": self.samples, "config": config_dict(self.config), "commit": self.commit,
                 "ranks": self.world}
        save_checkpoint(os.path.join(self.run_dir, CHECKPOINT), objects, extra, parts=parts)

    def start_from(self, source: str):
        """A new run's policy, critic and their observation normalisers as those of the run or shipped policy in
        `source` (fine-tuning); the discriminator learns anew, whose reward the policy's critic has not seen."""
        path = policy_file(source) or os.path.join(source, POLICY)  # none there: load_checkpoint's one-line error names it
        load_checkpoint(path, {"actor_critic": self.actor_critic}, restore_rng=False)

    def load(self, path: str):
        ranks = load_checkpoint(path, {}, restore_rng=False).get("ranks", 1)  # the main file's counters, before any state
        if ranks != self.world:
            raise InputError(f"{path}: written by a run of {ranks} rank(s), resumed with {self.world}; resume it with --nproc {ranks}")
        self._pending_env_state = {}
        objects = self.stateful()
        if self.rank:  # this rank's own state is under its names
            objects.update({f"{name}.rank{self.rank}": objects.pop(name) for name in RANK_STATE})
            objects[f"rng.rank{self.rank}"] = RNG()
        extra = load_checkpoint(path, objects, restore_rng=self.rank == 0)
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
        # on CUDA the rollout runs ahead of the GPU (no host sync in it): its GPU time comes from events, read after
        # the iteration's one synchronisation, so the learner's share does not take the rollout's tail
        events = [torch.cuda.Event(enable_timing=True) for _ in range(4)] if torch.device(self.device).type == "cuda" else []
        if events:
            events[0].record()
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
        if events:
            events[1].record()
        disc_reward = self.gail.reward(storage.discriminator)
        storage.rewards.copy_(total_reward(disc_reward, storage.task_rewards, c.task.w_gail, c.task.w_task))
        ppo_statistics = self.ppo.update(storage)
        if events:
            events[2].record()
        experts = env.expert_observations(storage.discriminator.shape[0] * storage.discriminator.shape[1])
        gail_statistics = self.gail.update(storage.discriminator, experts)
        if events:
            events[3].record()
        storage.clear()
        self.iteration += 1
        self.samples += c.train.rollout_steps * c.env.num_envs  # every rank's
        r_v, gains = torch.stack(r_v), torch.stack(gains).mean(0)
        values = torch.stack([disc_reward.mean(), storage.task_rewards.mean(), storage.rewards.mean(), r_v.mean(),
                              r_v.quantile(0.05), torch.stack(deviation).mean(), gains[0], gains[1]])
        distributed.average_(values)  # the run's means (r_v_p5: the mean of the ranks' 5th percentiles)
        distributed.sum_(episodes)
        count, length, falls = episodes.tolist()
        values = values.tolist()
        total = time.perf_counter() - start
        # on CUDA the GPU seconds of the rollout, of r_D and PPO's update, and of the discriminator's
        spans = [events[k].elapsed_time(events[k + 1]) / 1e3 for k in range(3)] if events else []
        if spans:
            simulation = spans[0]
        names = ("disc_reward", "task_reward", "reward_per_step", "r_v", "r_v_p5", "goal_deviation_m_s", "leg_kp_fraction",
                 "leg_kd_fraction")
        statistics = dict(zip(names, values))
        statistics.update({"episode_seconds": length / count if count else float("nan"),  # of the episodes that ended
                           "fall_rate": falls / count if count else float("nan"), "episodes_completed": count,
                           "samples_per_s": c.train.rollout_steps * c.env.num_envs / total,
                           "simulation_s": simulation, "learner_s": total - simulation})
        if spans:
            statistics.update({"ppo_s": spans[1], "gail_s": spans[2]})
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
        """Iterate to `max_samples` or until `stop()` on any rank; rank 0 writes the config, logs and checkpoints."""
        os.makedirs(self.run_dir, exist_ok=True)
        if self.rank == 0:
            save_config(self.config, os.path.join(self.run_dir, "config.yaml"))
            self._start_logs()
        while self.samples < max_samples and not distributed.any_rank(stop(), self.device):
            statistics = self.iterate()
            if self.rank == 0:
                self.log(statistics)
            if progress:
                progress(self, statistics)
            if self.iteration % self.config.train.checkpoint_every == 0:
                self.save()
        self.save()


def next_stage(config: Config) -> int | None:
    """The index of the run's first stage not yet applied, or None."""
    return next((i for i, stage in enumerate(config.stages) if not stage.done), None)


def train_run(runner: Runner, progress=None, stop=lambda: False, on_stage=None) -> Runner:
    """Train a built (and maybe resumed) runner to its config's train.max_samples, through the config's stages:
    where the samples reach a stage, the run is resumed from the checkpoint just written with the stage applied
    (marked done in config.yaml), exactly as `train --resume DIR OVERRIDES` would. Returns the last runner;
    `on_stage(index, runner)` is told of each stage applied."""
    while True:
        index = next_stage(runner.config)
        if index is not None and runner.samples >= runner.config.stages[index].samples:
            config, samples, run_dir = apply_stage(runner.config, index), runner.samples, runner.run_dir
            runner = None  # its envs and networks go before the next ones are built
            runner = Runner(config, run_dir)
            if samples:
                distributed.barrier()  # rank 0 has written the checkpoint every rank now loads
                runner.load(os.path.join(run_dir, CHECKPOINT))
            if on_stage:
                on_stage(index, runner)
            continue
        budget = runner.config.train.max_samples
        target = budget if index is None else min(budget, runner.config.stages[index].samples)
        runner.train(target, progress=progress, stop=stop)
        if runner.samples < target or runner.samples >= budget:  # stopped, or done
            return runner

"""Clipped PPO (Schulman et al. 2017) over a RolloutStorage, in the shape of CleanRL's
ppo_continuous_action.py; settings and their sources: configs/*.yaml."""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from .distributed import average_, average_gradients_, mean_std
from .networks import ActorCritic
from .storage import RolloutStorage

BATCH_FIELDS = ("policy", "critic", "actions", "log_probs", "values", "advantages", "returns")
STATISTICS = ("policy_loss", "value_loss", "entropy", "bounds_loss", "approx_kl", "clip_fraction", "policy_steps")
RATE_FACTOR = 1.5  # rsl_rl's adaptive schedule: the rate is divided or multiplied by this per minibatch


@dataclass
class PPOConfig:
    learning_rate: float  # policy (Adam)
    critic_learning_rate: float  # critic (Adam)
    gamma: float  # discount per control step
    lam: float  # GAE λ
    clip: float  # ε of the ratio (and of the value, when value_clip)
    epochs: int  # passes over each rollout
    num_minibatches: int  # per pass
    value_clip: bool
    entropy_coef: float
    bounds_coef: float  # weight of the squared excess of the action mean beyond ±1
    max_grad_norm: float  # per network
    normalize_advantage: bool  # over the whole rollout, then clamped to ±advantage_clip
    advantage_clip: float
    desired_kl: float  # the adaptive rate aims the approx KL of each minibatch at this (rsl_rl)
    max_kl: float  # beyond it the policy takes no more steps on this rollout (an early stop without host sync)
    learning_rate_range: tuple  # the adaptive rate stays in [min, max]

    def __post_init__(self):
        if not (0 < self.desired_kl < self.max_kl):
            raise ValueError(f"ppo needs 0 < desired_kl={self.desired_kl} < max_kl={self.max_kl}")
        if len(self.learning_rate_range) != 2 or not 0 < self.learning_rate_range[0] <= self.learning_rate <= self.learning_rate_range[1]:
            raise ValueError(f"ppo learning_rate={self.learning_rate} must lie in learning_rate_range={self.learning_rate_range}, both > 0")
        if self.epochs < 1 or self.num_minibatches < 1:
            raise ValueError(f"ppo epochs={self.epochs} and num_minibatches={self.num_minibatches} must be >= 1")
        if not (0 < self.gamma <= 1 and 0 <= self.lam <= 1 and self.clip > 0 and self.max_grad_norm > 0):
            raise ValueError("ppo needs 0 < gamma <= 1, 0 <= lam <= 1, clip > 0 and max_grad_norm > 0")


class PPO:
    def __init__(self, actor_critic: ActorCritic, config: PPOConfig):
        self.actor_critic, self.config = actor_critic, config
        device = next(actor_critic.parameters()).device
        rate = lambda value: torch.tensor(float(value), device=device)  # tensors: the rate changes on the device
        # "adaptive" is the KL-controlled rate; "lr" what a step uses: the adaptive rate, or 0 once the KL stop hit;
        # on CUDA tensor rates need the capturable Adam, and the fused one updates every parameter in one kernel
        cuda = device.type == "cuda"
        self.optimizer = torch.optim.Adam([
            {"params": actor_critic.policy.parameters(), "lr": rate(config.learning_rate), "adaptive": rate(config.learning_rate)},
            {"params": actor_critic.critic.parameters(), "lr": rate(config.critic_learning_rate)},
        ], capturable=cuda, fused=cuda)

    def stateful(self) -> dict:
        """What a checkpoint holds for PPO (the networks carry their normalisers; the rates are in the optimiser)."""
        return {"actor_critic": self.actor_critic, "ppo_optimizer": self.optimizer}

    @property
    def learning_rate(self) -> torch.Tensor:
        return self.optimizer.param_groups[0]["adaptive"]

    def update(self, storage: RolloutStorage) -> dict:
        """Returns and advantages from `storage.rewards`, then `epochs` passes of minibatch steps with
        the KL-adaptive policy rate; returns mean statistics (one host synchronisation, at the end).
        The critic learns returns normalised by their running statistics (values are denormalised)."""
        c, policy, critic = self.config, self.actor_critic.policy, self.actor_critic.critic
        value_normalizer, group = self.actor_critic.value_normalizer, self.optimizer.param_groups[0]
        storage.compute_returns(c.gamma, c.lam)
        value_normalizer.update(storage.returns)
        if c.normalize_advantage:  # in place: the raw advantages are not needed once returns exist
            a = storage.advantages
            mean, std = mean_std(a)  # over every rank's rollout
            a.copy_(((a - mean) / (std + 1e-8)).clamp(-c.advantage_clip, c.advantage_clip))
        moving = torch.ones((), dtype=torch.bool, device=storage.rewards.device)
        statistics = []
        for _ in range(c.epochs):
            for batch in storage.minibatches(c.num_minibatches, BATCH_FIELDS):
                distribution = policy.distribution(batch["policy"])
                log_ratio = distribution.log_prob(batch["actions"]).sum(-1) - batch["log_probs"]
                ratio = log_ratio.exp()
                with torch.no_grad():  # rsl_rl's schedule on the KL this minibatch has drifted so far, then the stop
                    approx_kl = ((ratio - 1) - log_ratio).mean()  # the low-variance estimator (Schulman's blog)
                    average_(approx_kl)  # every rank takes the same rate and stop decisions
                    clip_fraction = ((ratio - 1).abs() > c.clip).float().mean()
                    factor = torch.where(approx_kl > 2 * c.desired_kl, 1 / RATE_FACTOR,
                                         torch.where(approx_kl < c.desired_kl / 2, RATE_FACTOR, 1.0))
                    group["adaptive"].mul_(factor).clamp_(*c.learning_rate_range)
                    moving &= approx_kl <= c.max_kl
                    group["lr"].copy_(group["adaptive"] * moving)
                advantages = batch["advantages"]
                policy_loss = torch.max(-advantages * ratio, -advantages * ratio.clamp(1 - c.clip, 1 + c.clip)).mean()

                values, returns = critic(batch["critic"]), value_normalizer(batch["returns"])
                value_error = (values - returns).square()
                if c.value_clip:
                    old = value_normalizer(batch["values"])
                    clipped = old + (values - old).clamp(-c.clip, c.clip)
                    value_error = torch.max(value_error, (clipped - returns).square())
                value_loss = 0.5 * value_error.mean()

                entropy = distribution.entropy().sum(-1).mean()
                mean = distribution.mean
                bounds_loss = (F.relu(mean - 1).square() + F.relu(-1 - mean).square()).sum(-1).mean()
                # separate networks and Adam: a value-loss weight would change nothing, so there is none
                loss = policy_loss + value_loss - c.entropy_coef * entropy + c.bounds_coef * bounds_loss

                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                average_gradients_(self.actor_critic.parameters())
                # clipped per network so a large value gradient cannot shrink the policy's step
                torch.nn.utils.clip_grad_norm_(policy.parameters(), c.max_grad_norm)
                torch.nn.utils.clip_grad_norm_(critic.parameters(), c.max_grad_norm)
                self.optimizer.step()
                statistics.append(torch.stack([policy_loss, value_loss, entropy, bounds_loss, approx_kl, clip_fraction,
                                               moving.float()]).detach())
        values, returns = storage.values.flatten(), storage.returns.flatten()
        explained = 1 - (returns - values).var() / returns.var().clamp_min(1e-8)  # of the values the rollout acted with
        summary = torch.cat([torch.stack(statistics).mean(0), torch.stack([explained, self.learning_rate.float()])])
        average_(summary)  # means over ranks, whichever rank logs them
        return dict(zip(STATISTICS + ("explained_variance", "learning_rate"), summary.tolist()))

"""GAIL discriminator on the discriminator observation (Φ + Δg for the agent, Φ(clip) with Δg = 0
for the expert), its replay buffer of agent samples, the reward r_D, and the total reward.

The loss is the AMP recipe of IsaacGymEnvs `amp_continuous.py` `_disc_loss`:
BCE on logits (agent 0, expert 1), a gradient penalty on expert samples, logit regularisation of
the last layer and weight decay of all weights. The penalty is taken w.r.t. the normalised input,
as IsaacGymEnvs and MimicKit do (gbionics/amp-rsl-rl PR #58 on that choice). Or the penalty of
ML-Agents' GAIL, the paper's trainer: WGAN-GP's (‖∂sigmoid(D)/∂x‖ − 1)² at random points between agent
and expert samples (Gulrajani et al. 2017), which keeps D graded all the way from agent to expert.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F

from .distributed import average_, average_gradients_
from .networks import Discriminator, NetworkConfig
from .normalizer import Normalizer, NormalizerConfig

# r_D = −log(max(1 − sigmoid(D), 1e-4)): IsaacGymEnvs `_calc_disc_rewards` (and MimicKit); ML-Agents'
# GAIL reward −log(1 − D) is the same form. Written as softplus(D) capped at −log(1e-4) ≈ 9.21.
REWARD_MAX = -math.log(1e-4)
SAVED_BYTES = 15 * 2 ** 20  # a checkpoint keeps at most this much replay: a returned file holds 16 MB at most
PENALTY_POINTS = ("expert", "interpolated")  # where the gradient penalty is taken: AMP's R1, or ML-Agents' WGAN-GP
STATISTICS = ("loss", "bce", "grad_penalty", "agent_accuracy", "expert_accuracy", "agent_logit", "expert_logit", "steps_taken")


@dataclass
class GAILConfig:
    learning_rate: float  # discriminator (Adam)
    steps_per_iteration: int  # discriminator steps after each PPO update
    minibatch_size: int  # per side: fresh agent, replayed agent, and expert samples each
    grad_penalty: float  # weight of the gradient penalty
    logit_reg: float  # weight of ‖W_logit‖²
    weight_decay: float  # weight of Σ‖W‖² over all layers
    replay_capacity: int  # agent samples kept (FIFO)
    replay_samples_per_iteration: int  # once the buffer is full, this many random new samples enter per iteration
    normalize_with_expert: bool  # fit the normaliser to agent + expert samples (else agent only; never expert only)
    max_accuracy: float  # a step whose minibatch the discriminator already classifies this well is skipped: r_D stays graded
    penalty_points: str = "expert"  # PENALTY_POINTS: mean ‖∂D/∂x‖² at expert samples, or ML-Agents' interpolated one

    def __post_init__(self):
        if self.penalty_points not in PENALTY_POINTS:
            raise ValueError(f"gail penalty_points must be one of {', '.join(PENALTY_POINTS)}, got '{self.penalty_points}'")
        if min(self.steps_per_iteration, self.minibatch_size, self.replay_capacity) < 1:
            raise ValueError("gail steps_per_iteration, minibatch_size and replay_capacity must be >= 1")


class ReplayBuffer:
    """Fixed-capacity FIFO of agent discriminator observations on the device; never returns unwritten rows."""

    def __init__(self, capacity: int, size: int, device):
        self.data = torch.zeros(capacity, size, device=device)
        self.capacity, self.head, self.count = capacity, 0, 0

    def push(self, x: torch.Tensor):
        x = x[-self.capacity:]
        index = (self.head + torch.arange(x.shape[0], device=x.device)) % self.capacity
        self.data[index] = x
        self.head = (self.head + x.shape[0]) % self.capacity
        self.count = min(self.count + x.shape[0], self.capacity)

    def sample(self, n: int) -> torch.Tensor:
        return self.data[torch.randint(0, self.count, (n,), device=self.data.device)]

    def state_dict(self) -> dict:
        """The written rows, or the newest that fit SAVED_BYTES (a resumed run then refills the rest,
        so it is bitwise only while the buffer fits); clone so torch.save stores only them."""
        keep = min(self.count, SAVED_BYTES // (self.data.shape[1] * self.data.element_size()))
        if keep == self.count:  # rows [0, count) are the written ones (FIFO from row 0)
            return {"data": self.data[: self.count].clone(), "head": self.head, "count": self.count}
        rows = (self.head - keep + torch.arange(keep, device=self.data.device)) % self.capacity
        return {"data": self.data[rows].clone(), "head": keep % self.capacity, "count": keep}

    def load_state_dict(self, state: dict):
        data = state["data"]
        if data.shape[1:] != self.data.shape[1:] or data.shape[0] > self.capacity:
            raise ValueError(f"replay buffer rows {tuple(data.shape)} do not fit a buffer of {tuple(self.data.shape)}")
        self.data[: data.shape[0]] = data.to(self.data.device)
        self.head, self.count = state["head"], state["count"]


def input_gradient(discriminator: Discriminator, x: torch.Tensor, squash=None):
    """D(x) and ∂squash(D)/∂x (∂D/∂x without `squash`), differentiable in the discriminator's weights."""
    x = x.detach().requires_grad_(True)
    logits = discriminator(x)
    (gradient,) = torch.autograd.grad((logits if squash is None else squash(logits)).sum(), x, create_graph=True)
    return logits, gradient


def logits_and_gradient_penalty(discriminator: Discriminator, x: torch.Tensor):
    """D(x) and mean over samples of ‖∂D/∂x‖² (R1), differentiable in the discriminator's weights."""
    logits, gradient = input_gradient(discriminator, x)
    return logits, gradient.square().sum(-1).mean()


def interpolated_gradient_penalty(discriminator: Discriminator, agent: torch.Tensor, expert: torch.Tensor):
    """ML-Agents' GAIL penalty: mean of (‖∂sigmoid(D)/∂x‖ − 1)² at x = ε·agent + (1 − ε)·expert, ε uniform
    per element as there; differentiable in the discriminator's weights."""
    epsilon = torch.rand_like(expert)
    _, gradient = input_gradient(discriminator, epsilon * agent + (1 - epsilon) * expert, torch.sigmoid)
    return ((gradient.square().sum(-1) + 1e-7).sqrt() - 1).square().mean()  # ML-Agents' safe norm: finite at 0


def total_reward(disc_reward: torch.Tensor, task_reward: torch.Tensor, w_gail: float, w_task: float) -> torch.Tensor:
    """The reward PPO maximises (paper Fig. 2: the sum of goal and discriminator rewards)."""
    return w_gail * disc_reward + w_task * task_reward


class GAIL:
    def __init__(self, obs_size: int, networks: NetworkConfig, normalizer: NormalizerConfig, config: GAILConfig, device):
        self.config = config
        self.discriminator = Discriminator(obs_size, networks).to(device)
        self.normalizer = Normalizer(obs_size, normalizer).to(device)
        # a tensor rate that a winning discriminator sets to 0 on the device (no host branch); fused on CUDA as PPO's
        cuda = torch.device(device).type == "cuda"
        self.optimizer = torch.optim.Adam(self.discriminator.parameters(), lr=torch.tensor(config.learning_rate, device=device),
                                          capturable=cuda, fused=cuda)
        self.replay = ReplayBuffer(config.replay_capacity, obs_size, device)

    def stateful(self) -> dict:
        """What a checkpoint holds for the discriminator."""
        return {"discriminator": self.discriminator, "discriminator_normalizer": self.normalizer,
                "discriminator_optimizer": self.optimizer, "replay": self.replay}

    @torch.no_grad()
    def reward(self, obs: torch.Tensor) -> torch.Tensor:
        """r_D of raw discriminator observations (..., size): −log(1 − sigmoid(D)), capped at REWARD_MAX."""
        return F.softplus(self.discriminator(self.normalizer(obs))).clamp(max=REWARD_MAX)

    def loss(self, agent: torch.Tensor, expert: torch.Tensor):
        """Discriminator loss of normalised agent and expert batches, and its statistics (a tensor)."""
        c, d = self.config, self.discriminator
        agent_logits = d(agent)
        if c.penalty_points == "expert":
            expert_logits, grad_penalty = logits_and_gradient_penalty(d, expert)
        else:  # agent rows drawn over fresh and replayed samples, one per expert row
            expert_logits = d(expert)
            pairs = agent[torch.randint(0, agent.shape[0], (expert.shape[0],), device=agent.device)]
            grad_penalty = interpolated_gradient_penalty(d, pairs, expert)
        bce = 0.5 * (F.binary_cross_entropy_with_logits(agent_logits, torch.zeros_like(agent_logits))
                     + F.binary_cross_entropy_with_logits(expert_logits, torch.ones_like(expert_logits)))
        weights = sum(w.square().sum() for w in d.weights())
        loss = bce + c.grad_penalty * grad_penalty + c.logit_reg * d.logits.weight.square().sum() + c.weight_decay * weights
        with torch.no_grad():
            statistics = torch.stack([loss, bce, grad_penalty, (agent_logits < 0).float().mean(),
                                      (expert_logits > 0).float().mean(), agent_logits.mean(), expert_logits.mean()])
        return loss, statistics

    def step(self, negatives: torch.Tensor, positives: torch.Tensor) -> torch.Tensor:
        """One Adam step on normalised agent and expert minibatches, every rank's in a multi-process
        run; a step whose minibatches the discriminator already classifies above max_accuracy is
        skipped (rate 0, on the device). Returns the step's statistics (STATISTICS)."""
        c = self.config
        loss, statistics = self.loss(negatives, positives)
        average_(statistics)  # every rank skips the same steps
        winning = 0.5 * (statistics[3] + statistics[4]) > c.max_accuracy
        self.optimizer.param_groups[0]["lr"].fill_(c.learning_rate).masked_fill_(winning, 0.0)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        average_gradients_(self.discriminator.parameters())
        self.optimizer.step()
        return torch.cat([statistics, (~winning).float()[None]])

    def update(self, agent: torch.Tensor, expert: torch.Tensor) -> dict:
        """Fit the normaliser, take `steps_per_iteration` Adam steps, then push agent samples into the replay.
        `agent`: raw discriminator observations of this rollout (M, size); `expert`: raw expert
        observations (E, size), sampled with replacement. Returns mean statistics."""
        c = self.config
        agent, expert = agent.reshape(-1, agent.shape[-1]), expert.reshape(-1, expert.shape[-1])
        self.normalizer.update(torch.cat([agent, expert]) if c.normalize_with_expert else agent)
        agent_normalized, expert_normalized = self.normalizer(agent), self.normalizer(expert)
        device, statistics = agent.device, []
        for _ in range(c.steps_per_iteration):
            negatives = agent_normalized[torch.randint(0, agent.shape[0], (c.minibatch_size,), device=device)]
            if self.replay.count:
                negatives = torch.cat([negatives, self.normalizer(self.replay.sample(c.minibatch_size))])
            positives = expert_normalized[torch.randint(0, expert.shape[0], (c.minibatch_size,), device=device)]
            statistics.append(self.step(negatives, positives))
        if self.replay.count == self.replay.capacity:
            agent = agent[torch.randperm(agent.shape[0], device=device)[: c.replay_samples_per_iteration]]
        self.replay.push(agent)
        return dict(zip(STATISTICS, torch.stack(statistics).mean(0).tolist()))

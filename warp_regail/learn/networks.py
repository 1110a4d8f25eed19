"""Policy, critic and discriminator MLPs, and the actor-critic pair with its observation normalisers.

Initialisation (IsaacGymEnvs AMP, ASE, MimicKit): hidden layers keep torch's default; the policy's mean layer is
U(±mean_init_scale) (MimicKit `actor_init_output_scale` 0.01) so first actions sit at the middle of
the action box; the discriminator's logit layer is U(±logit_init_scale) (IsaacGymEnvs
`DISC_LOGIT_INIT_SCALE` 1.0); output biases are zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from .normalizer import Normalizer, NormalizerConfig

ACTIVATIONS = {"relu": nn.ReLU, "elu": nn.ELU, "silu": nn.SiLU, "tanh": nn.Tanh}
STD_TYPES = ("fixed", "learned")


@dataclass
class NetworkConfig:
    policy_hidden: tuple  # hidden layer widths
    critic_hidden: tuple
    discriminator_hidden: tuple
    activation: str  # one of ACTIVATIONS
    std_type: str  # "fixed" (a constant) or "learned" (a state-independent parameter)
    action_std: float  # the fixed std, or the learned std's initial value, in action units ([-1, 1] box)
    mean_init_scale: float  # policy mean layer ~ U(±scale)
    logit_init_scale: float  # discriminator logit layer ~ U(±scale)

    def __post_init__(self):
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"networks activation must be one of {', '.join(ACTIVATIONS)}, got '{self.activation}'")
        if self.std_type not in STD_TYPES:
            raise ValueError(f"networks std_type must be one of {', '.join(STD_TYPES)}, got '{self.std_type}'")
        if self.action_std <= 0:
            raise ValueError(f"networks action_std={self.action_std} must be > 0")


def mlp(in_size: int, hidden: tuple, out_size: int, activation: str, out_init_scale: float | None = None) -> nn.Sequential:
    """Linear layers with `activation` between them; the output layer optionally ~ U(±out_init_scale)."""
    layers, size = [], in_size
    for width in hidden:
        layers += [nn.Linear(size, width), ACTIVATIONS[activation]()]
        size = width
    out = nn.Linear(size, out_size)
    if out_init_scale is not None:
        nn.init.uniform_(out.weight, -out_init_scale, out_init_scale)
        nn.init.zeros_(out.bias)
    return nn.Sequential(*layers, out)


class Policy(nn.Module):
    """Diagonal Gaussian over actions in the [-1, 1] box (the env clamps samples, the bounds loss keeps the mean inside)."""

    def __init__(self, obs_size: int, action_size: int, config: NetworkConfig):
        super().__init__()
        self.mean = mlp(obs_size, config.policy_hidden, action_size, config.activation, config.mean_init_scale)
        log_std = torch.full((action_size,), math.log(config.action_std))
        if config.std_type == "learned":
            self.log_std = nn.Parameter(log_std)
        else:
            self.register_buffer("log_std", log_std)

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        if not isinstance(self.log_std, nn.Parameter):  # a fixed σ is the config's: a resume may lower it (annealing by resume)
            state_dict[prefix + "log_std"] = self.log_std.detach().clone()
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Normal:
        mean = self.mean(obs)
        # validation would read tensors back to the host at every call
        return torch.distributions.Normal(mean, self.log_std.exp().expand_as(mean), validate_args=False)


class Critic(nn.Module):
    def __init__(self, obs_size: int, config: NetworkConfig):
        super().__init__()
        self.value = mlp(obs_size, config.critic_hidden, 1, config.activation)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.value(obs).squeeze(-1)


class Discriminator(nn.Module):
    """D(x): a logit, > 0 for "expert"; `logits` is the last layer (logit regularisation)."""

    def __init__(self, obs_size: int, config: NetworkConfig):
        super().__init__()
        self.net = mlp(obs_size, config.discriminator_hidden, 1, config.activation, config.logit_init_scale)
        self.logits = self.net[-1]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs).squeeze(-1)

    def weights(self) -> list:
        return [m.weight for m in self.net if isinstance(m, nn.Linear)]


class ActorCritic(nn.Module):
    """Policy and critic with their running normalisers; observations are the env's dicts of raw tensors."""

    def __init__(self, policy_obs_size: int, critic_obs_size: int, action_size: int,
                 networks: NetworkConfig, normalizer: NormalizerConfig):
        super().__init__()
        self.policy = Policy(policy_obs_size, action_size, networks)
        self.critic = Critic(critic_obs_size, networks)
        self.policy_normalizer = Normalizer(policy_obs_size, normalizer)
        self.critic_normalizer = Normalizer(critic_obs_size, normalizer)
        # The critic predicts returns in units of their running std (rl_games normalize_value, as AMP): a value
        # scale that moves with the rewards does not move the critic's targets (ppo.py updates it).
        self.value_normalizer = Normalizer(1, normalizer)

    def values(self, critic_obs: torch.Tensor) -> torch.Tensor:
        """V in return units of normalised critic observations."""
        return self.value_normalizer.denormalize(self.critic(critic_obs)[..., None])[..., 0]

    @torch.no_grad()
    def act(self, observations: dict, update_normalizers: bool = True) -> dict:
        """Sample actions; returns what storage.add needs (normalised observations, actions, log-probs, values)."""
        if update_normalizers:
            self.policy_normalizer.update(observations["policy"])
            self.critic_normalizer.update(observations["critic"])
        policy_obs = self.policy_normalizer(observations["policy"])
        critic_obs = self.critic_normalizer(observations["critic"])
        distribution = self.policy.distribution(policy_obs)
        actions = distribution.rsample()  # sample() calls torch.normal, whose std check reads back to the host
        return {"policy": policy_obs, "critic": critic_obs, "actions": actions,
                "log_probs": distribution.log_prob(actions).sum(-1), "values": self.values(critic_obs)}

    @torch.no_grad()
    def mean_action(self, observations: dict) -> torch.Tensor:
        """The deterministic action (play, eval)."""
        return self.policy.mean(self.policy_normalizer(observations["policy"]))

    @torch.no_grad()
    def value(self, critic_observations: torch.Tensor) -> torch.Tensor:
        """V of raw critic observations, e.g. the final observation of a timed-out episode."""
        return self.values(self.critic_normalizer(critic_observations))

"""PPO + GAIL learner in torch: networks, normalisers, rollout storage, updates, checkpoints. It sees
torch tensors only and may import `warp_regail.errors` and itself: no kernels, sim/, assets/ or task/,
so that it serves any env with the same tensor interface (warp_regail/runner.py wires it to ours).

A runner's iteration, with `env` returning torch dicts on the simulation device:
    act = actor_critic.act(observations)                      # normalises, samples, values
    ... env.step(act["actions"]) ...; storage.add(**act, discriminator=..., task_rewards=...,
        terminated=..., truncated=..., next_values=...)      # T times
    storage.rewards.copy_(total_reward(gail.reward(storage.discriminator), storage.task_rewards, w_gail, w_task))
    ppo.update(storage); gail.update(storage.discriminator, env.expert_observations(n)); storage.clear()
"""

from .checkpoint import load_checkpoint, save_checkpoint
from .gail import GAIL, GAILConfig, ReplayBuffer, total_reward
from .networks import ActorCritic, Critic, Discriminator, NetworkConfig, Policy
from .normalizer import Normalizer, NormalizerConfig
from .ppo import PPO, PPOConfig
from .storage import RolloutStorage, gae

__all__ = ["ActorCritic", "Critic", "Discriminator", "GAIL", "GAILConfig", "NetworkConfig", "Normalizer",
           "NormalizerConfig", "PPO", "PPOConfig", "Policy", "ReplayBuffer", "RolloutStorage", "gae",
           "load_checkpoint", "save_checkpoint", "total_reward"]

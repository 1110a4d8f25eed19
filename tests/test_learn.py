"""Learner in torch, on cpu (and cuda when present): normaliser, GAE, PPO on a small task, the
discriminator on real clip frames, gradient penalty and replay buffer, each against a reference we did
not write (checkpoints and configs: test_checkpoints.py)."""

import json
import math
import os

import numpy as np
import pytest
import torch

from conftest import shared_data
from warp_regail.config import load_config
from warp_regail.errors import InputError
from warp_regail.learn import GAIL, PPO, ActorCritic, Normalizer, ReplayBuffer, RolloutStorage, gae, total_reward
from warp_regail.learn.gail import REWARD_MAX, interpolated_gradient_penalty, logits_and_gradient_penalty
from warp_regail.learn.networks import Discriminator

CONFIGS = os.path.join(os.path.dirname(__file__), "..", "configs")
HUMANOID = os.path.join(CONFIGS, "humanoid_walk.yaml")
SMALL = ["networks.policy_hidden=[64, 64]", "networks.critic_hidden=[64, 64]", "networks.discriminator_hidden=[128, 128]",
         "gail.minibatch_size=256", "gail.steps_per_iteration=8", "gail.learning_rate=1e-3",
         "gail.replay_capacity=4096", "gail.replay_samples_per_iteration=256"]
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def small_config(*overrides):
    return load_config(HUMANOID, SMALL + list(overrides))


def one_line_error(call, *words):
    with pytest.raises(InputError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message, message
    for word in words:
        assert word in message, message
    return message


# --- normaliser ---------------------------------------------------------------------------------

def test_normalizer_matches_float64_statistics_and_keeps_constant_columns_at_zero():
    config = small_config().normalizer
    rng = np.random.default_rng(0)
    batches = [rng.normal(3.0, 2.0, (n, 4)) for n in (1, 7, 100, 33)]
    for b in batches:
        b[:, 2] = 0.0  # a feature that is always 0 (Δg in the clip)
        b[:, 3] = 0.7  # and a constant one
    normalizer = Normalizer(4, config)
    for b in batches:
        normalizer.update(torch.tensor(b, dtype=torch.float32))
    every = np.concatenate(batches).astype(np.float32).astype(np.float64)
    assert np.allclose(normalizer.mean.numpy(), every.mean(0), rtol=0, atol=1e-12)
    assert np.allclose(normalizer.var.numpy(), every.var(0), rtol=1e-12, atol=1e-12)
    out = normalizer(torch.tensor(every, dtype=torch.float32)).numpy()
    assert np.all(np.isfinite(out))
    assert np.abs(out[:, 2:]).max() < 1e-3  # constant columns map to ~0, not to the clip
    assert np.allclose(out[:, :2], np.clip((every[:, :2] - every[:, :2].mean(0)) / every[:, :2].std(0), -5, 5), atol=1e-5)


def test_discriminator_normalizer_is_fitted_to_agent_samples_so_zero_expert_columns_do_not_saturate():
    config = small_config()
    torch.manual_seed(0)
    expert = torch.cat([torch.randn(512, 3), torch.zeros(512, 2)], 1)  # Φ, then Δg = 0
    agent = torch.cat([torch.randn(512, 3), 0.3 * torch.randn(512, 2)], 1)
    gail = GAIL(5, config.networks, config.normalizer, config.gail, "cpu")
    gail.update(agent, expert)
    normalized = gail.normalizer(agent)[:, 3:]
    # agent + expert stats: std 0.3/√2, so agent deviations have std √2 after normalising and rarely clip
    assert 1.2 < normalized.std().item() < 1.6
    assert (normalized.abs() == config.normalizer.clip).float().mean() < 0.01
    expert_only = Normalizer(5, config.normalizer)  # the ML-Agents failure: stats of the clip alone
    expert_only.update(expert)
    assert (expert_only(agent)[:, 3:].abs() == config.normalizer.clip).float().mean() > 0.95


def test_normalizer_freezes_after_max_samples():
    config = small_config("normalizer.max_samples=100").normalizer
    normalizer = Normalizer(2, config)
    normalizer.update(torch.randn(100, 2))
    frozen = {k: v.clone() for k, v in normalizer.state_dict().items()}
    normalizer.update(torch.randn(50, 2) + 10)
    assert all(torch.equal(frozen[k], v) for k, v in normalizer.state_dict().items())


# --- GAE and storage ----------------------------------------------------------------------------

def reference_advantages(rewards, values, next_values, terminated, truncated, gamma, lam):
    """Forward view in float64: A_t = Σ_k (γλ)^k δ_{t+k} up to the end of the episode, δ with
    a zero value after a termination and the final state's value after a timeout."""
    steps, envs = len(rewards), len(rewards[0])
    advantages = [[0.0] * envs for _ in range(steps)]
    for e in range(envs):
        for t in range(steps):
            total, weight = 0.0, 1.0
            for k in range(t, steps):
                bootstrap = 0.0 if terminated[k][e] else next_values[k][e]
                total += weight * (rewards[k][e] + gamma * bootstrap - values[k][e])
                if terminated[k][e] or truncated[k][e]:
                    break
                weight *= gamma * lam
            advantages[t][e] = total
    return advantages


def test_gae_matches_float64_reference_with_terminations_and_timeouts():
    rng = np.random.default_rng(1)
    steps, envs, gamma, lam = 9, 6, 0.97, 0.9
    rewards, values, next_values = (rng.normal(size=(steps, envs)) for _ in range(3))
    done = rng.random((steps, envs)) < 0.3
    terminated = done & (rng.random((steps, envs)) < 0.5)
    truncated = done & ~terminated
    expected = np.array(reference_advantages(rewards.tolist(), values.tolist(), next_values.tolist(),
                                             terminated.tolist(), truncated.tolist(), gamma, lam))
    as_torch = [torch.tensor(a, dtype=torch.float32) for a in (rewards, values, next_values)]
    advantages, returns = gae(*as_torch, torch.tensor(terminated), torch.tensor(truncated), gamma, lam)
    assert np.allclose(advantages.numpy(), expected, atol=1e-5)
    assert np.allclose(returns.numpy(), expected + values, atol=1e-5)


def test_timeout_bootstraps_from_the_final_state_and_a_fall_does_not():
    # one env, 2 steps, the episode ends at step 1; the final state is worth 10, the next episode's start 5
    gamma, lam = 0.9, 0.8
    rewards, values, next_values = torch.tensor([[1.0], [1.0]]), torch.tensor([[2.0], [3.0]]), torch.tensor([[3.0], [10.0]])
    end, no = torch.tensor([[False], [True]]), torch.zeros(2, 1, dtype=torch.bool)
    fall, _ = gae(rewards, values, next_values, end, no, gamma, lam)
    timeout, _ = gae(rewards, values, next_values, no, end, gamma, lam)
    assert fall[1, 0].item() == pytest.approx(1.0 - 3.0)
    assert timeout[1, 0].item() == pytest.approx(1.0 + gamma * 10.0 - 3.0)
    assert timeout[0, 0].item() - fall[0, 0].item() == pytest.approx(gamma * lam * gamma * 10.0)


def test_minibatches_partition_the_rollout():
    storage = RolloutStorage(4, 6, {"policy": 2, "critic": 2, "discriminator": 1}, 1, "cpu")
    storage.returns.copy_(torch.arange(24, dtype=torch.float32).view(4, 6))
    seen = torch.cat([b["returns"] for b in storage.minibatches(3, ("returns",))])
    assert sorted(seen.tolist()) == list(range(24))
    with pytest.raises(ValueError):
        next(storage.minibatches(5, ("returns",)))


# --- PPO ----------------------------------------------------------------------------------------

class PointMass:
    """2-D point and goal drawn in [-1, 1]²; the action moves it by 0.2·a; reward 1 − distance;
    timeout after 16 steps, termination when it leaves |x| ≤ 1.5. Auto-resets, returns the final obs."""

    def __init__(self, num_envs, seed, device="cpu"):
        self.generator = torch.Generator(device=device).manual_seed(seed)
        self.position, self.goal = torch.zeros(num_envs, 2, device=device), torch.zeros(num_envs, 2, device=device)
        self.time = torch.zeros(num_envs, dtype=torch.long, device=device)
        self.reset(torch.ones(num_envs, dtype=torch.bool, device=device))

    def reset(self, mask):
        count = int(mask.sum())
        device = self.position.device
        self.position[mask] = torch.rand(count, 2, generator=self.generator, device=device) * 2 - 1
        self.goal[mask] = torch.rand(count, 2, generator=self.generator, device=device) * 2 - 1
        self.time[mask] = 0

    def observations(self):
        obs = torch.cat([self.position, self.goal], 1)
        return {"policy": obs, "critic": obs, "discriminator": obs}

    def step(self, actions):
        self.position = self.position + 0.2 * actions.clamp(-1, 1)
        self.time += 1
        distance = (self.position - self.goal).norm(dim=1)
        terminated = self.position.abs().max(1).values > 1.5
        truncated = (self.time >= 16) & ~terminated
        final = self.observations()
        self.reset(terminated | truncated)
        return self.observations(), 1 - distance, terminated, truncated, final, distance


def final_distance(actor_critic, device, seed=123):
    env = PointMass(256, seed, device)
    observations = env.observations()
    for _ in range(16):
        observations, _, _, _, _, distance = env.step(actor_critic.mean_action(observations))
    return distance.mean().item()


def test_ppo_alone_learns_point_mass_reaching(device):
    torch.manual_seed(0)
    config = small_config("networks.std_type=learned", "networks.action_std=0.5", "ppo.learning_rate=3e-3",
                          "ppo.critic_learning_rate=3e-3", "ppo.num_minibatches=4", "ppo.epochs=4", "ppo.gamma=0.9")
    envs, steps = 64, 32
    env = PointMass(envs, 0, device)
    actor_critic = ActorCritic(4, 4, 2, config.networks, config.normalizer).to(device)
    ppo = PPO(actor_critic, config.ppo)
    storage = RolloutStorage(steps, envs, {"policy": 4, "critic": 4, "discriminator": 4}, 2, device)
    before = final_distance(actor_critic, device)
    observations = env.observations()
    for _ in range(20):
        for _ in range(steps):
            act = actor_critic.act(observations)
            observations, reward, terminated, truncated, final, _ = env.step(act["actions"])
            next_values = torch.where(truncated, actor_critic.value(final["critic"]), actor_critic.value(observations["critic"]))
            storage.add(**act, discriminator=final["discriminator"], task_rewards=reward, terminated=terminated,
                        truncated=truncated, next_values=next_values)
        storage.rewards.copy_(storage.task_rewards)
        statistics = ppo.update(storage)
        storage.clear()
        assert all(math.isfinite(v) for v in statistics.values())
    after = final_distance(actor_critic, device)
    assert before > 0.5  # the untrained policy barely moves: the mean distance of two uniform points in [-1, 1]² (≈1.04)
    assert after < 0.1, (before, after)


def test_bounds_loss_pushes_the_action_mean_back_into_the_box():
    config = small_config("ppo.epochs=1", "ppo.num_minibatches=1", "ppo.learning_rate=1e-2")
    actor_critic = ActorCritic(3, 3, 2, config.networks, config.normalizer)
    with torch.no_grad():  # the mean is (2, -2) everywhere: each action is 1 beyond its bound
        actor_critic.policy.mean[-1].weight.zero_()
        actor_critic.policy.mean[-1].bias.copy_(torch.tensor([2.0, -2.0]))
    ppo = PPO(actor_critic, config.ppo)
    storage = RolloutStorage(8, 4, {"policy": 3, "critic": 3, "discriminator": 1}, 2, "cpu")
    storage.policy.normal_()
    storage.actions.copy_(torch.tensor([2.0, -2.0]))  # the actions the policy's mean takes, and their log-probabilities:
    storage.log_probs.copy_(actor_critic.policy.distribution(storage.policy).log_prob(storage.actions).sum(-1).detach())
    statistics = ppo.update(storage)  # zero rewards, so zero advantages: only the bounds loss moves the policy
    assert statistics["bounds_loss"] == pytest.approx(2.0)  # (2 − 1)² + (−1 + 2)²
    mean = actor_critic.mean_action({"policy": storage.policy.view(-1, 3)})
    assert mean[:, 0].max() < 2.0 and mean[:, 1].min() > -2.0


def kl_after_one_update(*overrides):
    """One PPO update on a fixed rollout of a point-mass batch at a large rate; returns the PPO, its
    statistics and the mean KL(old || new) of the policy on that batch, in closed form (Gaussians)."""
    torch.manual_seed(0)
    config = small_config("networks.std_type=learned", "networks.action_std=0.5", "ppo.learning_rate=0.05",
                          "ppo.epochs=8", "ppo.num_minibatches=4", "ppo.learning_rate_range=[1.0e-6, 0.05]",
                          "ppo.clip=10.0", *overrides)  # a ratio clip that does not hold the step: the KL control must
    actor_critic = ActorCritic(4, 4, 2, config.networks, config.normalizer)
    ppo = PPO(actor_critic, config.ppo)
    env, storage = PointMass(64, 0), RolloutStorage(16, 64, {"policy": 4, "critic": 4, "discriminator": 4}, 2, "cpu")
    observations = env.observations()
    for _ in range(16):
        act = actor_critic.act(observations)
        observations, reward, terminated, truncated, final, _ = env.step(act["actions"])
        storage.add(**act, discriminator=final["discriminator"], task_rewards=reward, terminated=terminated,
                    truncated=truncated, next_values=actor_critic.value(final["critic"]))
    storage.rewards.copy_(storage.task_rewards)
    old = actor_critic.policy.distribution(storage.policy)
    old = torch.distributions.Normal(old.mean.detach(), old.stddev.detach())
    statistics = ppo.update(storage)
    new = actor_critic.policy.distribution(storage.policy)
    return ppo, statistics, torch.distributions.kl_divergence(old, new).sum(-1).mean().item()


def test_kl_control_lowers_the_rate_and_stops_an_oversized_update():
    ppo, statistics, kl = kl_after_one_update()
    _, _, uncontrolled = kl_after_one_update("ppo.max_kl=1.0e9", "ppo.learning_rate_range=[0.05, 0.05]")
    assert uncontrolled > 10 * ppo.config.max_kl  # 0.05 for 32 steps, unclipped, is an oversized update ...
    assert ppo.learning_rate.item() < 0.05 / 1.5  # ... the rate came down ...
    assert statistics["policy_steps"] < 1.0  # ... the policy stopped stepping once past max_kl ...
    assert kl < uncontrolled / 5  # ... and the policy stayed far nearer its old self (the first steps overshoot already)


# --- discriminator ------------------------------------------------------------------------------

def walk_frames():
    with open(shared_data("humanoid3d_walk.txt")) as file:
        return torch.tensor(json.load(file)["Frames"], dtype=torch.float32)


@pytest.mark.parametrize("penalty", ["gail.penalty_points=expert", "gail.penalty_points=interpolated"])
def test_discriminator_separates_clip_frames_from_random_rows(device, penalty):
    """Expert rows: the 39 frames (44 numbers each) of DeepMimic's walk; agent rows: uniform over a box
    1.5 times the clip's range in every column. Held out: midpoints of consecutive frames, fresh rows.
    With either gradient penalty (AMP's at expert samples, ML-Agents' between agent and expert)."""
    torch.manual_seed(0)
    config = small_config(penalty)
    frames = walk_frames().to(device)
    low, high = frames.min(0).values, frames.max(0).values
    span = (high - low).clamp_min(0.1)

    def agent(n):
        return low - 0.25 * span + torch.rand(n, frames.shape[1], device=device) * 1.5 * span

    gail = GAIL(frames.shape[1], config.networks, config.normalizer, config.gail, device)
    for _ in range(30):
        statistics = gail.update(agent(512), frames)
    assert all(math.isfinite(v) for v in statistics.values())
    held_out_expert, held_out_agent = 0.5 * (frames[:-1] + frames[1:]), agent(2000)
    with torch.no_grad():
        expert_logits = gail.discriminator(gail.normalizer(held_out_expert))
        agent_logits = gail.discriminator(gail.normalizer(held_out_agent))
    accuracy = 0.5 * ((expert_logits > 0).float().mean() + (agent_logits < 0).float().mean())
    assert accuracy > 0.9, accuracy
    assert gail.reward(held_out_expert).mean() > 2 * gail.reward(held_out_agent).mean()


def test_gradient_penalty_equals_finite_differences():
    torch.manual_seed(0)
    config = small_config()
    discriminator = Discriminator(7, config.networks).double()
    x = torch.randn(16, 7, dtype=torch.float64)
    _, penalty = logits_and_gradient_penalty(discriminator, x)
    eps, squared = 1e-6, torch.zeros(16, dtype=torch.float64)
    with torch.no_grad():
        for i in range(7):
            step = torch.zeros(7, dtype=torch.float64)
            step[i] = eps
            squared += ((discriminator(x + step) - discriminator(x - step)) / (2 * eps)).square()
    assert penalty.item() == pytest.approx(squared.mean().item(), rel=1e-6)
    penalty.backward()  # the penalty trains the weights (double backward through the input gradient)
    assert discriminator.logits.weight.grad.abs().sum() > 0


def test_interpolated_penalty_at_coinciding_samples_equals_finite_differences():
    """Where agent and expert rows coincide every interpolate is that row: the penalty is then the mean of
    (‖∂sigmoid(D)/∂x‖ − 1)² there, here by central differences."""
    torch.manual_seed(0)
    discriminator = Discriminator(7, small_config().networks).double()
    x = 3 * torch.randn(16, 7, dtype=torch.float64)
    penalty = interpolated_gradient_penalty(discriminator, x, x.clone())
    eps, squared = 1e-6, torch.zeros(16, dtype=torch.float64)
    with torch.no_grad():
        for i in range(7):
            step = torch.zeros(7, dtype=torch.float64)
            step[i] = eps
            squared += ((torch.sigmoid(discriminator(x + step)) - torch.sigmoid(discriminator(x - step))) / (2 * eps)).square()
    assert penalty.item() == pytest.approx((squared.sqrt() - 1).square().mean().item(), rel=1e-5)
    penalty.backward()
    assert discriminator.logits.weight.grad.abs().sum() > 0


def test_unknown_penalty_points_is_a_one_line_error():
    one_line_error(lambda: small_config("gail.penalty_points=agent"), "penalty_points", "expert", "interpolated", "agent")


def test_reward_is_minus_log_one_minus_sigmoid_and_capped():
    config = small_config()
    gail = GAIL(1, config.networks, config.normalizer, config.gail, "cpu")
    x = np.linspace(0.0, 5.0, 41)  # inside the normaliser's clip (fresh stats: mean 0, std 1)
    with torch.no_grad():  # D(x) = 3x for x ≥ 0: one hidden unit passes x through the ReLUs, the rest are zero
        for layer in gail.discriminator.net:
            if isinstance(layer, torch.nn.Linear):
                layer.weight.zero_()
                layer.bias.zero_()
        gail.discriminator.net[0].weight[0, 0] = 1.0
        gail.discriminator.net[2].weight[0, 0] = 1.0
        gail.discriminator.logits.weight[0, 0] = 3.0
    reward = gail.reward(torch.tensor(x[:, None], dtype=torch.float32)).numpy().astype(np.float64)
    p = 1.0 / (1.0 + np.exp(-3.0 * x))
    expected = -np.log(np.maximum(1.0 - p, 1e-4))
    assert np.allclose(reward, expected, rtol=1e-5, atol=1e-5)
    assert reward.max() == pytest.approx(REWARD_MAX, rel=1e-6) == pytest.approx(-math.log(1e-4))
    assert torch.equal(total_reward(torch.tensor([2.0]), torch.tensor([4.0]), 0.5, 0.25), torch.tensor([2.0]))


def test_replay_buffer_is_fifo_and_never_returns_unwritten_rows():
    buffer = ReplayBuffer(10, 1, "cpu")
    buffer.push(torch.arange(1, 4, dtype=torch.float32)[:, None])
    assert set(buffer.sample(200).flatten().tolist()) == {1.0, 2.0, 3.0}
    buffer.push(torch.arange(4, 13, dtype=torch.float32)[:, None])  # 12 written, capacity 10: 1 and 2 leave
    assert buffer.count == 10 and set(buffer.data.flatten().tolist()) == set(range(3, 13))
    buffer.push(torch.arange(13, 40, dtype=torch.float32)[:, None])  # more than the capacity: the newest 10 stay
    assert set(buffer.data.flatten().tolist()) == set(range(30, 40))

"""Learner in torch, on cpu (and cuda when present): normaliser, GAE, PPO on a small task, the
discriminator on real clip frames, gradient penalty, replay buffer, checkpoints and configs, each
against a reference we did not write."""

import json
import math
import os
import random
import warnings

import numpy as np
import pytest
import torch

from conftest import shared_data
from warp_regail.config import load_config, save_config
from warp_regail.errors import InputError
from warp_regail.learn import (GAIL, PPO, ActorCritic, Normalizer, ReplayBuffer, RolloutStorage, gae,
                               load_checkpoint, save_checkpoint, total_reward)
from warp_regail.learn.gail import REWARD_MAX, logits_and_gradient_penalty
from warp_regail.learn.networks import Discriminator

CONFIGS = os.path.join(os.path.dirname(__file__), "..", "configs")
HUMANOID = os.path.join(CONFIGS, "humanoid_walk.yaml")
SMALL = ["networks.policy_hidden=[64, 64]", "networks.critic_hidden=[64, 64]", "networks.discriminator_hidden=[128, 128]",
         "gail.minibatch_size=256", "gail.steps_per_iteration=8", "gail.learning_rate=1e-3",
         "gail.replay_capacity=4096", "gail.replay_samples_per_iteration=256"]


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread():
    """These networks are small: a second thread gains nothing and, spinning on a busy core, costs up to 10×."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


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


def test_discriminator_separates_clip_frames_from_random_rows(device):
    """Expert rows: the 39 frames (44 numbers each) of DeepMimic's walk; agent rows: uniform over a box
    1.5 times the clip's range in every column. Held out: midpoints of consecutive frames, fresh rows."""
    torch.manual_seed(0)
    config = small_config()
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


# --- checkpoints --------------------------------------------------------------------------------

def build(config, policy_size=5, seed=0, device="cpu"):
    torch.manual_seed(seed)
    actor_critic = ActorCritic(policy_size, policy_size, 3, config.networks, config.normalizer).to(device)
    ppo = PPO(actor_critic, config.ppo)
    gail = GAIL(4, config.networks, config.normalizer, config.gail, device)
    return actor_critic, ppo, gail, {**ppo.stateful(), **gail.stateful()}


def iteration(actor_critic, ppo, gail, config, steps=8, envs=16):
    """A runner's iteration on random observations drawn from the global RNGs."""
    device = gail.replay.data.device
    storage = RolloutStorage(steps, envs, {"policy": 5, "critic": 5, "discriminator": 4}, 3, device)
    scale = float(np.random.uniform(0.5, 2.0)) * random.uniform(0.5, 2.0)
    for _ in range(steps):
        obs = torch.randn(envs, 5, device=device) * scale
        act = actor_critic.act({"policy": obs, "critic": obs})
        storage.add(**act, discriminator=torch.randn(envs, 4, device=device), task_rewards=torch.rand(envs, device=device),
                    terminated=torch.rand(envs, device=device) < 0.1, truncated=torch.rand(envs, device=device) < 0.1,
                    next_values=torch.randn(envs, device=device))
    storage.rewards.copy_(total_reward(gail.reward(storage.discriminator), storage.task_rewards,
                                       config.task.w_gail, config.task.w_task))
    return ppo.update(storage), gail.update(storage.discriminator, torch.randn(64, 4, device=device) + 1.0)


def snapshot(objects):
    def copy(value):
        if isinstance(value, torch.Tensor):
            return value.clone()
        if isinstance(value, dict):
            return {k: copy(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return type(value)(copy(v) for v in value)
        return value
    return {name: copy(obj.state_dict()) for name, obj in objects.items()}


def assert_bitwise_equal(a, b):
    if isinstance(a, torch.Tensor):
        assert a.dtype == b.dtype and torch.equal(a, b)
    elif isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            assert_bitwise_equal(a[key], b[key])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_bitwise_equal(x, y)
    else:
        assert a == b


def upcoming_draws(device="cpu"):
    """What the global torch (and CUDA), numpy and python RNGs will draw next, without drawing from them."""
    generator = torch.Generator()
    generator.set_state(torch.get_rng_state())
    numpy_rng = np.random.RandomState()
    numpy_rng.set_state(np.random.get_state())
    python_rng = random.Random()
    python_rng.setstate(random.getstate())
    draws = [torch.rand(4, generator=generator).tolist(), numpy_rng.rand(4).tolist(), [python_rng.random() for _ in range(4)]]
    if device != "cpu":
        cuda = torch.Generator(device=device)
        cuda.set_state(torch.cuda.get_rng_state(device))
        draws.append(torch.rand(4, generator=cuda, device=device).tolist())
    return draws


def test_checkpoint_resume_is_bitwise_identical(tmp_path, device):
    config = small_config("gail.replay_capacity=200")  # the replay fills and wraps within the run
    path = str(tmp_path / "checkpoint.pt")
    np.random.seed(0)
    random.seed(0)
    straight = build(config, device=device)
    for _ in range(2):
        iteration(*straight[:3], config)
    save_checkpoint(path, straight[3], {"iteration": 2, "config": {"seed": 0}})
    saved, draws = snapshot(straight[3]), upcoming_draws(device)
    for _ in range(2):
        iteration(*straight[:3], config)

    resumed = build(config, seed=1, device=device)  # different initial weights and RNG states, all overwritten by the load
    np.random.seed(1)
    random.seed(1)
    extra = load_checkpoint(path, resumed[3])
    assert extra == {"iteration": 2, "config": {"seed": 0}}
    assert_bitwise_equal(snapshot(resumed[3]), saved)
    assert upcoming_draws(device) == draws
    for _ in range(2):
        iteration(*resumed[:3], config)
    assert_bitwise_equal(snapshot(resumed[3]), snapshot(straight[3]))
    assert os.listdir(tmp_path) == ["checkpoint.pt"]  # no temporary file left


def test_learner_does_not_synchronise_with_the_host_on_cuda(device):
    if device == "cpu":
        pytest.skip("host synchronisation is a CUDA matter")
    config = small_config()
    actor_critic, ppo, gail, _ = build(config, device=device)
    iteration(actor_critic, ppo, gail, config)  # lazy initialisation may synchronise once
    torch.cuda.synchronize()
    torch.cuda.set_sync_debug_mode("warn")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            iteration(actor_critic, ppo, gail, config)
    finally:
        torch.cuda.set_sync_debug_mode("default")
    synchronising = [str(w.message) for w in caught if "synchroniz" in str(w.message)]
    assert len(synchronising) == 2, synchronising  # the statistics at the end of ppo.update and gail.update


def test_bad_checkpoints_give_one_line_errors(tmp_path):
    config = small_config()
    objects = build(config)[3]
    good = str(tmp_path / "good.pt")
    save_checkpoint(good, objects, {"iteration": 0})
    data = open(good, "rb").read()

    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(data[: len(data) // 2])
    one_line_error(lambda: load_checkpoint(str(truncated), objects), str(truncated), "corrupt")
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"this is not a checkpoint\n" * 10)
    one_line_error(lambda: load_checkpoint(str(garbage), objects), "corrupt")
    foreign = str(tmp_path / "foreign.pt")
    torch.save({"model": torch.zeros(3)}, foreign)
    one_line_error(lambda: load_checkpoint(foreign, objects), "not a warp-regail checkpoint")
    one_line_error(lambda: load_checkpoint(str(tmp_path / "absent.pt"), objects), "absent.pt")

    other_character = build(config, policy_size=6)[3]  # a different observation size
    before = snapshot(other_character)
    one_line_error(lambda: load_checkpoint(good, other_character), "actor_critic.", "shape", "(64, 6)")
    assert_bitwise_equal(snapshot(other_character), before)  # nothing was half loaded
    other_network = build(small_config("networks.policy_hidden=[64, 64, 64]"))[3]
    one_line_error(lambda: load_checkpoint(good, other_network), "actor_critic.policy.mean.")
    one_line_error(lambda: load_checkpoint(good, {**objects, "extra_thing": objects["replay"]}), "extra_thing")


def test_failed_save_keeps_the_previous_checkpoint(tmp_path):
    config = small_config()
    objects = build(config)[3]
    path = str(tmp_path / "checkpoint.pt")
    save_checkpoint(path, objects, {"iteration": 1})
    with pytest.raises(Exception):
        save_checkpoint(path, objects, {"iteration": 2, "unsaveable": lambda: None})
    assert load_checkpoint(path, objects)["iteration"] == 1
    assert os.listdir(tmp_path) == ["checkpoint.pt"]
    (tmp_path / ".checkpoint-killed.tmp").write_bytes(b"half a checkpoint")  # what a SIGKILL during a save leaves
    save_checkpoint(path, objects, {"iteration": 3})
    assert os.listdir(tmp_path) == ["checkpoint.pt"] and load_checkpoint(path, objects)["iteration"] == 3


# --- configs ------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["humanoid_walk.yaml", "quadruped_walk.yaml"])
def test_config_files_load_and_every_value_names_a_source(name):
    path = os.path.join(CONFIGS, name)
    config = load_config(path)
    assert config.character == name.split("_")[0]
    assert config.networks.policy_hidden == (512, 512, 512) and config.task.fall_fraction == 0.7
    assert config.env.control_hz == 30
    for number, line in enumerate(open(path), 1):
        stripped = line.strip()
        if stripped and not stripped.startswith("#") and not stripped.endswith(":"):
            assert "#" in line, f"{name}:{number} has no source comment: {stripped}"


def test_config_overrides_are_type_checked(tmp_path):
    config = load_config(HUMANOID, ["ppo.learning_rate=1e-4", "env.num_envs=64", "task.goals.speed=[0.5, 1.5]",
                                    "ppo.value_clip=true", "character=quadruped", "train.max_samples=2.0e6"])
    assert config.ppo.learning_rate == 1e-4 and isinstance(config.ppo.learning_rate, float)
    assert config.env.num_envs == 64 and config.task.goals.speed == (0.5, 1.5) and config.ppo.value_clip is True
    assert config.character == "quadruped" and config.train.max_samples == 2_000_000
    one_line_error(lambda: load_config(HUMANOID, ["ppo.learnin_rate=1e-4"]), "'ppo.learnin_rate'")
    one_line_error(lambda: load_config(HUMANOID, ["nothing.here=1"]), "'nothing'")
    one_line_error(lambda: load_config(HUMANOID, ["ppo.epochs=2.5"]), "ppo.epochs", "integer")
    one_line_error(lambda: load_config(HUMANOID, ["ppo.value_clip=maybe"]), "ppo.value_clip")
    one_line_error(lambda: load_config(HUMANOID, ["ppo=3"]), "section")
    one_line_error(lambda: load_config(HUMANOID, ["ppo.learning_rate"]), "key=value")
    one_line_error(lambda: load_config(HUMANOID, ["networks.activation=sigmoidish"]), "activation")
    one_line_error(lambda: load_config(HUMANOID, ["task.goals.speed=[2.0, 1.0]"]), "speed")


def test_config_file_errors_name_the_file_and_key(tmp_path):
    text = open(HUMANOID).read()
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text(text.replace("  lam: 0.95", "  lam: 0.95\n  lamda: 0.9"))
    one_line_error(lambda: load_config(str(unknown)), str(unknown), "'ppo.lamda'")
    missing = tmp_path / "missing.yaml"
    missing.write_text(text.replace("  clip: 0.2 ", "  # clip removed "))
    one_line_error(lambda: load_config(str(missing)), "'ppo.clip'", "missing")
    broken = tmp_path / "broken.yaml"
    broken.write_text(text.replace("ppo:\n", "ppo: [\n"))
    one_line_error(lambda: load_config(str(broken)), str(broken), "YAML")


def test_saved_config_loads_back_equal(tmp_path):
    config = load_config(HUMANOID, ["gail.grad_penalty=0.2", "task.observation.goals=[velocity, facing]"])
    path = str(tmp_path / "config.yaml")
    save_config(config, path)
    assert load_config(path) == config

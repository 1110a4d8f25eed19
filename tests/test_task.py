"""The walk task's env: rewards that never make falling attractive, first goals that agree with the
reference-state initialisation, and the goal curriculum."""

import math
import os

import numpy as np
import torch

from conftest import random_state
from warp_regail.config import load_config
from warp_regail.learn.gail import total_reward
from warp_regail.runner import make_env

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GAZE = os.path.join(ROOT, "configs", "humanoid_gaze.yaml")
ALL_GOALS = "task.observation.goals=[velocity,facing,gaze,hand]"


def env_of(overrides, num_envs=8, seed=3):
    config = load_config(GAZE, ["device=cpu", ALL_GOALS, *overrides])
    return config, make_env(config, num_envs=num_envs, seed=seed)


def test_per_step_reward_is_never_negative_over_random_states():
    """Random joint states and velocities, random actions and every goal kind: each task term lies
    in [0, 1] and the total with r_D >= 0 is >= 0, so living one more step never costs return."""
    config, env = env_of([])
    rng = np.random.default_rng(0)
    q, qd = random_state(env.character, rng, env.settings.num_envs)
    q[:, 2] += 0.3  # random poses, some of them falling through their first steps
    env.reset()
    env.q.copy_(torch.tensor(q, dtype=torch.float32))
    env.qd.copy_(torch.tensor(qd, dtype=torch.float32))
    env.sim.reset_envs(np.ones(env.settings.num_envs))
    generator = torch.Generator().manual_seed(0)
    rewards, falls = [], 0
    for _ in range(40):
        actions = torch.rand(env.settings.num_envs, env.num_actions, generator=generator) * 2 - 1
        _, reward, terminated, _, info = env.step(actions)
        terms = info["reward_terms"]
        assert torch.all((terms >= 0) & (terms <= 1)), terms
        rewards.append(reward)
        falls += int(terminated.sum())
    rewards = torch.stack(rewards)
    assert falls > 0  # the states did include falls, the case that used to pay
    assert torch.all(rewards >= 0)
    assert torch.all(total_reward(torch.zeros_like(rewards), rewards, config.task.w_gail, config.task.w_task) >= 0)


def test_first_goals_agree_with_the_reference_frame_they_start_from():
    """Δg = 0 at t = 0 for every goal, also for envs reset mid-run; envs not reset keep their goals."""
    _, env = env_of([])
    env.reset()
    deviation = env.features.torch("deviation")
    assert deviation.abs().max() < 1e-5
    speed = env.features.torch("goal_local")[:, 0:2].norm(dim=1)
    assert torch.all(speed > 0.9)  # the clip's walking speed, not a random draw
    for _ in range(5):
        env.step(env.rest_action().expand(env.settings.num_envs, -1))
    before = env.features.torch("goal_local").clone()
    done = torch.tensor([True, False] * (env.settings.num_envs // 2))
    env._reset(done)
    env.observe()
    assert deviation[done].abs().max() < 1e-5
    kept = env.features.goals.velocity.numpy()[~done.numpy()]
    assert deviation[~done].abs().max() > 1e-3  # the others did drift from their goals ...
    assert np.array_equal(env.features.torch("goal_local")[~done].numpy(), before[~done].numpy())  # ... and keep them
    assert np.all(np.isfinite(kept))


def test_curriculum_widens_speed_and_turn_from_the_clip_to_the_full_range():
    _, env = env_of(["task.goals.speed=[0.6,1.6]", "task.goals.turn_deg=30", "task.goals.curriculum_samples=1000",
                     "task.goals.final_speed=[0.0,2.0]", "task.goals.final_turn_deg=180"], num_envs=512)
    env.reset()
    schedule, transforms = env.schedule, env.sim.state.link_transform

    def draw():
        schedule.update(env.dt, transforms, force=True)
        velocity = env.features.goals.velocity.numpy()
        root = transforms.numpy()[:, 0]
        x, y, z, w = root[:, 3], root[:, 4], root[:, 5], root[:, 6]
        heading = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        turn = np.degrees(np.angle(np.exp(1j * (np.arctan2(velocity[:, 1], velocity[:, 0]) - heading))))
        return np.linalg.norm(velocity[:, :2], axis=1), np.abs(turn)

    speed, turn = draw()
    assert speed.min() >= 0.6 - 1e-5 and speed.max() <= 1.6 + 1e-5 and turn.max() <= 30.5
    schedule.samples = 500  # half way: speed in [0.3, 1.8], turns up to 105°
    speed, turn = draw()
    assert speed.min() >= 0.3 - 1e-5 and speed.max() <= 1.8 + 1e-5 and 90 < turn.max() <= 105.5 and speed.min() < 0.5
    schedule.samples = 10 ** 6
    speed, turn = draw()
    assert speed.min() < 0.1 and speed.max() > 1.9 and turn.max() > 170


def test_env_pgs_picks_the_simulators_solver_kernel(device):
    """env.pgs reaches the training env's simulator; "auto" is the device's default (block on CUDA)."""
    for setting, expected in (("thread", "thread"), ("block", "block"), ("auto", "block" if device != "cpu" else "thread")):
        config = load_config(GAZE, [f"device={device}", f"env.pgs={setting}"])
        assert make_env(config, num_envs=1).sim.pgs == expected


def test_env_minor_reaches_the_training_envs_simulator(device):
    for setting in (False, True):
        config = load_config(GAZE, [f"device={device}", f"env.env_minor={str(setting).lower()}"])
        sim = make_env(config, num_envs=2).sim
        assert sim.env_minor == setting and (sim.state.q.strides[0] == 4) == setting

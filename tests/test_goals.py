"""Sampled goals follow the configured ranges: statistical tests with a fixed seed."""

import numpy as np
import pytest

from warp_regail.task.features import Goals
from warp_regail.task.goals import GoalRanges, GoalSchedule

N = 20000
KS_CRITICAL = 1.63 / np.sqrt(N)  # Kolmogorov-Smirnov, 1% level


def ks_uniform(samples, low, high):
    x = np.sort((samples - low) / (high - low))
    n = len(x)
    return max(np.max(np.arange(1, n + 1) / n - x), np.max(x - np.arange(n) / n))


def draw(device, ranges, seed=1):
    goals = Goals.zeros(N, device)
    schedule = GoalSchedule(goals, ranges, seed)
    schedule.update(1.0 / 30.0, force=True)
    return goals, schedule


def test_goal_samples_follow_configured_ranges(device):
    ranges = GoalRanges(speed=(0.0, 2.0), facing_offsets_deg=(0.0, 90.0, -90.0, 180.0), gaze_cone_deg=40.0)
    goals, schedule = draw(device, ranges)
    velocity, facing, gaze, hand = (a.numpy().astype(np.float64) for a in (goals.velocity, goals.facing, goals.gaze, goals.hand))
    speed = np.linalg.norm(velocity[:, :2], axis=1)
    direction = np.arctan2(velocity[:, 1], velocity[:, 0])
    assert np.all(velocity[:, 2] == 0)
    assert ks_uniform(speed, 0.0, 2.0) < KS_CRITICAL
    assert ks_uniform(direction, -np.pi, np.pi) < KS_CRITICAL
    offset = np.degrees(np.angle(np.exp(1j * (np.arctan2(facing[:, 1], facing[:, 0]) - direction))))
    nearest = np.array([0.0, 90.0, -90.0, 180.0])[np.argmin(np.abs(np.angle(np.exp(1j * np.radians(offset[:, None] - [0, 90, -90, 180])))), 1)]
    assert np.abs(np.angle(np.exp(1j * np.radians(offset - nearest)))).max() < 1e-3
    counts = np.array([np.sum(nearest == o) for o in (0.0, 90.0, -90.0, 180.0)])
    assert np.abs(counts - N / 4).max() < 4 * np.sqrt(N / 4)  # four sigma
    cos_angle = np.sum(gaze * facing, axis=1)
    assert np.allclose(np.linalg.norm(gaze, axis=1), 1.0, atol=1e-5)
    assert ks_uniform(cos_angle, np.cos(np.radians(40.0)), 1.0) < KS_CRITICAL
    for axis in range(3):
        assert ks_uniform(hand[:, axis], ranges.reach_low[axis], ranges.reach_high[axis]) < KS_CRITICAL
    assert ks_uniform(schedule.timer.numpy(), *ranges.resample_seconds) < KS_CRITICAL


def test_goals_are_redrawn_only_when_the_timer_runs_out(device):
    goals, schedule = draw(device, GoalRanges(resample_seconds=(0.5, 1.5)))
    before, timer = goals.velocity.numpy().copy(), schedule.timer.numpy().copy()
    schedule.update(0.75)
    after = goals.velocity.numpy()
    redrawn = np.any(before != after, axis=1)
    assert np.array_equal(redrawn, timer <= 0.75)
    again, _ = draw(device, GoalRanges(resample_seconds=(0.5, 1.5)))
    assert np.array_equal(again.velocity.numpy(), before)  # same seed, same goals


def test_bad_goal_ranges_are_rejected():
    with pytest.raises(ValueError, match="speed"):
        GoalRanges(speed=(2.0, 1.0))
    with pytest.raises(ValueError, match="reach_low"):
        GoalRanges(reach_low=(1.0, 0.0, 0.0), reach_high=(0.0, 0.0, 0.0))

"""The shipped policies walk: each, loaded from pretrained/ on the CPU, is run for 10 s with a few
envs at a fixed goal straight ahead and must follow it without a fall (the Must show of issue 14)."""

import os

import pytest
import torch

from test_cli import ROOT

# (directory, goal speed m/s, least speed along the goal / goal speed)
PRETRAINED = [("humanoid_walk", 1.2, 0.8), ("quadruped_walk", 0.9, 0.7)]


@pytest.mark.parametrize("name, speed, least_ratio", PRETRAINED)
def test_a_pretrained_policy_walks_at_its_goal_without_falling(name, speed, least_ratio):
    from warp_regail.tools.play import evaluate

    path = os.path.join(ROOT, "pretrained", name)
    if not os.path.isdir(path):
        pytest.skip(f"pretrained/{name} is not shipped yet (train, then: python train.py ship --run-dir runs/... --out pretrained/{name})")
    torch.set_num_threads(1)
    goal = evaluate(path, num_envs=4, seconds=10.0, speed=speed, direction_deg=0.0)["goal"]
    assert goal["fall_fraction"] == 0.0, goal
    assert goal["speed_ratio"] >= least_ratio, goal

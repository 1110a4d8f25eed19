"""train.py ship: a run's policy as a small directory that play and eval load like the run itself."""

import json
import os
import re

import torch

from test_cli import train
from test_training import CONFIG, SMALL
from warp_regail.config import load_config
from warp_regail.runner import Runner
from warp_regail.tools.play import load_run, play


def ship(run_dir, out):
    result = train("ship", "--run-dir", str(run_dir), "--out", str(out), "--json")
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_a_shipped_policy_acts_plays_and_evaluates_as_its_run(tmp_path):
    torch.set_num_threads(1)
    run_dir, shipped = tmp_path / "run", tmp_path / "pretrained" / "tiny"
    runner = Runner(load_config(CONFIG, SMALL), str(run_dir))
    runner.train(64)
    report = ship(run_dir, shipped)
    assert sorted(os.listdir(shipped)) == ["README.md", "config.yaml", "policy.pt"]
    payload = torch.load(shipped / "policy.pt", weights_only=True)
    assert set(payload["state"]) == {"actor_critic"} and not payload["parts"]  # no optimiser, discriminator or replay
    readme = (shipped / "README.md").read_text()
    assert report["samples"] == 64 and "run `run`" in readme and "64 samples" in readme and f"`{runner.commit}`" in readme
    (_, env, ours), (_, _, theirs) = load_run(str(run_dir), 4), load_run(str(shipped), 4)
    observations = env.observations()
    assert torch.equal(ours.mean_action(observations), theirs.mean_action(observations))
    assert not torch.equal(ours.mean_action(observations), ours.mean_action({"policy": observations["policy"] + 1.0}))
    metrics = []
    for d in (run_dir, shipped):
        result = train("eval", "--run-dir", str(d), "--envs", "2", "--seconds", "1", "--speed", "1", "--direction-deg", "30", "--json")
        assert result.returncode == 0, result.stderr
        assert f"train.py eval: loading the policy of {d}" in result.stderr  # not silent while it builds
        assert re.search(r"eval: 100%.*\| 30/30 \[", result.stderr)  # a bar over the episode's 30 control steps
        metrics.append(json.loads(result.stdout.strip().splitlines()[-1])["goal"])
    assert metrics[0] == metrics[1] and 0 <= metrics[0]["fall_fraction"] <= 1
    script = os.path.join(os.path.dirname(CONFIG), "goals_demo.json")
    for d in (run_dir, shipped):
        play(str(d), script, 1.0, str(tmp_path / f"{d.name}.usda"))
    assert (tmp_path / "run.usda").read_text() == (tmp_path / "tiny.usda").read_text()


def test_a_policy_at_the_default_network_sizes_ships_under_10_mb(tmp_path):
    run_dir, shipped = tmp_path / "run", tmp_path / "walk"
    config = load_config(os.path.join(os.path.dirname(CONFIG), "humanoid_walk.yaml"), ["env.num_envs=2", "device=cpu"])
    runner = Runner(config, str(run_dir))
    runner.train(0)  # the untrained networks: a checkpoint of the recipe's sizes
    report = ship(run_dir, shipped)
    weights = 4 * sum(p.numel() for p in runner.actor_critic.parameters())  # float32 policy and critic, 512 × 3 and 1024 × 512
    assert weights < report["bytes"] == sum(os.path.getsize(shipped / f) for f in os.listdir(shipped)) < 10e6


def test_a_run_started_from_a_shipped_policy_acts_as_it_then_trains_on_its_own(tmp_path):
    torch.set_num_threads(1)
    run_dir, shipped, tuned = tmp_path / "run", tmp_path / "shipped", tmp_path / "tuned"
    source = Runner(load_config(CONFIG, SMALL), str(run_dir))
    source.train(64)
    ship(run_dir, shipped)
    config = load_config(str(shipped / "config.yaml"), [f"train.init={shipped}"])
    runner = Runner(config, str(tuned))
    observations = runner.env.observations()
    assert not torch.equal(runner.actor_critic.mean_action(observations), source.actor_critic.mean_action(observations))
    runner.start_from(config.train.init)
    assert torch.equal(runner.actor_critic.mean_action(observations), source.actor_critic.mean_action(observations))
    assert torch.equal(runner.actor_critic.value(observations["critic"]), source.actor_critic.value(observations["critic"]))

    result = train("train", "--init", str(shipped), "--run-dir", str(tuned), "--max-samples", "32", "--no-usd", "--json")
    assert result.returncode == 0, result.stderr
    assert f"start as {shipped}'s" in result.stderr
    assert load_config(str(tuned / "config.yaml")).train.init == str(shipped)
    extra = torch.load(tuned / "checkpoint.pt", weights_only=True)["extra"]
    assert extra["samples"] == 32  # its own count, not the source's 64 on top
    for args, message in [(("--init", str(shipped), "networks.policy_hidden=[32,32]"), "has shape"),
                          (("--init", str(tmp_path / "nothing")), "neither a training run nor a shipped policy"),
                          (("--init", str(shipped), "--resume", str(run_dir)), "--init cannot be changed")]:
        result = train("train", *args, "--run-dir", str(tmp_path / "other"), "--max-samples", "32", "--no-usd")
        assert result.returncode == 1 and message in result.stderr, (args, result.stderr)
        assert "Traceback" not in result.stderr

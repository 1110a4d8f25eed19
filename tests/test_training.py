"""The env, the runner and train.py: resume bit for bit, crash recovery, one-line errors, and PPO
learning a small task on our simulator."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from test_cli import ROOT, train
from warp_regail.config import load_config
from warp_regail.runner import CHECKPOINT, Runner, train_run

SMALL = ["env.num_envs=4", "train.rollout_steps=8", "train.checkpoint_every=1", "ppo.num_minibatches=2", "ppo.epochs=2",
         "networks.policy_hidden=[64,64]", "networks.critic_hidden=[64,64]", "networks.discriminator_hidden=[64,64]",
         "gail.minibatch_size=32", "gail.steps_per_iteration=2", "gail.replay_capacity=256", "gail.replay_samples_per_iteration=16"]
CONFIG = os.path.join(ROOT, "configs", "humanoid_walk_cpu.yaml")


def parameters(runner):
    return torch.cat([p.detach().flatten() for module in (runner.actor_critic, runner.gail.discriminator) for p in module.parameters()])


def test_resume_equals_a_straight_run_bitwise(tmp_path):
    torch.set_num_threads(1)
    config = load_config(CONFIG, SMALL)
    straight = Runner(config, str(tmp_path / "straight"))
    for _ in range(3):
        straight.iterate()
    first = Runner(config, str(tmp_path / "resumed"))
    os.makedirs(first.run_dir)
    for _ in range(2):
        first.iterate()
    first.save()
    resumed = Runner(config, str(tmp_path / "resumed"))
    resumed.load(os.path.join(first.run_dir, CHECKPOINT))
    resumed.iterate()
    assert resumed.iteration == straight.iteration == 3
    assert torch.equal(parameters(resumed), parameters(straight))
    assert torch.equal(resumed.env.q, straight.env.q)


def test_a_stage_equals_a_resume_with_its_overrides_bitwise_and_is_applied_once(tmp_path):
    """A run whose config changes σ, the goals and the discriminator's penalty at 64 samples (iteration 2) ends
    as the run stopped there and resumed with those overrides; its config.yaml marks the stage done, so a
    later resume keeps an override of its own instead of the stage's."""
    torch.set_num_threads(1)
    changes = ["networks.action_std=0.1", "task.goals.turn_deg=180", "gail.penalty_points=interpolated"]
    stage = "stages=[{samples: 64, overrides: [" + ", ".join(changes) + "]}]"
    staged = train_run(Runner(load_config(CONFIG, SMALL + ["train.max_samples=96", stage]), str(tmp_path / "staged")))
    first = Runner(load_config(CONFIG, SMALL + ["train.max_samples=64"]), str(tmp_path / "manual"))
    first.train(64)
    manual = Runner(load_config(os.path.join(first.run_dir, "config.yaml"), changes), first.run_dir)
    manual.load(os.path.join(first.run_dir, CHECKPOINT))
    manual.train(96)
    assert staged.samples == manual.samples == 96
    assert torch.equal(parameters(staged), parameters(manual))
    assert torch.equal(staged.env.q, manual.env.q)
    saved = load_config(os.path.join(staged.run_dir, "config.yaml"), ["networks.action_std=0.05", "train.max_samples=128"])
    assert saved.stages[0].done and saved.task.goals.turn_deg == 180.0
    resumed = Runner(saved, staged.run_dir)
    resumed.load(os.path.join(staged.run_dir, CHECKPOINT))
    resumed = train_run(resumed)
    assert resumed.samples == 128 and resumed.config.networks.action_std == 0.05


def test_killed_run_resumes_from_its_last_checkpoint_to_its_own_budget(tmp_path):
    """SIGKILL after the run logged iterations past its checkpoint (every 3rd): the resumed run, given no
    --max-samples, stops at the original budget, and metrics.jsonl and TensorBoard hold each iteration once."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run_dir, per_iteration, iterations = tmp_path / "run", 4 * 8, 12
    command = [sys.executable, os.path.join(ROOT, "train.py"), "train", "--run-dir", str(run_dir), "--no-usd",
               "--max-samples", str(iterations * per_iteration), *SMALL, "train.checkpoint_every=3"]
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    metrics, deadline = run_dir / "metrics.jsonl", time.time() + 240
    while time.time() < deadline and process.poll() is None:  # kill once iteration 4 or 5 is logged, past checkpoint 3
        if metrics.exists() and sum(1 for _ in open(metrics)) in (4, 5):
            break
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)  # no chance to save: the last atomic checkpoint must do
    process.wait()
    assert (run_dir / CHECKPOINT).exists()  # a kill during a save leaves its temporary file, never a torn checkpoint
    saved = torch.load(run_dir / CHECKPOINT, weights_only=False)["extra"]["iteration"]
    logged = [json.loads(line)["iteration"] for line in open(metrics)]
    assert saved == 3 and max(logged) > saved  # the kill left logged iterations the checkpoint does not hold
    result = train("train", "--resume", str(run_dir), "--no-usd", "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["samples"] == iterations * per_iteration and report["iterations"] == iterations  # the original budget
    assert [json.loads(line)["iteration"] for line in open(metrics)] == list(range(1, iterations + 1))
    events = EventAccumulator(str(run_dir))
    events.Reload()  # reads both sessions' event files; the second one's purge_step drops the first's stretch past the checkpoint
    assert [event.step for event in events.Scalars("r_v")] == [per_iteration * i for i in range(1, iterations + 1)]
    assert not [p for p in os.listdir(run_dir) if p.endswith(".tmp")]  # the next save removed any stale one


def test_bad_runs_and_names_give_one_line_errors(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "config.yaml").write_text(open(CONFIG).read().replace("base: humanoid_walk.yaml", f"base: {os.path.join(ROOT, 'configs', 'humanoid_walk.yaml')}"))
    (run_dir / CHECKPOINT).write_bytes(b"not a checkpoint")
    cases = [
        (("train", "--resume", str(run_dir), "--no-usd", *SMALL), CHECKPOINT),
        (("train", "--character", "robot"), "no config for character 'robot'"),
        (("train", "--task", "dance"), "task 'dance'"),
        (("train", "ppo.learning_rte=1e-4"), "unknown key 'ppo.learning_rte'"),
        (("train", "--resume", str(tmp_path / "nothing")), "not a training run directory"),
    ]
    for args, message in cases:
        result = train(*args)
        assert result.returncode == 1 and message in result.stderr, (args, result.stderr)
        assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()[-1]) > 0
    result = train("train", "--frobnicate")
    assert result.returncode == 2


def test_main_command_logs_a_moving_learning_curve(tmp_path):
    run_dir = tmp_path / "run"
    result = train("train", "--run-dir", str(run_dir), "--max-samples", "128", "--json", *SMALL[:-4])
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    rows = [json.loads(line) for line in open(run_dir / "metrics.jsonl")]
    assert len(rows) == 4 and report["usd"].endswith("rollout.usd") and os.path.exists(report["usd"])
    assert any(name.startswith("events.out.tfevents") for name in os.listdir(run_dir))
    assert "train.py train: building 4 envs of humanoid" in result.stderr  # start-up says what it is doing
    assert re.search(r"training: 100%.*\| 128/128 \[\d\d:\d\d<00:00, +[\d.]+ samples/s, r_D .*, disc acc", result.stderr)
    assert re.search(r"play: 100%.*\| 300/300 \[", result.stderr) and "recording a 10 s rollout" in result.stderr
    for key in ("disc_reward", "r_v"):
        values = [row[key] for row in rows]
        assert all(np.isfinite(values)) and max(values) - min(values) > 1e-4


def test_ppo_learns_to_hold_a_joint_on_our_simulator():
    """A floating third-party humanoid (no gravity): reward for bringing the right knee (a position actuator of the file) to 1 rad."""
    from conftest import DATA
    from warp_regail import load_character
    from warp_regail.learn import ActorCritic, PPO, RolloutStorage
    from warp_regail.sim.simulator import Simulator

    torch.manual_seed(0)
    character = load_character(os.path.join(DATA, "thirdparty_humanoid.xml"))
    n, steps, knee = 16, 16, 7 + character.joints[character.joint_index("right_knee")].dof_start
    config = load_config(CONFIG, ["networks.policy_hidden=[64,64]", "networks.critic_hidden=[64,64]", "networks.action_std=0.3",
                                  "ppo.learning_rate=3e-3", "ppo.critic_learning_rate=3e-3", "ppo.num_minibatches=4"])
    sim = Simulator(character, n, "cpu", gravity=False)
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    stiffness = np.tile(0.3 * character.dof_array("stiffness_max"), (n, 1))
    damping = np.tile(0.3 * character.dof_array("damping_max"), (n, 1))
    actor_critic = ActorCritic(2, 2, character.num_dofs, config.networks, config.normalizer)
    ppo = PPO(actor_critic, config.ppo)
    storage = RolloutStorage(steps, n, {"policy": 2, "critic": 2, "discriminator": 1}, character.num_dofs, "cpu")

    def observe():
        angle = sim.q[:, knee:knee + 1]
        return {"policy": torch.cat([angle, sim.qd[:, knee - 1:knee]], 1), "critic": torch.cat([angle, sim.qd[:, knee - 1:knee]], 1)}

    def error():
        return (sim.q[:, knee] - 1.0).abs()

    start = []
    for iteration in range(25):
        rest = np.tile(character.rest_q(), (n, 1))
        sim.set_state(rest, np.zeros((n, character.nv)))
        observations = observe()
        for t in range(steps):
            act = actor_critic.act(observations)
            actions = act["actions"].clamp(-1, 1).numpy()
            sim.set_targets(lower + 0.5 * (actions + 1) * (upper - lower), stiffness, damping)
            sim.step()
            reward = -error()
            observations = observe()
            done = torch.full((n,), t == steps - 1)
            storage.add(**act, discriminator=torch.zeros(n, 1), task_rewards=reward, terminated=torch.zeros(n, dtype=torch.bool),
                        truncated=done, next_values=actor_critic.value(observations["critic"]))
        storage.rewards.copy_(storage.task_rewards)
        if iteration == 0:
            start.append(error().mean().item())
        ppo.update(storage)
        storage.clear()
    final = error().mean().item()
    print(f"knee error: {start[0]:.3f} rad at first, {final:.3f} rad after 25 iterations")
    assert final < 0.15 and final < 0.3 * start[0]


def test_every_preset_loads_and_names_its_task():
    """One command per task and ablation: train --task NAME finds configs/humanoid_NAME.yaml."""
    from warp_regail.tools.arguments import config_path

    names = [f[len("humanoid_"):-len(".yaml")] for f in os.listdir(os.path.join(ROOT, "configs"))
             if f.startswith("humanoid_") and f.endswith(".yaml") and not f.endswith("_cpu.yaml")]
    assert {"walk", "walk_facing", "gaze", "reach", "terrain", "ablation_fixed_gains", "ablation_absolute_velocity",
            "ablation_root_frame", "ablation_no_disc_goal", "ablation_no_task_reward"} <= set(names)
    for name in names:
        config = load_config(config_path("humanoid", name, "cuda"))
        assert config.task.name == name and config.character == "humanoid"
    assert load_config(config_path("humanoid", "walk", "cpu")).env.num_envs < load_config(config_path("humanoid", "walk", "cuda")).env.num_envs


def test_play_throws_scripted_cubes_into_the_usd(tmp_path):
    from pxr import Usd, UsdGeom

    run_dir = tmp_path / "run"
    result = train("train", "--run-dir", str(run_dir), "--max-samples", "32", "--no-usd", "--json", *SMALL)
    assert result.returncode == 0, result.stderr
    script = tmp_path / "throw.json"
    script.write_text(json.dumps([{"t": 0, "speed": 0.0, "pull": {"link": "right_hand", "force": [-100, 0, 0]}},
                                  {"t": 0.3, "pull": None}, {"t": 0.5, "throw": {"link": "torso", "mass": 5, "speed": 5, "size": 0.25}}]))
    out = tmp_path / "throw.usda"
    result = train("play", "--run-dir", str(run_dir), "--goals", str(script), "--seconds", "1.0", "--out", str(out), "--json")
    assert result.returncode == 0, result.stderr
    stage = Usd.Stage.Open(str(out))
    cube = next(p for p in stage.Traverse() if p.GetName().endswith("_projectile0"))
    geom = next(p for p in Usd.PrimRange(cube) if p.IsA(UsdGeom.Cube))
    assert abs(UsdGeom.Cube(geom).GetSizeAttr().Get() - 0.25) <= 1e-6
    imageable, xform = UsdGeom.Imageable(cube), UsdGeom.Xformable(cube)
    assert imageable.ComputeVisibility(5) == UsdGeom.Tokens.invisible  # parked before its throw at 0.5 s (frame 15)
    assert imageable.ComputeVisibility(20) == UsdGeom.Tokens.inherited
    positions = [np.array(xform.ComputeLocalToWorldTransform(frame).ExtractTranslation()) for frame in (16, 20)]
    assert 4 * 5.0 / 30 * 0.7 <= np.linalg.norm(positions[1] - positions[0]) <= 4 * 5.0 / 30 * 1.5  # in flight at ~5 m/s
    for goal, message in (({"throw": {"mass": -1}}, "mass must be a positive number"), ({"pull": {"link": "tail", "force": [1, 0, 0]}},
                                                                                       "'tail' is not a link"), ({"pull": {"force": 3}}, "'pull' is null")):
        script.write_text(json.dumps([{"t": 0, **goal}]))
        result = train("play", "--run-dir", str(run_dir), "--goals", str(script), "--out", str(tmp_path / "bad.usda"))
        assert result.returncode == 1 and message in result.stderr and not (tmp_path / "bad.usda").exists(), result.stderr


def test_completed_episode_length_and_fall_rate_equal_a_hand_count(tmp_path):
    """A scripted env: env i's episodes last i + 2 steps, odd envs fall and even ones time out. The
    logged episode length is the mean over the episodes that ended, not the age of running ones."""
    config = load_config(CONFIG, SMALL)
    runner = Runner(config, str(tmp_path / "run"))
    env, real_step = runner.env, runner.env.step
    lengths = torch.arange(env.settings.num_envs) + 2
    age = torch.zeros(env.settings.num_envs, dtype=torch.long)

    def scripted_step(actions):
        observations, rewards, _, _, info = real_step(actions)
        age.add_(1)
        done = age == lengths
        info["episode_seconds"] = age * env.dt
        odd = torch.arange(env.settings.num_envs) % 2 == 1
        age.masked_fill_(done, 0)
        return observations, rewards, done & odd, done & ~odd, info

    env.step = scripted_step
    statistics = runner.iterate()
    steps = config.train.rollout_steps
    episodes = [(length, i % 2) for i, length in enumerate(lengths.tolist()) for _ in range(steps // length)]
    assert statistics["episodes_completed"] == len(episodes)
    assert statistics["episode_seconds"] == pytest.approx(sum(l for l, _ in episodes) * env.dt / len(episodes), rel=1e-6)
    assert statistics["fall_rate"] == pytest.approx(sum(f for _, f in episodes) / len(episodes))

"""What a run saves and loads, on cpu (and cuda when present): checkpoints (a bitwise resume, no host
synchronisation, one-line errors, atomic saves) and config files (sources, type-checked overrides,
errors naming the file and key, a round trip)."""

import math
import os
import random
import warnings

import numpy as np
import pytest
import torch

from test_learn import CONFIGS, HUMANOID, one_line_error, small_config
from warp_regail.config import load_config, save_config
from warp_regail.learn import GAIL, PPO, ActorCritic, RolloutStorage, load_checkpoint, save_checkpoint, total_reward

pytestmark = pytest.mark.usefixtures("one_torch_thread")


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


@pytest.mark.parametrize("std_type", ["fixed", "learned"])
def test_resume_takes_a_fixed_std_from_the_config_and_a_learned_one_from_the_checkpoint(tmp_path, std_type):
    """`train --resume DIR networks.action_std=0.1` lowers a fixed σ (the config holds it); a learned σ is
    trained state and comes back as saved. The mean network comes back either way."""
    path = str(tmp_path / "checkpoint.pt")
    config = small_config(f"networks.std_type={std_type}", "networks.action_std=0.3")
    saved = build(config)
    with torch.no_grad():
        saved[0].policy.log_std.add_(0.25)  # as if a learned σ had moved in training
    save_checkpoint(path, saved[3], {})
    resumed = build(small_config(f"networks.std_type={std_type}", "networks.action_std=0.1"), seed=1)
    load_checkpoint(path, resumed[3])
    expected = math.log(0.1) if std_type == "fixed" else math.log(0.3) + 0.25
    assert torch.allclose(resumed[0].policy.log_std, torch.full_like(resumed[0].policy.log_std, expected))
    assert_bitwise_equal(resumed[0].policy.mean.state_dict(), saved[0].policy.mean.state_dict())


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


def test_stage_overrides_are_checked_when_the_config_loads():
    """A stage that would fail part-way through a run fails at the start, naming the stage and the key."""
    def stage(*overrides, samples=100):
        return "stages=[{samples: %d, overrides: [%s]}]" % (samples, ", ".join(f'"{o}"' for o in overrides))

    config = load_config(HUMANOID, [stage("networks.action_std=0.1")])
    assert config.stages[0].overrides == ("networks.action_std=0.1",) and not config.stages[0].done
    assert config.networks.action_std == 0.3  # not before the run gets there
    one_line_error(lambda: load_config(HUMANOID, [stage("ppo.lamda=0.9")]), "stages[0]", "'ppo.lamda'")
    one_line_error(lambda: load_config(HUMANOID, [stage("ppo.epochs=2.5")]), "stages[0]", "integer")
    for fixed in ("env.num_envs=64", "networks.policy_hidden=[64]", "task.observation.velocity=absolute", "character=quadruped"):
        one_line_error(lambda: load_config(HUMANOID, [stage(fixed)]), "stages[0]", fixed.partition("=")[0], "cannot change")
    both = "stages=[{samples: 200, overrides: []}, {samples: 100, overrides: []}]"
    one_line_error(lambda: load_config(HUMANOID, [both]), "order of samples")
    one_line_error(lambda: load_config(HUMANOID, ["stages=[{samples: 100}]"]), "stages[0].overrides", "missing")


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

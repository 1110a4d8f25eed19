import contextlib
import os

import numpy as np
import pytest
import warp as wp

wp.config.log_level = wp.LOG_WARNING
wp.init()

HERE = os.path.dirname(__file__)
DATA = os.path.join(HERE, "data")
DEEPMIMIC = os.path.join(DATA, "deepmimic")


def shared_data(name):
    """A third-party test file vendored under tests/data/deepmimic (DeepMimic's walk and character, MIT)."""
    path = os.path.join(DEEPMIMIC, name)
    assert os.path.exists(path), f"{path}: vendored test data is missing"
    return path


DEVICES = ["cpu"] + (["cuda"] if wp.is_cuda_available() else [])
CHARACTERS = ["humanoid", "quadruped", os.path.join(DATA, "thirdparty_humanoid.xml")]
FEATURES = os.path.join(DATA, "byoc_features.xml")  # one file with each feature of the bring-your-own-character subset


@pytest.fixture(params=DEVICES)
def device(request):
    return request.param


def pytest_addoption(parser):
    parser.addoption("--fused-step", choices=["off", "thread", "lanes"], default="off",
                     help="every Simulator a test builds without choosing steps with the fused control step: a thread "
                          "per env, or 4 lanes per env (on the CPU as Warp's fibers, 8 envs to a block)")


@pytest.fixture(autouse=True)
def fused_step(request):
    """`pytest --fused-step thread|lanes`: the whole suite (MuJoCo oracles, stability, limits, energy, momentum,
    training) on the fused control step. Simulators built with fused=False (the references of tests/test_fused.py)
    become fused too (their comparisons then hold trivially); tests of the options themselves keep theirs, and
    tests marked `pipeline` (the per-stage profile) keep the pipeline; with lanes, every Simulator steps its
    envs on one CPU thread."""
    mode = request.config.getoption("--fused-step")
    if mode == "off" or request.node.get_closest_marker("pipeline"):
        yield
        return
    from warp_regail.sim.simulator import Simulator

    original = Simulator.__init__

    def fused_init(self, *args, **kwargs):
        # a test of the options themselves (lanes, a register cap, threads without fused) keeps what it asked for
        choosing = (kwargs.get("lanes") is not None or kwargs.get("max_registers") is not None
                    or (not kwargs.get("fused") and kwargs.get("threads", 1) != 1))
        if choosing:
            return original(self, *args, **kwargs)
        kwargs["fused"] = True
        if mode == "thread":
            return original(self, *args, **kwargs)
        kwargs.update(lanes=4, threads=1)
        device = kwargs.get("device", args[2] if len(args) > 2 else None)
        if wp.get_device(device).is_cuda:
            return original(self, *args, **kwargs)
        if kwargs.get("block_dim") is None:
            kwargs["block_dim"] = 1  # the pipeline's own launches stay one lane: only the fused kernel has fibers
        with cpu_block_lanes(4):  # launches resolve their block size as they are recorded
            return original(self, *args, **kwargs)

    Simulator.__init__ = fused_init
    yield
    Simulator.__init__ = original


@pytest.fixture(scope="module")
def one_torch_thread():
    """For modules of small networks (pytestmark = pytest.mark.usefixtures("one_torch_thread")): a second
    thread gains nothing and, spinning on a busy core, costs up to 10×."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def humanoid():
    from warp_regail import load_character

    return load_character("humanoid")


@pytest.fixture(scope="module")
def quadruped():
    from warp_regail import load_character

    return load_character("quadruped")


def random_state(character, rng, count):
    """Random non-zero states: angles inside the limits, random root pose and velocities."""
    from warp_regail.tools.validate import random_states

    return random_states(character, rng, count)


def kinematic_state(character, q, qd, device):
    """Model and State of len(q) envs at (q, qd), with poses and velocities evaluated."""
    from warp_regail.sim.kinematics import forward_kinematics, link_velocities
    from warp_regail.sim.model import Model, State

    model = Model.from_character(character, len(q), device)
    state = State.zeros(model)
    state.q.assign(np.asarray(q, dtype=np.float32))
    state.qd.assign(np.asarray(qd, dtype=np.float32))
    forward_kinematics(model, state)
    link_velocities(model, state)
    return model, state


@contextlib.contextmanager
def cpu_block_lanes(block_dim):
    """Warp's CPU backend runs a block as one lane unless wp.config.enable_cpu_blocks (then as block_dim
    fibers): set inside for a block_dim above 1, for the launches and the simulators made there."""
    saved = wp.config.enable_cpu_blocks
    wp.config.enable_cpu_blocks = block_dim > 1
    try:
        yield
    finally:
        wp.config.enable_cpu_blocks = saved


def launch_pgs(pgs, inputs, outputs, device, block_dim=None):
    """One solve of projected_gauss_seidel's arguments by the thread kernel (pgs "thread") or by the block
    kernel ("block", block_dim lanes: constraints.PGS_LANES unless given)."""
    from warp_regail.kernels import constraints

    envs = inputs[0].shape[0]
    if pgs == "thread":
        wp.launch(constraints.projected_gauss_seidel, dim=envs, inputs=inputs, outputs=outputs, device=device)
        return
    block_dim = block_dim or constraints.PGS_LANES
    with cpu_block_lanes(block_dim):
        wp.launch_tiled(constraints.projected_gauss_seidel.block, dim=envs, inputs=inputs, outputs=outputs,
                        device=device, block_dim=block_dim)


SMALL_RUN = ["device=cpu", "env.num_envs=2", "networks.policy_hidden=[32,32]", "networks.critic_hidden=[32]"]


def random_policy_run(run_dir, overrides=()):
    """A run directory by hand: the CPU walk config and a policy with random weights whose normaliser
    has seen observations spread far from 0 (so that its mean and std matter)."""
    import torch

    from warp_regail.config import load_config, save_config
    from warp_regail.learn.checkpoint import save_checkpoint
    from warp_regail.learn.networks import ActorCritic
    from warp_regail.runner import CHECKPOINT, make_env

    run_dir.mkdir()
    config = load_config(os.path.join(HERE, "..", "configs", "humanoid_walk_cpu.yaml"), SMALL_RUN + list(overrides))
    save_config(config, str(run_dir / "config.yaml"))
    env = make_env(config)
    observations = env.reset()
    torch.manual_seed(1)
    actor_critic = ActorCritic(observations["policy"].shape[1], observations["critic"].shape[1], env.num_actions,
                               config.networks, config.normalizer)
    with torch.no_grad():
        for parameter in actor_critic.policy.parameters():
            parameter.normal_(0.0, 0.3)
    size = observations["policy"].shape[1]
    actor_critic.policy_normalizer.update(torch.randn(256, size) * torch.rand(size) * 3 + torch.randn(size))
    save_checkpoint(str(run_dir / CHECKPOINT), {"actor_critic": actor_critic}, {"samples": 0})
    return run_dir

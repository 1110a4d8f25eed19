"""Multi-process training on the CPU (gloo, 2 ranks forked from the test): the all-reduced gradients
of PPO and the discriminator are one process's on the concatenated batch, normalisers merge every
rank's samples, a 2-rank run resumes bit for bit, and train.py --nproc runs, stops on a killed rank
with one line and resumes from its checkpoint."""

import io
import json
import multiprocessing
import os
import signal
import socket
import subprocess
import sys
import time
import traceback

import pytest
import torch

from test_cli import ROOT, train
from test_training import CONFIG, SMALL, parameters
from warp_regail.config import load_config
from warp_regail.errors import InputError
from warp_regail.learn import GAIL, PPO, ActorCritic, Normalizer, RolloutStorage, distributed
from warp_regail.runner import CHECKPOINT, Runner, rank_share, train_run

RANKS = 2


def _rank_main(rank, port, queue, function, args):
    os.environ.update(WORLD_SIZE=str(RANKS), RANK=str(rank), LOCAL_RANK=str(rank), LOCAL_WORLD_SIZE=str(RANKS),
                      MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    torch.set_num_threads(1)  # two ranks on two cores; a forked OpenMP pool is not to be trusted either
    try:
        distributed.init("cpu")
        result = io.BytesIO()  # bytes: a tensor through the queue would be a shared-memory handle the exiting rank takes along
        torch.save(function(*args), result)
        queue.put((rank, result.getvalue(), None))
    except BaseException:
        queue.put((rank, None, traceback.format_exc()))
    finally:
        distributed.finish()


def on_ranks(function, *args, timeout=300):
    """function(*args) in each of RANKS forked processes of one gloo group; their results in rank order."""
    with socket.socket() as probe:  # a free port for the group's store
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    context = multiprocessing.get_context("fork")  # no second import of torch and warp per rank
    queue = context.Queue()
    processes = [context.Process(target=_rank_main, args=(rank, port, queue, function, args)) for rank in range(RANKS)]
    for process in processes:
        process.start()
    results = {}
    try:
        while len(results) < RANKS:
            rank, result, error = queue.get(timeout=timeout)
            assert error is None, f"rank {rank} failed:\n{error}"  # the other rank may wait in a collective: killed below
            results[rank] = torch.load(io.BytesIO(result), weights_only=False)
    finally:
        for process in processes:
            process.join(timeout=10)
            if process.is_alive():
                process.kill()
    return [results[rank] for rank in range(RANKS)]


def in_one_process(function, *args):
    torch.set_num_threads(1)
    return function(*args)


def config_of(*overrides):
    return load_config(CONFIG, SMALL + list(overrides))


# --- gradients -----------------------------------------------------------------------------------

STEPS, ENVS = 6, 8  # rollout of 6 steps × 8 envs; rank r owns envs [4r, 4r + 4)
SIZES = {"policy": 5, "critic": 6, "discriminator": 4}


def rollout(envs):
    """A fixed rollout of ENVS envs (drawn whole, so that every rank slices the same one), its rows `envs`."""
    g = torch.Generator().manual_seed(7)
    full = {name: torch.randn(STEPS, ENVS, size, generator=g) for name, size in SIZES.items()}
    full.update(actions=torch.randn(STEPS, ENVS, 3, generator=g), values=torch.randn(STEPS, ENVS, generator=g),
                next_values=torch.randn(STEPS, ENVS, generator=g), task_rewards=torch.rand(STEPS, ENVS, generator=g),
                terminated=torch.rand(STEPS, ENVS, generator=g) < 0.15, truncated=torch.rand(STEPS, ENVS, generator=g) < 0.15,
                noise=torch.randn(STEPS, ENVS, generator=g) * torch.tensor([0.02] * (ENVS // 2) + [0.2] * (ENVS // 2)))
    return {name: tensor[:, envs] for name, tensor in full.items()}


def ppo_update(envs):
    """Two full-batch PPO steps on the envs' rows of the rollout; the gradients of the second, the
    parameters after it, the rate and the statistics. No gradient clipping in effect: a sum instead
    of a mean over ranks would hide under a clipped norm. The first half of the envs alone would
    raise the rate (KL ≈ 2e-4 < desired / 2), the second half and all of them lower it."""
    config = config_of("ppo.epochs=2", "ppo.num_minibatches=1", "ppo.max_grad_norm=1.0e9", "ppo.value_clip=true",
                       "networks.std_type=learned", "networks.action_std=1.0", "ppo.desired_kl=4.0e-3", "ppo.max_kl=0.1")
    torch.manual_seed(0)
    actor_critic = ActorCritic(SIZES["policy"], SIZES["critic"], 3, config.networks, config.normalizer)
    ppo = PPO(actor_critic, config.ppo)
    data = rollout(envs)
    storage = RolloutStorage(STEPS, len(envs), SIZES, 3, "cpu")
    for t in range(STEPS):
        step = {name: tensor[t] for name, tensor in data.items()}
        with torch.no_grad():  # old log-probabilities a little off the policy's: the ratio moves, and the KL
            log_probs = actor_critic.policy.distribution(step["policy"]).log_prob(step["actions"]).sum(-1) + step["noise"]
        storage.add(**step, log_probs=log_probs)
    storage.rewards.copy_(storage.task_rewards)
    statistics = ppo.update(storage)
    return ([p.grad.clone() for p in actor_critic.parameters()], parameters_of(actor_critic), ppo.learning_rate.item(),
            statistics, actor_critic.value_normalizer.state_dict())


def discriminator_step(envs):
    """One discriminator step on the envs' rows as agent samples and expert samples; its gradients,
    parameters after it and statistics."""
    config = config_of("gail.weight_decay=1.0e-3", "gail.grad_penalty=5.0")
    torch.manual_seed(0)
    gail = GAIL(SIZES["discriminator"], config.networks, config.normalizer, config.gail, "cpu")
    data = rollout(envs)
    statistics = gail.step(data["discriminator"].reshape(-1, 4), data["discriminator"].reshape(-1, 4).flip(1) + 0.5)
    return [p.grad.clone() for p in gail.discriminator.parameters()], parameters_of(gail.discriminator), statistics


def parameters_of(module):
    return torch.cat([p.detach().flatten() for p in module.parameters()])


def assert_close_lists(a, b, **tolerance):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        torch.testing.assert_close(x, y, **tolerance)


SHARES = [list(range(r * ENVS // RANKS, (r + 1) * ENVS // RANKS)) for r in range(RANKS)]


def test_ppo_gradients_after_the_all_reduce_equal_one_process_on_the_concatenated_batch():
    single = in_one_process(ppo_update, list(range(ENVS)))
    ranks = on_ranks(ppo_update_of_rank)
    assert any(g.abs().max() > 1e-3 for g in single[0])  # gradients worth comparing
    for grads, params, rate, statistics, value_statistics in ranks:
        assert_close_lists(grads, single[0], rtol=1e-4, atol=1e-6)
        torch.testing.assert_close(params, single[1], rtol=1e-5, atol=1e-6)
        assert rate == pytest.approx(single[2]) and rate < config_of().ppo.learning_rate  # the same KL decisions, taken
        assert statistics["approx_kl"] == pytest.approx(single[3]["approx_kl"], rel=1e-4) and statistics["policy_steps"] == 1.0
        for name in ("mean", "var", "count"):  # returns of both ranks in the value normaliser
            torch.testing.assert_close(value_statistics[name], single[4][name], rtol=1e-12, atol=1e-12)
    assert torch.equal(ranks[0][1], ranks[1][1])  # the ranks stay bitwise the same learner


def ppo_update_of_rank():
    return ppo_update(SHARES[distributed.rank()])


def test_discriminator_gradients_after_the_all_reduce_equal_one_process_on_the_concatenated_batch():
    single = in_one_process(discriminator_step, list(range(ENVS)))
    ranks = on_ranks(discriminator_step_of_rank)
    for grads, params, statistics in ranks:
        assert_close_lists(grads, single[0], rtol=1e-4, atol=1e-6)  # BCE, gradient penalty and weight terms alike
        torch.testing.assert_close(params, single[1])
        torch.testing.assert_close(statistics, single[2])
        assert statistics[-1] == 1.0  # a step taken, not skipped
    assert torch.equal(ranks[0][1], ranks[1][1])


def discriminator_step_of_rank():
    return discriminator_step(SHARES[distributed.rank()])


# --- normalisers ---------------------------------------------------------------------------------

def batches(rank=None):
    """Updates of unequal sizes per rank (3 and 5 rows, then 11 and 2, ...), or both ranks' rows together."""
    g = torch.Generator().manual_seed(3)
    sizes = [(3, 5), (11, 2), (1, 40), (7, 7)]
    drawn = [[torch.randn(n, 4, generator=g, dtype=torch.float64) * 3 + 10 for n in pair] for pair in sizes]
    return [pair[rank] for pair in drawn] if rank is not None else [torch.cat(pair) for pair in drawn]


def normalizer_statistics(rank=None):
    normalizer = Normalizer(4, config_of("normalizer.max_samples=60").normalizer)  # freezes before the last update
    for batch in batches(rank):
        normalizer.update(batch)
    return {name: value.clone() for name, value in normalizer.state_dict().items()}


def test_normalizer_statistics_merge_every_ranks_samples_exactly():
    single = in_one_process(normalizer_statistics)
    ranks = on_ranks(normalizer_statistics_of_rank)
    everything = torch.cat(batches()[:3])  # 62 samples, then frozen past max_samples
    assert single["count"].item() == 62
    torch.testing.assert_close(single["mean"], everything.mean(0), rtol=1e-12, atol=0)
    torch.testing.assert_close(single["var"], everything.var(0, unbiased=False), rtol=1e-12, atol=0)
    for statistics in ranks:
        for name in ("mean", "var", "count"):  # to float64 rounding, far below float32's
            torch.testing.assert_close(statistics[name], single[name], rtol=1e-12, atol=0)
    assert all(torch.equal(ranks[0][name], ranks[1][name]) for name in ranks[0])  # the same bits on every rank


def normalizer_statistics_of_rank():
    return normalizer_statistics(distributed.rank())


# --- the runner ----------------------------------------------------------------------------------

def resume_against_straight(run_dir):
    """On each rank: 3 iterations straight, and 2 + save + a fresh runner's load + 1; what they reach."""
    config = config_of()
    straight = Runner(config, os.path.join(run_dir, "straight"))
    start = straight.env.q.clone()
    for _ in range(3):
        straight.iterate()
    first = Runner(config, os.path.join(run_dir, "resumed"))
    os.makedirs(first.run_dir, exist_ok=True)
    for _ in range(2):
        first.iterate()
    first.save()
    resumed = Runner(config, first.run_dir)
    resumed.load(os.path.join(first.run_dir, CHECKPOINT))
    resumed.iterate()
    return {"straight": (parameters(straight), straight.env.q.clone(), straight.gail.replay.data.clone(), straight.samples),
            "resumed": (parameters(resumed), resumed.env.q.clone(), resumed.gail.replay.data.clone(), resumed.samples),
            "start": start}


def test_a_two_rank_resume_continues_exactly_like_an_uninterrupted_two_rank_run(tmp_path):
    ranks = on_ranks(resume_against_straight, str(tmp_path))
    for rank in ranks:
        for straight, resumed in zip(rank["straight"], rank["resumed"]):
            assert straight == resumed if isinstance(straight, int) else torch.equal(straight, resumed)
        assert rank["straight"][3] == 3 * 8 * 4  # samples count every rank's envs
    assert torch.equal(ranks[0]["straight"][0], ranks[1]["straight"][0])  # one learner
    assert not torch.equal(ranks[0]["start"], ranks[1]["start"])  # two streams of envs, not one twice
    assert any(name.startswith("checkpoint.env.rank1.") for name in os.listdir(tmp_path / "resumed"))


def staged_against_manual(run_dir):
    """On each rank: a run with a stage at 64 samples (iteration 2 of 32 samples) against 2 iterations, save, and
    a resume with the stage's overrides; what they reach."""
    changes = ["networks.action_std=0.1", "gail.penalty_points=interpolated"]
    stage = "stages=[{samples: 64, overrides: [" + ", ".join(changes) + "]}]"
    staged = train_run(Runner(config_of("train.max_samples=96", stage), os.path.join(run_dir, "staged")))
    first = Runner(config_of(), os.path.join(run_dir, "manual"))
    first.train(64)
    manual = Runner(config_of(*changes), first.run_dir)
    manual.load(os.path.join(first.run_dir, CHECKPOINT))
    manual.train(96)
    return [(parameters(runner), runner.env.q.clone(), runner.samples) for runner in (staged, manual)]


def test_a_two_rank_stage_equals_a_two_rank_resume_with_its_overrides(tmp_path):
    for staged, manual in on_ranks(staged_against_manual, str(tmp_path)):
        assert staged[2] == manual[2] == 96
        assert torch.equal(staged[0], manual[0]) and torch.equal(staged[1], manual[1])


def test_a_config_that_does_not_split_over_the_ranks_is_a_one_line_error():
    with pytest.raises(InputError, match=r"^config gail.minibatch_size=33 does not split over 2 ranks"):
        rank_share(config_of("gail.minibatch_size=33"), 2)
    envs, gail = rank_share(config_of(), 2)
    assert (envs, gail.minibatch_size, gail.replay_capacity, gail.replay_samples_per_iteration) == (2, 16, 128, 8)


# --- train.py --nproc ------------------------------------------------------------------------------

def rank_pids(parent: int) -> list:
    """The rank processes under train.py's launcher (children of its children included), by /proc."""
    found, frontier = [], [parent]
    while frontier:
        pid = frontier.pop()
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/children") as f:
                children = [int(c) for c in f.read().split()]
            frontier += children
            found += [c for c in children if "train.py" in open(f"/proc/{c}/cmdline").read()]
    return found


@pytest.mark.slow
def test_nproc_trains_stops_with_one_line_when_a_rank_is_killed_and_resumes(tmp_path):
    run_dir = tmp_path / "run"
    command = [sys.executable, os.path.join(ROOT, "train.py"), "train", "--nproc", "2", "--run-dir", str(run_dir), "--no-usd",
               "--max-samples", "100000", *SMALL]
    log = open(tmp_path / "stderr.txt", "w+")  # a file, not a pipe: the progress bar never blocks on it
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=log)
    deadline = time.time() + 300
    while not (run_dir / CHECKPOINT).exists() and time.time() < deadline and process.poll() is None:
        time.sleep(0.5)
    time.sleep(2.0)
    ranks = rank_pids(process.pid)
    assert len(ranks) == 2, ranks
    os.kill(ranks[-1], signal.SIGKILL)
    assert process.wait(timeout=120) == 1
    stderr = open(tmp_path / "stderr.txt").read()
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("train.py train: error: rank 1 (killed by SIGKILL) of 2 failed"), stderr
    saved = torch.load(run_dir / CHECKPOINT, weights_only=False)["extra"]
    assert saved["ranks"] == 2 and f"iteration {saved['iteration']} " in last  # the checkpoint the line names, intact
    rows = [json.loads(line) for line in open(run_dir / "metrics.jsonl")]
    assert [row["iteration"] for row in rows] == list(range(1, len(rows) + 1))  # rank 0 alone logs, once per iteration
    result = train("train", "--resume", str(run_dir), "--nproc", "2", "--max-samples", str(saved["samples"] + 32), "--no-usd", "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["samples"] == saved["samples"] + 32  # one more iteration of 4 envs × 8 steps over both ranks

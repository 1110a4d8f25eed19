"""Data-parallel training on torch.distributed: one process (rank) per device, each with its own
share of the envs, and a learner that stays the same on every rank. Every helper is a no-op in a
single process, so one code path serves both.

What keeps the ranks identical:
- the networks start from rank 0's (`broadcast_`);
- gradients are averaged over ranks before every optimiser step (`average_`): with equal shares,
  the mean of the ranks' minibatch means is the mean over their union, so each rank steps as one
  process would on the concatenated minibatch;
- decisions read statistics averaged the same way (the KL-adaptive rate and KL stop, the
  discriminator's skip), and the all-reduce hands every rank the same bits;
- normalisers merge each batch's moments over ranks (`moments`, Chan et al.'s parallel formula).
Gradients are reduced by hand, not by DistributedDataParallel: its hooks do not reduce the
discriminator's gradient-penalty term, taken through torch.autograd.grad (pytorch/pytorch#47562).

Processes are torchrun's: WORLD_SIZE, RANK, LOCAL_RANK, MASTER_ADDR and MASTER_PORT in the
environment; `launch` starts them with torch's own launcher. NCCL on CUDA, gloo on the CPU.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import uuid

import torch
import torch.distributed as dist

from ..errors import InputError, RunStopped

# NVLink multicast (NVLS) off: a program using it can put a shared host's GPUs out of service, and
# gradients of MLPs gain nothing from it. Set for every rank, whoever started it.
MULTICAST_OFF = {"NCCL_NVLS_ENABLE": "0", "TORCH_SYMM_MEM_DISABLE_MULTICAST": "1", "NVSHMEM_DISABLE_NVLS": "1"}


def launched() -> bool:
    """Whether this process is a rank of a multi-process run (torchrun's environment)."""
    return int(os.environ.get("WORLD_SIZE", "1")) > 1


def local_device(device: str) -> str:
    """This rank's device: 'cuda' is cuda:LOCAL_RANK in a run of several ranks, so that each rank
    simulates and learns on a GPU of its own."""
    return f"cuda:{os.environ['LOCAL_RANK']}" if launched() and device == "cuda" else device


def init(device: str):
    """Join the run's process group, NCCL on CUDA and gloo on the CPU; a single process joins none."""
    if not launched() or dist.is_initialized():
        return
    if device not in ("cpu", "cuda"):
        raise InputError(f"device {device}: a run of several ranks takes device cpu or cuda (rank k then uses cuda:LOCAL_RANK)")
    if device == "cuda":
        if int(os.environ["LOCAL_RANK"]) >= torch.cuda.device_count():
            raise InputError(f"rank {os.environ['RANK']} needs {local_device(device)}, but this machine has "
                             f"{torch.cuda.device_count()} GPUs")
        torch.cuda.set_device(local_device(device))
    os.environ.update(MULTICAST_OFF)  # NCCL reads them when it builds its communicators, after this
    dist.init_process_group("nccl" if device == "cuda" else "gloo")


def finish():
    if dist.is_initialized():
        dist.destroy_process_group()


def rank() -> int:
    return dist.get_rank() if dist.is_initialized() else 0


def world_size() -> int:
    return dist.get_world_size() if dist.is_initialized() else 1


def _reduce_(tensors, mean: bool):
    tensors = [t for t in tensors if t is not None]
    if world_size() == 1 or not tensors:
        return
    flat = torch.cat([t.reshape(-1) for t in tensors])  # one collective for all of them
    dist.all_reduce(flat)
    if mean:
        flat /= world_size()
    for tensor, values in zip(tensors, flat.split([t.numel() for t in tensors])):
        tensor.copy_(values.view_as(tensor))


def average_(*tensors):
    """Replace each tensor (of one dtype and device; None is skipped) by its mean over ranks."""
    _reduce_(tensors, mean=True)


def sum_(*tensors):
    """Replace each tensor (of one dtype and device) by its sum over ranks."""
    _reduce_(tensors, mean=False)


def average_gradients_(parameters):
    """The mean over ranks of every parameter's gradient, before the optimiser steps."""
    average_(*(p.grad for p in parameters))


def any_rank(flag: bool, device) -> bool:
    """True on every rank when `flag` is on any: ranks leave a loop together."""
    if world_size() == 1:
        return flag
    value = torch.tensor(float(flag), device=device)
    dist.all_reduce(value, op=dist.ReduceOp.MAX)
    return bool(value.item())


def barrier():
    """Wait until every rank gets here (no-op in a single process)."""
    if world_size() > 1:
        dist.barrier()


def broadcast_(*modules):
    """Every rank takes rank 0's parameters and buffers."""
    if world_size() == 1:
        return
    for module in modules:
        for tensor in module.state_dict().values():
            dist.broadcast(tensor, 0)


def moments(x: torch.Tensor):
    """Count, mean and biased variance of the rows of x (n, size) over every rank's rows: the
    ranks' moments merged by Chan et al.'s parallel formula, the same on every rank."""
    mean, var = x.mean(0), x.var(0, unbiased=False)
    if world_size() == 1:
        return x.shape[0], mean, var
    local = torch.cat([x.new_full((1,), x.shape[0]), mean, var]).to(torch.float64)  # a fill, not a host copy
    gathered = local.new_empty(world_size() * local.numel())  # flat: gloo takes no (ranks, n) output
    dist.all_gather_into_tensor(gathered, local)
    gathered = gathered.view(world_size(), -1)
    counts, means, variances = gathered[:, :1], gathered[:, 1:1 + mean.numel()], gathered[:, 1 + mean.numel():]
    count = counts.sum()
    merged = (counts * means).sum(0) / count
    variance = (counts * (variances + (means - merged).square())).sum(0) / count  # M2 of the union / n
    return count, merged.to(x.dtype), variance.to(x.dtype)


def mean_std(x: torch.Tensor):
    """Mean and (unbiased) standard deviation of all elements of x over every rank's."""
    if world_size() == 1:
        return x.mean(), x.std()
    count, mean, var = moments(x.reshape(-1, 1))
    return mean[0], (var[0] * (count / (count - 1)).to(var.dtype)).sqrt()


def gather(value):
    """Every rank's `value` (a picklable object), in rank order, on rank 0; None on the others."""
    if world_size() == 1:
        return [value]
    values = [None] * world_size() if rank() == 0 else None
    dist.gather_object(value, values, dst=0)
    return values


def local_world_size() -> int:
    """Ranks on this machine (torchrun's LOCAL_WORLD_SIZE; 1 for a single process): they share its cores."""
    return int(os.environ.get("LOCAL_WORLD_SIZE", "1"))


def launch(nproc: int, program: str, args: list):
    """Run `python program *args` as `nproc` ranks on this machine through torch's launcher (torchrun's
    engine) and wait. When a rank fails the launcher stops the others and RunStopped says which rank
    and how. A signal to this process reaches every rank: after SIGINT (each rank finishes its
    iteration, saves and exits, in the launcher's 30 s) this returns 'SIGINT'; another raises RunStopped."""
    from torch.distributed.elastic.multiprocessing.api import SignalException
    from torch.distributed.elastic.multiprocessing.errors import ChildFailedError
    from torch.distributed.launcher.api import LaunchConfig, elastic_launch

    logging.getLogger("torch.distributed.elastic").setLevel(logging.CRITICAL)  # RunStopped says it in one line
    config = LaunchConfig(min_nodes=1, max_nodes=1, nproc_per_node=nproc, run_id=uuid.uuid4().hex, rdzv_backend="c10d",
                          rdzv_endpoint="localhost:0", max_restarts=0, monitor_interval=0.5)
    try:
        elastic_launch(config, sys.executable)(program, *args)
    except ChildFailedError as error:
        # the ranks the launcher found dead, less those it stopped itself (SIGTERM), unless that is all of them
        failures = sorted(error.failures.items())
        failures = [(rank, f) for rank, f in failures if f.exitcode != -signal.SIGTERM] or failures
        how = lambda f: f"killed by {f.signal_name()}" if f.exitcode < 0 else f"exit status {f.exitcode}"
        failed = ", ".join(f"rank {rank} ({how(f)})" for rank, f in failures)
        raise RunStopped(f"{failed} of {nproc} failed; the launcher stopped the others") from None
    except SignalException as error:
        if error.sigval != signal.SIGINT:
            raise RunStopped(f"stopped by {error.sigval.name}") from None
        return error.sigval.name
    return None

"""Atomic checkpoints: every stateful object of a run (networks, normalisers, optimisers, replay),
the python/numpy/torch RNG states and caller state (iteration, sample count, config).

Written to a temporary file in the target's directory, fsynced, then renamed over the target, so a
killed run leaves either the old checkpoint or the new one. Large objects (`parts`) go to files of
their own, named with a token of the save that the main file records: a machine that returns files
of at most 16 MB can carry a run, and a save killed half way leaves the previous set intact. Read with `weights_only=True`: the
file holds tensors and plain python values only, so `extra` must be made of those too.
"""

from __future__ import annotations

import glob
import os
import pickle
import random
import secrets

import numpy as np
import torch
from torch import nn

from ..errors import InputError

FORMAT = "warp-regail checkpoint"
VERSION = 1


def _one_line(error: BaseException) -> str:
    lines = str(error).strip().splitlines()
    return lines[0] if lines else type(error).__name__


def rng_state() -> dict:
    name, key, position, has_gauss, gauss = np.random.get_state()
    state = {"python": random.getstate(), "numpy": [name, key.tolist(), position, has_gauss, gauss],
             "torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict):
    random.setstate(state["python"])
    name, key, position, has_gauss, gauss = state["numpy"]
    np.random.set_state((name, np.array(key, dtype=np.uint32), position, has_gauss, gauss))
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def part_paths(path: str) -> list:
    """Every part file of checkpoints at `path`, whichever save wrote them."""
    return glob.glob(glob.escape(os.path.splitext(path)[0]) + ".*.part.pt")


def save_checkpoint(path: str, objects: dict, extra: dict, parts: dict | None = None):
    """Save `{name: object with state_dict()}`, the RNG states and `extra` atomically at `path`;
    `parts` {part: (object names)} puts those objects in a file of their own beside it."""
    token, stem = secrets.token_hex(4), os.path.splitext(os.path.basename(path))[0]
    files = {name: f"{stem}.{part}.{token}.part.pt" for part, names in (parts or {}).items() for name in names}
    directory = os.path.dirname(os.path.abspath(path))
    for part, names in (parts or {}).items():
        _write_atomically(os.path.join(directory, f"{stem}.{part}.{token}.part.pt"),
                          {"format": FORMAT, "state": {name: objects[name].state_dict() for name in names}})
    payload = {"format": FORMAT, "version": VERSION, "rng": rng_state(), "extra": extra, "parts": files,
               "state": {name: obj.state_dict() for name, obj in objects.items() if name not in files}}
    _write_atomically(path, payload)
    for stale in part_paths(path):  # parts of earlier saves: the main file no longer refers to them
        if os.path.basename(stale) not in files.values():
            os.unlink(stale)


def _write_atomically(path: str, payload: dict):
    directory = os.path.dirname(os.path.abspath(path))
    for stale in glob.glob(os.path.join(directory, ".checkpoint-*.tmp")):  # left by a save that was killed mid-write
        os.unlink(stale)
    # open(..., "xb") rather than mkstemp: the checkpoint gets the process umask's mode, not 0600
    temporary = os.path.join(directory, f".checkpoint-{os.getpid()}-{secrets.token_hex(4)}.tmp")
    try:
        with open(temporary, "xb") as file:
            torch.save(payload, file)
            file.flush()
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise
    directory_descriptor = os.open(directory, os.O_RDONLY)  # make the rename itself durable
    try:
        os.fsync(directory_descriptor)
    finally:
        os.close(directory_descriptor)


def _check_module(path: str, name: str, current: dict, saved: dict):
    missing, unexpected = sorted(current.keys() - saved.keys()), sorted(saved.keys() - current.keys())
    if missing:
        raise InputError(f"{path}: {name}.{missing[0]} is missing from the checkpoint (a different config?)")
    if unexpected:
        raise InputError(f"{path}: {name}.{unexpected[0]} is in the checkpoint but not in this model (a different config?)")
    for key, tensor in current.items():
        if saved[key].shape != tensor.shape:
            raise InputError(f"{path}: {name}.{key} has shape {tuple(saved[key].shape)} in the checkpoint but "
                             f"{tuple(tensor.shape)} here (a different character or config?)")


def _read(path: str, name: str) -> dict:
    if not os.path.isfile(path):
        raise InputError(f"{name}: no checkpoint file there")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:  # torch's message advises weights_only=False: wrong for a user's damaged file
        raise InputError(f"{name}: not a readable checkpoint, corrupt or not written by warp-regail") from None
    except Exception as error:  # torch raises RuntimeError, EOFError, ... on damaged or truncated files
        raise InputError(f"{name}: not a readable checkpoint, corrupt or truncated ({_one_line(error)})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise InputError(f"{name}: not a warp-regail checkpoint")
    return payload


def load_checkpoint(path: str, objects: dict, restore_rng: bool = True) -> dict:
    """Load the named objects (a subset of the saved ones is fine, e.g. the policy alone for play),
    restore the RNG states, and return `extra`. Bad files give a one-line InputError naming `path`."""
    payload = _read(path, path)
    if payload.get("version") != VERSION:
        raise InputError(f"{path}: checkpoint version {payload.get('version')} is not the supported version {VERSION}")
    state = dict(payload["state"])
    for file in {file for name, file in payload.get("parts", {}).items() if name in objects}:  # only the parts asked for
        part = _read(os.path.join(os.path.dirname(os.path.abspath(path)), file), f"{path}: part {file}")
        state.update(part["state"])
    missing = [name for name in objects if name not in state]
    if missing:
        raise InputError(f"{path}: the checkpoint holds no {', '.join(missing)}")
    for name, obj in objects.items():  # check every module before changing any
        if isinstance(obj, nn.Module):
            _check_module(path, name, obj.state_dict(), state[name])
    for name, obj in objects.items():
        try:
            obj.load_state_dict(state[name])
        except (ValueError, KeyError, RuntimeError) as error:
            raise InputError(f"{path}: {name} does not match this run ({_one_line(error)})") from None
        if isinstance(obj, torch.optim.Optimizer):  # tensor rates come back on the CPU: the steps need them by the params
            for group in obj.param_groups:
                device = group["params"][0].device
                group.update({key: value.to(device) for key, value in group.items() if isinstance(value, torch.Tensor)})
    if restore_rng:
        set_rng_state(payload["rng"])
    return payload["extra"]

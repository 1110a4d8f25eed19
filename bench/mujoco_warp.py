"""MuJoCo Warp (`mujoco-warp` from PyPI) on our humanoid: physics steps/s as `mujoco_warp.testspeed`
measures them, one JSON line per (contacts, envs).

    python -m bench.mujoco_warp --device cuda --envs 1 64 1024 4096 16384 --contacts on off --seconds 1

Run it as a module from the repo root: `python bench/mujoco_warp.py` would import this file as
`mujoco_warp`. The model is `characters/humanoid.xml` with h = 1/240 s and `implicitfast`; "on" keeps
its floor plane and self-collision, "off" disables contacts (`<flag contact="disable"/>`). As in
testspeed: `mjw.step` captured in one CUDA graph, each step launched and synchronized, steps/s =
worlds × steps / the launches' summed time; the file has no keyframe, so testspeed (and this) hold
ctrl at 0, every servo at the standing pose. A point stops after `--nstep` steps (testspeed's 1000) or
`--seconds` of launches, whichever comes first.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import mujoco
import numpy as np
import warp as wp

import mujoco_warp as mjw

HUMANOID = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "characters", "humanoid.xml")


def load_model(path: str = HUMANOID, contacts: bool = True, timestep: float = 1.0 / 240.0) -> mujoco.MjModel:
    """The file's model with our step: `<option timestep=h integrator="implicitfast"/>`, and
    `<flag contact="disable"/>` without contacts."""
    mjm = mujoco.MjModel.from_xml_path(path)
    mjm.opt.timestep = timestep
    mjm.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    if not contacts:
        mjm.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return mjm


def steps_per_s(mjm: mujoco.MjModel, nworld: int, device: str | None = None, nstep: int = 1000, seconds: float = 1.0) -> dict:
    """testspeed's rollout of `mjw.step` over `nworld` worlds from the model's initial state."""
    device = wp.get_device(device)
    with wp.ScopedDevice(device):
        m = mjw.put_model(mjm)
        d = mjw.put_data(mjm, mujoco.MjData(mjm), nworld=nworld)
        start = time.perf_counter()
        if device.is_cuda:
            with wp.ScopedCapture() as capture:
                mjw.step(m, d)
            launch = lambda: wp.capture_launch(capture.graph)
        else:  # no graphs on the CPU: the compile happens in the first call, counted as JIT
            mjw.step(m, d)
            launch = lambda: mjw.step(m, d)
        jit = time.perf_counter() - start
        runtime, steps = 0.0, 0
        while steps < nstep and runtime < seconds:
            start = time.perf_counter()
            launch()
            wp.synchronize()
            runtime += time.perf_counter() - start
            steps += 1
        return {
            "engine": "mujoco_warp",
            "version": mjw.__version__,
            "device_name": device.name,
            "envs": nworld,
            "contacts": not (mjm.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT),
            "timestep_s": float(mjm.opt.timestep),
            "steps": steps,
            "run_time_s": runtime,
            "jit_s": jit,
            "steps_per_s": nworld * steps / runtime,
            "converged_worlds": int(np.sum(~np.any(np.isnan(d.qpos.numpy()), axis=1))),
            "overflow_worlds": int(np.count_nonzero(d.overflow.numpy())),
            "contacts_per_world": float(d.nacon.numpy()[0]) / nworld,
        }


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--xml", default=HUMANOID)
    parser.add_argument("--device", default=None)
    parser.add_argument("--envs", type=int, nargs="+", default=[1, 64, 1024, 4096, 16384])
    parser.add_argument("--contacts", choices=["on", "off"], nargs="+", default=["on", "off"])
    parser.add_argument("--nstep", type=int, default=1000, help="most steps per point (testspeed's --nstep)")
    parser.add_argument("--seconds", type=float, default=1.0, help="most seconds of launches per point")
    args = parser.parse_args()
    wp.config.log_level = wp.LOG_WARNING
    for contacts in args.contacts:
        mjm = load_model(args.xml, contacts == "on")
        for nworld in args.envs:
            print(json.dumps(steps_per_s(mjm, nworld, args.device, args.nstep, args.seconds)), flush=True)


if __name__ == "__main__":
    main()

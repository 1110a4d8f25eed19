"""Benchmark the USD recorder: a 20-link chain walked by FK for 18,000 frames (10 min at 30 fps).

    python bench/usd.py [--links 20] [--frames 18000] [--envs 1] [--gains] [--device cpu] [--out FILE.usd]

Prints the time spent in Recorder.record (the per-frame device copies; FK not counted), the time
to write the file, and its size.
"""

import argparse
import os
import tempfile
import time

import numpy as np
import warp as wp

from warp_regail import load_character
from warp_regail.sim.kinematics import forward_kinematics
from warp_regail.sim.model import Model, State
from warp_regail.io.usd import Recorder


def chain_mjcf(num_links: int) -> str:
    """A free root and a chain of 3-DOF links, each a capsule."""
    body = ""
    for i in reversed(range(1, num_links)):
        body = (f'<body name="link{i}" pos="0 0 0.1"><joint name="j{i}_x" axis="1 0 0" range="-60 60"/>'
                f'<joint name="j{i}_y" axis="0 1 0" range="-60 60"/><joint name="j{i}_z" axis="0 0 1" range="-60 60"/>'
                f'<geom type="capsule" size="0.03 0.04" pos="0 0 0.05"/>{body}</body>')
    return (f'<mujoco model="chain{num_links}"><worldbody><body name="link0" pos="0 0 1"><freejoint/>'
            f'<geom type="sphere" size="0.05"/>{body}</body></worldbody></mujoco>')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--links", type=int, default=20)
    parser.add_argument("--frames", type=int, default=18000)
    parser.add_argument("--envs", type=int, default=1)
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--gains", action="store_true", help="also record per-DOF stiffness and damping")
    parser.add_argument("--device", default=None)
    parser.add_argument("--out", default=None, help="output file (default: a temporary .usd, removed)")
    args = parser.parse_args()
    wp.config.quiet = True
    wp.init()
    with tempfile.TemporaryDirectory() as directory:
        xml = os.path.join(directory, "chain.xml")
        with open(xml, "w") as f:
            f.write(chain_mjcf(args.links))
        character = load_character(xml)
        model = Model.from_character(character, args.envs, args.device)
        state = State.zeros(model)
        rng = np.random.default_rng(0)
        t = np.arange(args.frames)[:, None] / args.fps
        phases = rng.uniform(0, 2 * np.pi, character.num_dofs)
        angles = (0.5 * np.sin(2 * np.pi * 0.7 * t + phases)).astype(np.float32)
        q = np.tile(character.rest_q().astype(np.float32), (args.envs, 1))
        gains = wp.full((args.envs, character.num_dofs), 300.0, dtype=float, device=model.device)
        channels = {"stiffness": gains, "damping": gains} if args.gains else {}
        recorder = Recorder(character, args.frames, args.fps, envs=range(args.envs))

        recorded = 0.0
        for frame in range(args.frames):
            q[:, 0] = 0.8 * t[frame, 0]
            q[:, 7:] = angles[frame]
            state.q.assign(q)
            forward_kinematics(model, state)
            start = time.perf_counter()
            recorder.record(state.link_transform, **channels)
            recorded += time.perf_counter() - start
        wp.synchronize_device(model.device)

        path = args.out or os.path.join(directory, "bench.usd")
        start = time.perf_counter()
        recorder.save(path)
        written = time.perf_counter() - start
        size = os.path.getsize(path)
    link_frames = args.links * args.frames * args.envs
    print(f"device {model.device}: {args.envs} env(s) x {args.links} links x {args.frames} frames"
          f"{' + gains' if args.gains else ''}")
    print(f"record: {recorded:.2f} s ({1e6 * recorded / args.frames:.0f} us/frame)")
    print(f"write {os.path.splitext(path)[1]}: {written:.2f} s, {size} bytes ({size / 2**20:.1f} MiB, "
          f"{size / link_frames:.1f} B per link-frame)")


if __name__ == "__main__":
    main()

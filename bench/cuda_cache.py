"""Warp's CUDA kernel cache for a GPU run, compiled ahead on a machine without a GPU, so a scarce GPU call spends
its minutes measuring rather than compiling (a fused control step alone compiles for ~40 s).

    PYTHONPATH=WARP_OF_THE_GPU python -m bench.cuda_cache --out .cache-cuda --arch 90 --variant="--fused --lanes 8" ...

Each variant is a set of `bench physics` flags (sim options: --fused, --lanes, --max-registers, --pgs,
--env-minor; humanoid, flat-ground contacts unless --no-contacts). The simulator of each is built on the CPU with the arguments CUDA
would give it (block_dim BLOCK_DIM_CUDA, the block PGS, Warp's CPU blocks so lanes group envs as on CUDA), every
module its launches load is recorded with the block size CUDA would launch it with, and each is compiled for
sm_ARCH as CUBIN into OUT, under the names Warp's loader looks for; --mujoco-warp adds MuJoCo Warp's kernels of
bench/mujoco_warp.py (its first JIT on our humanoid takes over a minute of a GPU call); --train CONFIG a training
env's (physics as a CUDA run builds it, features, goals, resets) for bench/gpu_segment.sh. A module's name holds a
hash of its source and options, the same on any machine for the same Warp version, so run this with the GPU
machine's Warp on PYTHONPATH; there, a copy of OUT as WARP_CACHE_PATH/<Warp's version> (Warp ignores modules
directly under WARP_CACHE_PATH) makes the GPU scripts put
bench/cached_cubin on PYTHONPATH, which has Warp load CUBIN (by default it may look for PTX, and compile). A
module missing from OUT just compiles there, as without it.
"""

from __future__ import annotations

import argparse
import os
import shlex
import time

import warp as wp

from warp_regail.sim.simulator import BLOCK_DIM_CUDA


def recorded_modules(build) -> dict:
    """{(module name, block_dim, id): module} of every launch `build()` makes, at the block size it asks for (modules
    of one name differ in options, e.g. a register cap)."""
    seen, launch, launch_tiled = {}, wp.launch, wp.launch_tiled

    def record(kernel, block_dim):
        seen[(kernel.module.name, block_dim or kernel.module.options["block_dim"], id(kernel.module))] = kernel.module

    def recording(launcher):
        def launch_recorded(kernel, *args, **kwargs):
            record(kernel, kwargs.get("block_dim"))
            return launcher(kernel, *args, **kwargs)
        return launch_recorded

    wp.launch, wp.launch_tiled = recording(launch), recording(launch_tiled)
    try:
        build()
    finally:
        wp.launch, wp.launch_tiled = launch, launch_tiled
    return seen


def compile_module(module, block_dim: int, arch: int, out: str, use_ptx: bool = False) -> tuple[str, bool]:
    """Compile one module variant for sm_`arch` into out/<its identifier>/ as Warp's loader names it (CUBIN, or PTX);
    (the file's path, whether it was compiled rather than found there)."""
    module.get_module_hash(block_dim)  # resolves this block size's options, which name and build it
    identifier = module.get_module_identifier(block_dim)
    name = module._get_compile_output_name(None, output_arch=arch, use_ptx=use_ptx, block_dim=block_dim)
    compiled = module._compile(None, os.path.join(out, identifier), name, output_arch=arch, use_ptx=use_ptx,
                               options=module.resolved_options[block_dim])
    return os.path.join(out, identifier, name), compiled


def simulator_variant(argv: list[str]):
    """What builds, on the CPU, the simulator of these bench physics flags as CUDA would build it (needs
    wp.config.enable_cpu_blocks for lanes): block_dim BLOCK_DIM_CUDA, the block PGS unless --pgs, flat-ground
    contacts unless --no-contacts."""
    from warp_regail.tools.bench import bench_physics

    options = argparse.ArgumentParser(add_help=False)
    options.add_argument("--fused", action="store_true")
    options.add_argument("--lanes", type=int, default=None)
    options.add_argument("--max-registers", type=int, default=None)
    options.add_argument("--pgs", default="block")
    options.add_argument("--env-minor", action="store_true")
    options.add_argument("--no-contacts", action="store_true")
    flags = options.parse_args(argv)
    return lambda: bench_physics("humanoid", "cpu", 1, 0.01, contacts=not flags.no_contacts, block_dim=BLOCK_DIM_CUDA,
                                 pgs=flags.pgs, env_minor=flags.env_minor, fused=flags.fused, lanes=flags.lanes,
                                 max_registers=flags.max_registers)


def train_variant(path: str):
    """What builds, on the CPU, the env of training config `path` as a CUDA run builds it, and steps it through resets."""
    import dataclasses

    import torch

    from warp_regail.config import load_config
    from warp_regail.runner import env_settings, load_character, training_clip
    from warp_regail.task.env import Env

    def build():
        config = load_config(path)
        character = load_character(config.character)
        settings = dataclasses.replace(env_settings(config, 4, cuda=True), block_dim=BLOCK_DIM_CUDA, pgs="block")
        env = Env(character, training_clip(config, character), settings, "cpu", seed=0)
        env.reset()
        generator = torch.Generator().manual_seed(0)
        for _ in range(40):  # random actions fall within 40 control steps: resets run too
            env.step(2.0 * torch.rand(4, env.num_actions, generator=generator) - 1.0)
    return build


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, help="the cache directory to fill (WARP_CACHE_PATH on the GPU)")
    parser.add_argument("--arch", type=int, default=90, help="the GPU's compute capability, e.g. 90 for H100/H200")
    parser.add_argument("--variant", action="append", default=[], help='bench physics sim flags, e.g. "--fused --lanes 8"')
    parser.add_argument("--train", action="append", default=[], help="a training config whose env's kernels to add")
    parser.add_argument("--mujoco-warp", action="store_true", help="also MuJoCo Warp's kernels of bench/mujoco_warp.py")
    args = parser.parse_args()
    wp.config.enable_cpu_blocks = True  # lanes group envs into blocks as on CUDA, so the fused kernel is CUDA's
    modules = {}
    for variant in args.variant:
        modules.update(recorded_modules(simulator_variant(shlex.split(variant))))
    for path in args.train:
        modules.update(recorded_modules(train_variant(path)))
    if args.mujoco_warp:
        from bench.mujoco_warp import load_model, steps_per_s

        modules.update(recorded_modules(lambda: steps_per_s(load_model(contacts=True), 1, "cpu", nstep=1)))
    for (name, block_dim, _), module in sorted(modules.items(), key=lambda item: str(item[0])):
        start = time.perf_counter()
        path, compiled = compile_module(module, block_dim, args.arch, args.out)
        print(f"{os.path.basename(os.path.dirname(path))} block_dim {block_dim}: {'compiled' if compiled else 'cached'} in {time.perf_counter() - start:.1f} s",
              flush=True)


if __name__ == "__main__":
    main()

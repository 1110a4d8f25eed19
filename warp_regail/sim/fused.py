"""The control step as one kernel: a thread per env runs the recorded pipeline's stages in order, `substeps`
times, then the stages after the substeps, each stage's body called once (per env), per element in a loop,
or with one lane taking every item (kernels/threads.py). It is generated from the pipeline's recording, so it
is the same step by construction: the same functions on the same arrays in the same order. Every array of
the recording becomes one parameter, every scalar its own, the element and substep counts too: the kernel's
source depends only on which stages run (contacts, cubes, momentum projection...), so the characters and
configurations of one such set share one compiled kernel.

One launch per control step instead of one per stage: on the CPU, where each launch costs microseconds,
this is what small env counts wait on.

With `lanes`, that many threads per env instead, in blocks of one or more envs (a tiled launch): an element
stage's elements and a lane stage's items are spread over the env's lanes, a per-env stage runs on its lane 0,
a block stage (the block PGS, the tree eliminations) on all of them together where a block is one env's, and a
block barrier follows every stage, since the next one reads what other lanes wrote. Each element and item is
computed as by one thread, so the lanes change where the work runs, not its bits. On the CPU a block is one
lane unless wp.config.enable_cpu_blocks (Warp then runs the lanes as fibers, switching at the barriers)."""

from __future__ import annotations

import inspect

import warp as wp

from ..kernels.threads import block_barrier, generated


@wp.func_native('asm volatile("" : "+r"(env)); return env;')
def opaque_env(env: int) -> int:
    """env, hidden from the optimiser: each stage derives its own addresses from it. Otherwise the compiler keeps
    every stage's env-dependent addresses live across the whole kernel (measured with ptxas for sm_90, 8 lanes:
    255 registers and 1.2 KB of spill stores; with it 232 B)."""
    ...


def _kernel(stage, whole_block: bool):
    """The kernel whose body runs a stage in the fused step: where a block is one env's, a block stage's own
    (the block PGS, the tree eliminations), else the stage's `fused` one (their one-thread kernels)."""
    return stage.kernel if whole_block and stage.kernel.threads == "block" else stage.fused


def _call(kernel, names: list[str], count: str, lanes: int | None) -> list[str]:
    """The statements that run `kernel`'s body inside the env's thread (or lanes), its arguments named in
    `names`, its element count `count`."""
    args, env = ", ".join(names), "opaque_env(env)"
    if lanes is None:
        if kernel.threads == "env":
            return [f"{kernel.key}({env}, {args})"]
        if kernel.threads == "element":
            return [f"for element in range({count}):", f"    {kernel.key}({env}, element, {args})"]
        return [f"{kernel.key}({env}, 0, 1, {args})"]
    if kernel.threads == "env":
        lines = ["if active and lane == 0:", f"    {kernel.key}({env}, {args})"]
    elif kernel.threads == "element":
        lines = ["if active:", f"    for element in range(lane, {count}, lanes):", f"        {kernel.key}({env}, element, {args})"]
    else:
        lines = ["if active:", f"    {kernel.key}({env}, lane, lanes, {args})"]
    return lines + ["block_barrier()"]  # outside the env's branch: every thread of the block meets it


def control_step_kernel(substep: list, after: list, substeps: int, lanes: int | None = None, envs_per_block: int = 1,
                        max_registers: int | None = None):
    """The fused kernel of `substeps` × the stages `substep`, then `after`, and the arguments to launch it with
    after (first_env, end_env); `lanes`: that many threads per env, `envs_per_block` envs to a block (launched
    tiled, wp.launch_tiled with block_dim lanes × envs_per_block, dim the blocks; block stages where a block is
    one env's, else their one-thread kernels on lane 0). The kernel's source depends on `lanes` only through whether it
    is None and on `envs_per_block` only through whether it is 1: the lane count is a parameter too.
    `max_registers` caps a CUDA thread's registers (the whole step in one kernel takes all 255 it may: fewer,
    with spills, let an SM hold more warps)."""
    namespace, params, values, index = {"wp": wp, "block_barrier": block_barrier, "opaque_env": opaque_env}, [], [], {}
    whole_block = lanes is not None and envs_per_block == 1

    def argument(value, annotation) -> str:
        key = id(value) if isinstance(value, wp.array) else None
        if key is not None and key in index:
            return index[key]
        name = f"a{len(params)}"
        namespace[f"_t{len(params)}"] = annotation
        params.append(f"{name}: _t{len(params)}")
        values.append(value)
        if key is not None:
            index[key] = name
        return name

    def body(stages: list, indent: str) -> list[str]:
        lines = []
        for stage in stages:
            kernel = _kernel(stage, whole_block)
            if namespace.setdefault(kernel.key, kernel.body) is not kernel.body:
                raise TypeError(f"two stages named {kernel.key}: the fused step calls its bodies by name")
            lead = {"env": 1, "element": 2, "lane": 3, "block": 3}[kernel.threads]
            annotations = [p.annotation for p in list(inspect.signature(kernel.body.func).parameters.values())[lead:]]
            if len(annotations) != len(stage.args):
                raise TypeError(f"{kernel.key}: recorded with {len(stage.args)} arguments, its body takes {len(annotations)}")
            names = [argument(value, annotation) for value, annotation in zip(stage.args, annotations)]
            count = argument(stage.count, int) if kernel.threads == "element" else ""
            lines += [indent + line for line in _call(kernel, names, count, lanes)]
        return lines

    if lanes is None:
        statements = ["env = first_env + wp.tid()"]
    else:
        statements = ["block, thread = wp.tid()", "env = first_env + block * (wp.block_dim() // lanes) + thread // lanes",
                      "lane = thread % lanes", "active = env < end_env"]  # the last block's spare envs only meet the barriers
    statements.append(f"for substep in range({argument(substeps, int)}):")
    statements += body(substep, "    ") + body(after, "")
    source = (f"def control_step(first_env: int, end_env: int, lanes: int, {', '.join(params)}):\n"
              + "".join(f"    {s}\n" for s in statements))
    kernel = wp.kernel(generated(source, namespace, "control_step", __name__), module="unique", enable_backward=False,
                       cuda_max_registers=max_registers)
    return kernel, values

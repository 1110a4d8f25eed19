"""Stages of the simulator written once, as a function of one env's work, and launched two ways: as a kernel of
their own (a thread per env, per (env, element) or per (env, lane)), or inlined into the one fused kernel of a
control step (sim/fused.py), where an env's thread loops over the elements and takes every lane itself.

`per_env`, `per_element` and `per_lane` turn such a function into a Warp function (`kernel.body`) and a kernel
that calls it. Per element, the kernel is launched over (num_envs, count) for env-major arrays (an env's
elements on consecutive threads) or (count, num_envs) for env-minor ones (sim/model.per_env_zeros: consecutive
envs on consecutive threads, the element the same across a warp), so that a warp's load is one run of
consecutive addresses in either layout; its last argument says which. `per_env_and_block` is for a stage whose
lanes work together (barriers): it makes both kernels of one such function, a thread per env and a block per env."""

import inspect
import linecache

import warp as wp

WRAPPERS = {
    # threads: (the body's leading parameters (None: any name), the kernel's extra parameters, its statements)
    "env": (("env",), "", ("body(wp.tid(), {args})",)),
    "element": (("env", None), ", env_fastest: int", (
        "first, second = wp.tid()",
        "if env_fastest != 0:",
        "    body(second, first, {args})",
        "else:",
        "    body(first, second, {args})",
    )),
    "lane": (("env", "lane", "lanes"), "", ("env, lane = wp.tid()", "body(env, lane, {lanes}, {args})")),
    "block": (("env", "lane", "lanes"), "", ("env, lane = wp.tid()", "body(env, lane, wp.block_dim(), {args})")),
}


@wp.func_native("WP_TILE_SYNC();")
def block_barrier():
    """__syncthreads() on CUDA; on the CPU a fiber switch when the block has more than one lane, else nothing."""
    ...


def generated(source: str, namespace: dict, name: str, module: str):
    """The function `name` defined by `source` in `namespace`, as if written in `module`. Warp reads a kernel's
    source through linecache, so the source is registered there under a name of its own."""
    filename = f"<{module}.{name} generated {abs(hash(source)):x}>"
    linecache.cache[filename] = (len(source), None, source.splitlines(keepends=True), filename)
    exec(compile(source, filename, "exec"), namespace)
    function = namespace[name]
    function.__module__ = module
    return function


def _stage(f, threads: str, lanes: int = 1, module=None, name: str | None = None):
    lead, extra, statements = WRAPPERS[threads]
    parameters = list(inspect.signature(f).parameters.values())
    named = [p.name for p in parameters[:len(lead)]]
    if len(named) < len(lead) or any(want not in (None, got) for want, got in zip(lead, named)):
        raise TypeError(f"{f.__qualname__}: a per-{threads} stage's parameters start with {lead}")
    parameters = parameters[len(lead):]
    name = name or f.__name__
    f.__qualname__ = f"{name}_body"  # the Warp function's key: the kernel keeps the stage's name
    body = wp.func(f, module=module)
    namespace = {"wp": wp, "body": body, **{f"_t{i}": p.annotation for i, p in enumerate(parameters)}}
    args = ", ".join(p.name for p in parameters)
    signature = ", ".join(f"{p.name}: _t{i}" for i, p in enumerate(parameters))
    lines = [f"def {name}({signature}{extra}):"] + ["    " + s.format(args=args, lanes=lanes) for s in statements]
    wrapper = generated("\n".join(lines) + "\n", namespace, name, f.__module__)
    wrapper.__doc__ = f.__doc__
    kernel = wp.kernel(wrapper, module=module)
    kernel.body, kernel.threads = body, threads
    return kernel


def per_env(f):
    """f(env, ...): a kernel over num_envs threads."""
    return _stage(f, "env")


def per_element(f):
    """f(env, element, ...): a kernel over (num_envs, count) or (count, num_envs) threads, `env_fastest` last."""
    return _stage(f, "element")


def per_lane(lanes: int):
    """f(env, lane, lanes, ...): a kernel over (num_envs, lanes) threads, lane l taking every lanes-th item."""
    return lambda f: _stage(f, "lane", lanes)


def per_env_and_block(f):
    """f(env, lane, lanes, ...), whose lanes share an env's work and meet at block_barrier where lanes > 1: the
    per_env kernel named as f, running it as lane 0 of 1, with `.block` the kernel of a block of lanes per env
    (f's name + "_block", launched tiled: wp.launch_tiled, dim num_envs); both take the same arguments."""
    block = _stage(f, "block", module="unique", name=f"{f.__name__}_block")
    parameters = list(inspect.signature(f).parameters.values())[3:]
    namespace = {"wp": wp, "lanes_body": block.body, **{f"_t{i}": p.annotation for i, p in enumerate(parameters)}}
    signature = ", ".join(["env: int"] + [f"{p.name}: _t{i}" for i, p in enumerate(parameters)])
    args = ", ".join(p.name for p in parameters)
    source = f"def {f.__name__}({signature}):\n    lanes_body(env, 0, 1, {args})\n"
    one_lane = generated(source, namespace, f.__name__, f.__module__)
    one_lane.__doc__ = f.__doc__
    kernel = _stage(one_lane, "env")
    kernel.block = block
    return kernel

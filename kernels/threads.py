"""Which (env, element) a thread of a launch over num_envs × count takes: env-major order (an env's elements
on consecutive threads) for env-major arrays, env-fastest order (consecutive envs on consecutive threads, the
element the same across a warp) for env-minor ones (sim/model.per_env_zeros), so a warp's load is one run
of consecutive addresses in either layout."""

import warp as wp


@wp.func
def env_element(thread: int, num_envs: int, count: int, env_fastest: int):
    if env_fastest != 0:
        return thread % num_envs, thread // num_envs
    return thread // count, thread % count

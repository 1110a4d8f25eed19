"""Where a training env step's time goes, on the training env of a config: wall time per control step
of the whole `Env.step` and of the physics inside it (`Simulator.step`, one graph on CUDA, timed within the
same steps, so in the same states), and of the policy's forward pass, then every GPU kernel (ours and torch's)
over the profiled steps by total time
(torch.profiler). Actions are the rest pose at half gains plus noise of the config's action_std, so the
states are those of early training (standing up, falling, reset).

    python -m bench.step_profile --config configs/humanoid_walk.yaml --device cuda --envs 4096
"""

from __future__ import annotations

import argparse
import time

import torch

from warp_regail.config import load_config
from warp_regail.learn.networks import ActorCritic
from warp_regail.runner import make_env


def timed(function, steps: int, device: torch.device) -> float:
    """Seconds per call of `function` over `steps` calls, the device drained before and after."""
    torch.cuda.synchronize(device) if device.type == "cuda" else None
    start = time.perf_counter()
    for _ in range(steps):
        function()
    torch.cuda.synchronize(device) if device.type == "cuda" else None
    return (time.perf_counter() - start) / steps


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/humanoid_walk.yaml")
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--envs", type=int, default=4096)
    parser.add_argument("--steps", type=int, default=32, help="control steps timed per part")
    parser.add_argument("--kernels", type=int, default=30, help="rows of the kernel table")
    args = parser.parse_args(argv)

    config = load_config(args.config, [f"device={args.device}"])
    env = make_env(config, num_envs=args.envs)
    device = torch.device(env.torch_device)
    observations = env.reset()
    networks = ActorCritic(observations["policy"].shape[1], observations["critic"].shape[1], env.num_actions,
                           config.networks, config.normalizer).to(device)
    noise = config.networks.action_std
    rest = env.rest_action(0.5).expand(args.envs, -1)

    def step():
        env.step(rest + noise * torch.randn_like(rest))

    def policy():
        with torch.no_grad():
            networks.act(observations)

    for _ in range(8):  # loads modules, captures the physics graph, leaves the start poses
        step()
    physics, simulator_step = [], env.sim.step

    def timed_physics():  # the env's own calls, drained before and after: the same states as env.step's
        physics.append(timed(simulator_step, 1, device))

    env.sim.step = timed_physics
    rows = {"env.step": timed(step, args.steps, device)}
    env.sim.step = simulator_step
    rows |= {"Simulator.step (physics)": sum(physics) / len(physics), "policy forward": timed(policy, args.steps, device)}
    print(f"{args.envs} envs on {device}: ms per control step")
    for name, seconds in rows.items():
        print(f"  {name:<28}{1e3 * seconds:>9.2f}")
    print(f"  {'env.step outside physics':<28}{1e3 * (rows['env.step'] - rows['Simulator.step (physics)']):>9.2f}")

    activities = [torch.profiler.ProfilerActivity.CPU] + ([torch.profiler.ProfilerActivity.CUDA] if device.type == "cuda" else [])
    with torch.profiler.profile(activities=activities) as profile:
        for _ in range(4):
            step()
        torch.cuda.synchronize(device) if device.type == "cuda" else None
    sort = "cuda_time_total" if device.type == "cuda" else "cpu_time_total"
    print(profile.key_averages().table(sort_by=sort, row_limit=args.kernels, max_name_column_width=48))


if __name__ == "__main__":
    main()

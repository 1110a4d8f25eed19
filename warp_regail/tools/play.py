"""Running a trained policy: goal scripts for `play` (recorded to USD) and the fixed scenarios of
`eval`. Goals are held as given (no schedule), one deterministic action per control step."""

from __future__ import annotations

import math
import os

import numpy as np
import torch
import warp as wp

from ..assets.motion import Clip, joint_layout, save_bvh
from ..config import load_config
from ..errors import InputError
from ..learn.checkpoint import load_checkpoint
from ..learn.networks import ActorCritic
from ..runner import CHECKPOINT, POLICY, make_env, policy_file
from ..sim.projectiles import throw_at
from ..io.usd import Recorder
from .progress import progress_bar
from .script import read_goal_script

# Fixed evaluation scenarios: target speed (m/s), direction of motion from the starting heading, facing relative to it (deg).
SCENARIOS = {"forward": (1.2, 0.0, 0.0), "turn_left": (1.0, 90.0, 0.0), "backward": (0.8, 180.0, 180.0),
             "sideways": (0.8, 90.0, -90.0), "slow": (0.5, -45.0, 0.0), "stand": (0.0, 0.0, 0.0)}
MIN_RATIO_SPEED = 0.25  # m/s: random goals are at least this fast, a speed ratio of a near-zero target means nothing


def load_run(run_dir: str, num_envs: int, projectiles: int = 0, device: str | None = None, threads: int | None = None) -> tuple:
    """The config, an env of `num_envs` and the policy (with normalisers) of a training run (its
    checkpoint) or of a shipped policy (`train.py ship`: policy.pt), on `device` (default: the config's);
    `threads`: the fused step on that many CPU cores (env.fused, env.threads; the same steps), None: the config's."""
    config_path = os.path.join(run_dir, "config.yaml")
    checkpoint = policy_file(run_dir)
    if not os.path.exists(config_path) or checkpoint is None:
        raise InputError(f"{run_dir}: neither a training run nor a shipped policy (config.yaml and {CHECKPOINT} or {POLICY} are needed)")
    overrides = ([f"device={device}"] if device else []) + (["env.fused=true", f"env.threads={threads}"] if threads else [])
    config = load_config(config_path, overrides)
    if threads and config.device.startswith("cuda"):
        raise InputError(f"--threads {threads}: CPU only, and {run_dir} runs on {config.device}")
    env = make_env(config, num_envs=num_envs, projectiles=projectiles)
    observations = env.reset()
    actor_critic = ActorCritic(observations["policy"].shape[1], observations["critic"].shape[1], env.num_actions,
                               config.networks, config.normalizer).to(env.torch_device)
    extra = load_checkpoint(checkpoint, {"actor_critic": actor_critic}, restore_rng=False)
    env.schedule.timer.fill_(1.0e9)  # goals stay as scripted
    env.schedule.samples = extra["samples"]  # the goal curriculum where the run left it (eval's trained range)
    env.settings.episode_seconds = 1.0e9
    return config, env, actor_critic


def link_of(character, name: str) -> int:
    try:
        return character.link_index(name)
    except KeyError:
        raise InputError(f"link {name!r} is not a link of {character.name}") from None


def scripted_pull(env, pull):
    """A constant world force on a link's centre of mass (the paper's pull by the hand), or none."""
    force = np.zeros((env.sim.num_envs, env.character.num_links, 3))
    if pull is not None:
        force[:, link_of(env.character, pull["link"])] = pull["force"]
    env.sim.set_external_wrench(force)


def scripted_throw(env, throw: dict):
    """Throw the env's cube as a goal script says, aimed at the named link (default: the torso or root)."""
    character = env.character
    link = link_of(character, throw["link"] or next((link.name for link in character.links if link.name in ("torso", "chest")),
                                                  character.links[0].name))
    root = env.sim.link_transform.cpu().numpy()[0, 0].astype(np.float64)
    x, y, z, w = root[3:7]
    facing = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    throw_at(env.sim, link, facing + math.radians(throw["from_deg"]), math.radians(throw["elevation_deg"]), throw["distance"],
             throw["speed"], throw["size"], throw["mass"])


def set_goals(env, speed, direction_deg, facing_deg=None, gaze_yaw_deg: float = 0.0, gaze_pitch_deg: float = 0.0, hand=None):
    """World-frame goals for every env: motion direction and facing as headings (deg); speed, direction
    and facing are numbers or tensors of one value per env."""
    per_env = lambda value: torch.as_tensor(value, dtype=torch.float64, device=env.torch_device).expand(env.settings.num_envs)
    speed, direction = per_env(speed), torch.deg2rad(per_env(direction_deg))
    facing = direction if facing_deg is None else torch.deg2rad(per_env(facing_deg))
    yaw, pitch = facing + math.radians(gaze_yaw_deg), torch.full_like(speed, math.radians(gaze_pitch_deg))
    zero = torch.zeros_like(speed)
    values = {"velocity": torch.stack([speed * torch.cos(direction), speed * torch.sin(direction), zero], 1),
              "facing": torch.stack([torch.cos(facing), torch.sin(facing), zero], 1),
              "gaze": torch.stack([torch.cos(pitch) * torch.cos(yaw), torch.cos(pitch) * torch.sin(yaw), torch.sin(pitch)], 1),
              "hand": torch.tensor(list(hand) if hand is not None else [0.35, -0.2, 0.2], dtype=torch.float64,
                                   device=env.torch_device).expand(env.settings.num_envs, 3)}
    for name, value in values.items():
        wp.to_torch(getattr(env.features.goals, name)).copy_(value)


def play(run_dir: str, goal_script: str, seconds: float, out: str, skel: bool = False, bvh: str | None = None) -> dict:
    """Drive the policy with the goal script for `seconds` and record it to USD at `out` (`skel`: as
    UsdSkel); `bvh`: the same rollout's q as a BVH file on the character's own skeleton too."""
    if bvh is not None and not bvh.lower().endswith(".bvh"):
        raise InputError(f"BVH output {bvh} must end in .bvh")
    goals = read_goal_script(goal_script)
    throws = [goal for goal in goals if "throw" in goal]
    _, env, actor_critic = load_run(run_dir, 1, projectiles=1 if throws else 0)
    frames = int(round(seconds / env.dt))
    if frames < 1:
        raise InputError(f"--seconds {seconds} is shorter than one control step ({env.dt:.4f} s)")
    recorder = Recorder(env.character, frames, 1.0 / env.dt)
    q = np.zeros((frames, env.character.nq))
    observations, current, falls, pulling = env.observations(), {}, 0, None
    for frame in progress_bar(range(frames), desc="play", unit=" frames"):
        t = frame * env.dt
        for goal in goals:
            if goal["t"] <= t:
                current.update({k: v for k, v in goal.items() if k not in ("t", "throw")})
        set_goals(env, current.get("speed", 0.0), current.get("direction_deg", 0.0), current.get("facing_deg"),
                  current.get("gaze_yaw_deg", 0.0), current.get("gaze_pitch_deg", 0.0), current.get("hand"))
        while throws and throws[0]["t"] <= t:
            scripted_throw(env, throws.pop(0)["throw"])
        if current.get("pull") != pulling:  # the force stays in the simulator's controls until the script changes it
            pulling = current.get("pull")
            scripted_pull(env, pulling)
        observations, _, terminated, _, _ = env.step(actor_critic.mean_action(observations).clamp(-1.0, 1.0))
        falls += int(terminated.sum().item())
        cubes = {}
        if env.sim.num_projectiles:
            cubes = {"projectile_transform": env.sim.projectile_transform_array, "projectile_active": env.sim.projectile_active_array}
        recorder.record(env.sim.state.link_transform, stiffness=env.sim.control.stiffness, damping=env.sim.control.damping,
                        target_velocity=env.features.goals.velocity.numpy(), facing=env.features.goals.facing.numpy(), **cubes)
        q[frame] = env.q[0].cpu().numpy()
    size = next((goal["throw"]["size"] for goal in goals if "throw" in goal), 0.2)
    recorder.save(out, projectile_half_extent=0.5 * size, skel=skel)
    report = {"run_dir": run_dir, "out": out, "frames": frames, "seconds": frames * env.dt, "falls": falls}
    if bvh is not None:
        character = env.character
        save_bvh(Clip(character.name, joint_layout(character), 1.0 / env.dt, False, q[:, :3], q[:, 3:7], q[:, 7:]), character, bvh)
        report["bvh"] = bvh
    return report


def follow(env, actor_critic, seconds: float, speed, direction_deg, facing_deg=0.0, *, bar) -> dict:
    """One episode per env from a reference-state start with its goals held: `speed` (m/s) along
    `direction_deg` from the env's starting heading (0: straight ahead), facing `facing_deg` from that
    direction (numbers, or tensors of one value per env). An episode ends at its first fall, where the
    character stays: per env, the root's displacement until then over `seconds` along the target
    direction (Fig. 8's mean speed in the target direction) and its angle from that direction; the
    mean facing, gaze and hand errors before the fall; whether it fell and when. `bar` (tqdm) counts the steps."""
    observations, n = env.reset(), env.settings.num_envs
    env.schedule.timer.fill_(1.0e9)  # the reset drew fresh timers: goals stay as set here
    start_facing = wp.to_torch(env.features.goals.facing)  # the first goals face the start heading (goals_from_state)
    direction = torch.rad2deg(torch.atan2(start_facing[:, 1], start_facing[:, 0])).double() + direction_deg
    set_goals(env, speed, direction, direction + facing_deg)
    target = torch.stack([torch.cos(torch.deg2rad(direction)), torch.sin(torch.deg2rad(direction))], 1).float()
    start = env.q[:, 0:2].clone()
    position, alive = start.clone(), torch.ones(n, dtype=torch.bool, device=env.torch_device)
    steps, errors = torch.zeros(n, device=env.torch_device), torch.zeros(n, 3, device=env.torch_device)
    for _ in range(int(round(seconds / env.dt))):
        observations, _, terminated, _, _ = env.step(actor_critic.mean_action(observations).clamp(-1.0, 1.0))
        alive &= ~terminated  # a fallen env was reset: its new state is no part of the episode
        position = torch.where(alive[:, None], env.q[:, 0:2], position)
        state, goal = env.features.torch("goal_state"), env.features.torch("goal_local")
        facing_error = torch.rad2deg(torch.atan2(goal[:, 3], goal[:, 2]).abs())
        gaze_error = torch.rad2deg(torch.acos((state[:, 4:7] * goal[:, 4:7]).sum(1).clamp(-1.0, 1.0)))
        reach_error = (state[:, 7:10] - goal[:, 7:10]).norm(dim=1)
        errors += torch.stack([facing_error, gaze_error, reach_error], 1) * alive[:, None]
        steps += alive
        bar.update()
    displacement = position - start
    along = (displacement * target).sum(1)
    across = target[:, 0] * displacement[:, 1] - target[:, 1] * displacement[:, 0]
    return {"along_m_s": along / seconds, "drift_m_s": displacement.norm(dim=1) / seconds,
            "direction_error_deg": torch.rad2deg(torch.atan2(across, along).abs()), "fell": ~alive, "seconds": steps * env.dt,
            "facing_error_deg": errors[:, 0] / steps.clamp(min=1), "gaze_error_deg": errors[:, 1] / steps.clamp(min=1),
            "reach_error_m": errors[:, 2] / steps.clamp(min=1)}


def summary(result: dict, speed) -> dict:
    """Means over envs of `follow`'s result: speed along the target direction over the target speed
    (the drift speed when the target is to stand), direction error, the fraction of episodes that fell."""
    speed = torch.as_tensor(speed, dtype=torch.float32)
    moving = {"speed_ratio": (result["along_m_s"] / speed).mean().item(), "direction_error_deg": result["direction_error_deg"].mean().item()}
    report = moving if bool((speed > 0).all()) else {"drift_m_s": result["drift_m_s"].mean().item()}
    report.update({"fall_fraction": result["fell"].float().mean().item(), "mean_episode_s": result["seconds"].mean().item()})
    report.update({name: result[name].mean().item() for name in ("facing_error_deg", "gaze_error_deg", "reach_error_m")})
    return report


def evaluate(run_dir: str, num_envs: int = 16, seconds: float = 10.0, speed: float | None = None, direction_deg: float | None = None,
             seed: int = 0, threads: int | None = None, device: str | None = None) -> dict:
    """The paper's Fig. 8 measure over `seconds`-long episodes with the policy's mean action: goal speeds
    drawn in the range the run trained on at its last checkpoint (its goal curriculum; from
    MIN_RATIO_SPEED up) and directions within its turn range about each env's starting heading; or
    one fixed goal (`speed`, `direction_deg`, default 0). Without a fixed goal the fixed SCENARIOS follow. `device`:
    where (default: the run's config's)."""
    if num_envs < 1 or seconds <= 0:
        raise InputError(f"--envs and --seconds must be positive, got {num_envs} and {seconds}")
    if speed is None and direction_deg is not None:
        raise InputError("--direction-deg needs --speed (a fixed goal is a speed and a direction)")
    if speed is not None and speed < 0:
        raise InputError(f"--speed must be >= 0 m/s, got {speed}")
    _, env, actor_critic = load_run(run_dir, num_envs, device=device, threads=threads)
    report = {"run_dir": run_dir, "envs": num_envs, "seconds": seconds}
    episodes = 1 if speed is not None else 1 + len(SCENARIOS)  # one follow() each
    with progress_bar(total=episodes * int(round(seconds / env.dt)), desc="eval", unit=" steps") as bar:
        if speed is not None:
            direction_deg = direction_deg or 0.0
            report["goal"] = {"speed_m_s": speed, "direction_deg": direction_deg,
                              **summary(follow(env, actor_critic, seconds, speed, direction_deg, bar=bar), speed)}
            return report
        (low, high), turn = env.schedule.current_ranges()
        low = max(low, MIN_RATIO_SPEED)
        generator = torch.Generator(device=env.torch_device).manual_seed(seed)
        uniform = lambda a, b: a + (b - a) * torch.rand(num_envs, generator=generator, device=env.torch_device, dtype=torch.float64)
        speeds, directions = uniform(low, max(low, high)), uniform(-math.degrees(turn), math.degrees(turn))
        bar.set_postfix_str("goals")
        report["goals"] = {"speed_m_s": [round(low, 3), round(max(low, high), 3)], "turn_deg": round(math.degrees(turn), 1),
                           **summary(follow(env, actor_critic, seconds, speeds, directions, bar=bar), speeds)}
        report["scenarios"] = {}
        for name, (speed, direction, facing) in SCENARIOS.items():
            bar.set_postfix_str(name)
            report["scenarios"][name] = summary(follow(env, actor_critic, seconds, speed, direction, facing, bar=bar), speed)
    return report

#!/usr/bin/env python3
"""warp-regail command line: thin; it parses, calls warp_regail, and prints.

Every command takes --json to print one JSON object as the last line. Bad input (a malformed
character or clip file, an unknown name) ends in a one-line error and exit status 1.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys


def character_report(character) -> dict:
    return {
        "character": character.name,
        "file": character.path,
        "links": character.num_links,
        "joints": len(character.joints),
        "dofs": character.num_dofs,
        "nq": character.nq,
        "nv": character.nv,
        "mass_kg": round(character.total_mass, 4),
        "feet": [character.links[i].name for i in character.feet],
        "hands": [character.links[i].name for i in character.hands],
        "head": character.links[character.head].name if character.head >= 0 else None,
    }


def read_joint_map(path):
    if path is None:
        return None
    from warp_regail.errors import InputError

    try:
        with open(path) as f:
            return json.load(f)
    except json.JSONDecodeError as error:
        raise InputError(f"{path}:{error.lineno}: joint map is not valid JSON ({error.msg})") from None


def clip_options(args):
    from warp_regail.assets.motion import ClipOptions

    return ClipOptions(strict=False, warnings_fatal=args.strict, blend_seams=not args.no_blend,
                       stance_height_m=args.stance_height, stance_speed_m_s=args.stance_speed, ground=args.ground)


def load_clip_of(args, character, path):
    from warp_regail.assets import motion

    return motion.load_any_clip(path, character, args.format, read_joint_map(args.joint_map), clip_options(args),
                                skeleton=args.skeleton, units_m=args.units, up=args.up, forward=args.forward, loop=args.loop)


def command_clip(args) -> dict:
    from warp_regail import load_character
    from warp_regail.assets import motion

    character = load_character(args.character)
    path = args.clip or motion.bundled_clip_path(character)
    if path is None:  # a character file of one's own and no clip: report the character
        return character_report(character)
    kind = args.format or motion.clip_format(path)
    clip = load_clip_of(args, character, path)
    report = {"clip": path, "format": kind}
    report.update(motion.summary(clip, character))
    report["passed"] = report["valid"] and not (args.strict and report["warnings"])
    return report


def command_export(args) -> dict:
    from warp_regail import load_character
    from warp_regail.assets import motion
    from warp_regail.io.usd import export_clip

    character = load_character(args.character)
    path = args.clip or motion.bundled_clip_path(character)
    if path is None:
        raise _input_error(f"character {args.character} has no bundled clip: give --clip FILE")
    clip = load_clip_of(args, character, path)
    export_clip(character, clip.q(), clip.fps, args.out, skel=args.skel)
    return {"character": character.name, "clip": path, "out": args.out, "frames": clip.num_frames, "fps": clip.fps}


def command_convert(args) -> dict:
    from warp_regail.tools.convert import convert

    return convert(args.character, args.out, args.kp_max, args.kd_max, args.torque_max, args.springs_as_servos,
                   args.feet, args.hands, args.head, args.device)


CONFIG_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "configs")


def config_path(character: str, task: str, device: str) -> str:
    """configs/<character>_<task>.yaml, or its _cpu variant (the short CPU recipe) on the CPU."""
    base = os.path.join(CONFIG_DIR, f"{character}_{task}")
    if device == "cpu" and os.path.exists(base + "_cpu.yaml"):
        return base + "_cpu.yaml"
    if not os.path.exists(base + ".yaml"):
        known = sorted(f[:-5] for f in os.listdir(CONFIG_DIR) if f.endswith(".yaml") and not f.endswith("_cpu.yaml"))
        raise _input_error(f"no config for character '{character}' and task '{task}' (known: {', '.join(known)}; or --config FILE)")
    return base + ".yaml"


def command_train(args) -> dict:
    import signal

    import torch

    from warp_regail.config import load_config
    from warp_regail.runner import CHECKPOINT, Runner

    if args.resume:
        run_dir = args.resume
        path = os.path.join(run_dir, "config.yaml")
        if not os.path.exists(path) or not os.path.exists(os.path.join(run_dir, CHECKPOINT)):
            raise _input_error(f"{run_dir}: nothing to resume (config.yaml and {CHECKPOINT} are needed)")
        config = load_config(path, args.overrides)
    else:
        overrides = list(args.overrides) + [f"device={args.device}"]
        preset = args.character
        if args.character.endswith(".xml") or os.path.sep in args.character:  # a file of one's own: the humanoid recipe
            preset = "humanoid"
            overrides.append(f"character={args.character}")
        if args.clip is not None:
            overrides.append(f"clip={args.clip}")
        if args.envs is not None:
            overrides.append(f"env.num_envs={args.envs}")
        config = load_config(args.config or config_path(preset, args.task, args.device), overrides)
        run_dir = args.run_dir or os.path.join("runs", f"{os.path.splitext(os.path.basename(config.character))[0]}_{config.task.name}")
    if config.device == "cpu":
        torch.set_num_threads(max(1, min(4, os.cpu_count() or 1)))
    runner = Runner(config, run_dir)
    if args.resume:
        runner.load(os.path.join(run_dir, CHECKPOINT))
    max_samples = args.max_samples or config.train.max_samples
    stop = {"now": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))  # finish the iteration, save, exit cleanly
    runner.train(max_samples, progress=lambda r, s: progress_line(r, s, max_samples), stop=lambda: stop["now"])
    print(file=sys.stderr)
    report = {"run_dir": run_dir, "iterations": runner.iteration, "samples": runner.samples,
              "checkpoint": os.path.join(run_dir, CHECKPOINT), "interrupted": stop["now"]}
    if not stop["now"] and not args.no_usd:
        from warp_regail.tools.play import play

        goals = os.path.join(CONFIG_DIR, "goals_demo.json")
        report["usd"] = play(run_dir, goals, 10.0, os.path.join(run_dir, "rollout.usd"))["out"]
    return report


def progress_line(runner, statistics: dict, max_samples: int):
    done = min(runner.samples / max_samples, 1.0)
    bar = "#" * int(30 * done) + "-" * (30 - int(30 * done))
    print(f"\r[{bar}] {runner.samples}/{max_samples} samples  {statistics['samples_per_s']:.0f} samples/s  "
          f"r_D {statistics['disc_reward']:.3f}  r_v {statistics['r_v']:.3f}  episode {statistics['episode_seconds']:.2f} s  "
          f"falls {statistics['fall_rate']:.2f}  KL {statistics['ppo/approx_kl']:.3f}  "
          f"disc acc {0.5 * (statistics['gail/agent_accuracy'] + statistics['gail/expert_accuracy']):.2f}",
          end="", file=sys.stderr, flush=True)


def command_play(args) -> dict:
    from warp_regail.tools.play import play

    if args.seconds <= 0:
        raise _input_error(f"--seconds must be positive, got {args.seconds}")
    return play(args.run_dir, args.goals, args.seconds, args.out, skel=args.skel, bvh=args.bvh)


def command_export_policy(args) -> dict:
    from warp_regail.tools.policy_export import export_policy

    return export_policy(args.run_dir, args.out)


def command_blender(args) -> dict:
    from warp_regail.tools.dcc import to_blender

    return to_blender(args.usd, args.out)


def command_render(args) -> dict:
    from warp_regail.tools.dcc import render

    return render(args.usd, args.out, size=args.size, every=args.every, max_frames=args.frames, start=args.start,
                  samples=args.samples)


def command_eval(args) -> dict:
    from warp_regail.tools.play import evaluate

    return evaluate(args.run_dir, args.envs, args.seconds, args.speed, args.direction_deg)


def command_plot(args) -> dict:
    from warp_regail.tools.plot import plot

    return plot(args.run_dir, args.out)


def command_ship(args) -> dict:
    from warp_regail.tools.ship import ship

    return ship(args.run_dir, args.out)


def command_stress(args) -> dict:
    from warp_regail.tools.stress import stress

    if args.envs < 1 or args.steps < 1:
        raise _input_error(f"--envs and --steps must be positive, got {args.envs} and {args.steps}")
    solver = {}
    if args.pgs_iterations is not None:
        if args.pgs_iterations < 1:
            raise _input_error(f"--pgs-iterations must be positive, got {args.pgs_iterations}")
        solver["pgs_iterations"] = args.pgs_iterations
    return stress(args.character, args.envs, args.steps, args.terrain, args.device, projectiles=args.projectiles, **solver)


def command_validate(args) -> dict:
    from warp_regail.tools.validate import validate

    if args.states < 1:
        raise _input_error(f"--states must be at least 1, got {args.states}")
    return validate(args.character, states=args.states, device=args.device, seed=args.seed)


def command_bench(args) -> dict:
    from warp_regail.tools.bench import bench_physics, profile_table

    if any(n < 1 for n in args.envs):
        raise _input_error(f"--envs must be positive, got {args.envs}")
    if args.block_dim is not None and not 1 <= args.block_dim <= 1024:
        raise _input_error(f"--block-dim must be in [1, 1024], got {args.block_dim}")
    runs = [bench_physics(args.character, args.device, envs, args.seconds, contacts=args.contacts or args.state == "fallen",
                          terrain=args.terrain, block_dim=args.block_dim, state=args.state, profile=args.profile) for envs in args.envs]
    for run in runs if args.profile else ():  # the table first; the profile stays in the report only for --json
        print(f"{run['envs']} envs, {run['state']}:\n{profile_table(run['profile'] if args.json else run.pop('profile'))}")
    return {"benchmark": args.what, "runs": {str(run["envs"]): run for run in runs}}


def _input_error(message):
    from warp_regail.errors import InputError

    return InputError(message)


def print_report(report: dict, as_json: bool):
    if as_json:
        print(json.dumps(report, default=_json_default))
        return
    for key, value in report.items():
        if isinstance(value, (dict, list)) and not value:
            print(f"{key:>26}: none")
        elif isinstance(value, list) and all(isinstance(v, str) for v in value):  # changes, warnings, notes: one a line
            print(f"{key:>26}:")
            for text in value:
                print(f"{'':>28}{text}")
        elif isinstance(value, dict) and all(isinstance(v, str) for v in value.values()):  # reasons: one a line
            print(f"{key:>26}:")
            for name, text in value.items():
                print(f"{'':>28}{name}: {text}")
        elif isinstance(value, dict) and all(isinstance(v, dict) for v in value.values()):
            print(f"{key:>26}:")
            for name, fields in value.items():
                print(f"{'':>28}{name}: " + ", ".join(f"{k} {_short(v)}" for k, v in fields.items()))
        elif isinstance(value, dict):
            print(f"{key:>26}: " + ", ".join(f"{k} {_short(v)}" for k, v in value.items()))
        else:
            print(f"{key:>26}: {_short(value)}")


def _short(value):
    return float(f"{value:.4g}") if isinstance(value, float) else value


def _json_default(value):
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    raise TypeError(f"cannot serialise {type(value).__name__}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="train.py", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def clip_source(command, required_character=True):
        command.add_argument("--character", required=required_character, help="bundled character name or MJCF file")
        command.add_argument("--clip", help="clip file: ours, DeepMimic, BVH or AMP .npy (default: the character's bundled walk)")
        command.add_argument("--format", choices=["native", "deepmimic", "bvh", "amp"], help="clip format (default: from the content)")
        command.add_argument("--joint-map", help="JSON file mapping the clip's joint names to ours (DeepMimic, BVH, AMP)")
        command.add_argument("--skeleton", help="DeepMimic: the clip's character file (default: the humanoid3d layout)")
        command.add_argument("--units", type=float, default=0.01, help="BVH: metres per file unit (default 0.01, centimetres)")
        command.add_argument("--up", default="y", help="BVH: the file's up axis, e.g. y, z, -z (default y)")
        command.add_argument("--forward", default="z", help="BVH: the axis its character faces at rest (default z)")
        command.add_argument("--loop", action="store_true", help="BVH, AMP: the frames are one open cycle")
        command.add_argument("--ground", choices=["lowest", "feet", "none"], default="lowest",
                             help="imports: z = 0 at the clip's lowest foot point (default), at the lower foot in "
                                  "every frame (feet: a walk's mocap feet that hover or dig in), or the file's heights")
        command.add_argument("--no-blend", action="store_true", help="imports: keep a loop's seam as the file has it")
        command.add_argument("--stance-height", type=float, help="stance check: foot height in m (default: 0.02 scaled with speed)")
        command.add_argument("--stance-speed", type=float, help="stance check: foot speed in m/s (default: 0.1 scaled with speed, fps)")
        command.add_argument("--strict", action="store_true", help="warnings (seam, stance, alternation) fail too")
        command.add_argument("--json", action="store_true", help="print one JSON object as the last line")

    clip = commands.add_parser("clip", help="load and validate a reference clip, print its summary")
    clip_source(clip)
    clip.set_defaults(run=command_clip, failed=lambda report: report.get("passed") is False)

    export = commands.add_parser("export", help="write a reference clip as a USD file")
    clip_source(export)
    export.add_argument("--out", required=True, help="output .usd (binary) or .usda file")
    export.add_argument("--skel", action="store_true", help="a UsdSkel skeleton and animation (for retargeting) instead of one Xform per link")
    export.set_defaults(run=command_export)
    train = commands.add_parser("train", help="train a policy with PPO + GAIL (default: a short humanoid walk on the CPU)")
    train.add_argument("--character", default="humanoid",
                       help="bundled character name (default humanoid), or an MJCF file (trained with the humanoid recipe)")
    train.add_argument("--clip", help="reference clip: ours, DeepMimic, BVH or AMP .npy (default: the bundled walk)")
    train.add_argument("--task", default="walk", help="task preset: configs/<character>_<task>.yaml (default walk)")
    train.add_argument("--envs", type=int, help="number of parallel envs (config: env.num_envs)")
    train.add_argument("--device", default="cpu", choices=["cpu", "cuda"], help="simulation and learner device")
    train.add_argument("--max-samples", type=int, help="stop after this many env steps (config: train.max_samples)")
    train.add_argument("--run-dir", help="where checkpoints, TensorBoard events and the config go (default runs/<character>_<task>)")
    train.add_argument("--config", help="a config YAML instead of the preset")
    train.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its checkpoint")
    train.add_argument("--no-usd", action="store_true", help="skip the final rollout's USD file")
    train.add_argument("overrides", nargs="*", metavar="key=value", help="config overrides, e.g. ppo.learning_rate=1e-4")
    train.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    train.set_defaults(run=command_train)

    play = commands.add_parser("play", help="drive a trained policy with a goal script and record it to USD")
    play.add_argument("--run-dir", required=True, help="a training run or a shipped policy (train.py ship)")
    play.add_argument("--goals", required=True, help="JSON or YAML list of timed goals, e.g. [{\"t\": 0, \"speed\": 1.0}]")
    play.add_argument("--seconds", type=float, default=10.0)
    play.add_argument("--out", required=True, help="output .usd or .usda")
    play.add_argument("--skel", action="store_true", help="a UsdSkel skeleton and animation (for retargeting) instead of one Xform per link")
    play.add_argument("--bvh", help="also write the rollout as BVH on the character's own skeleton (y up, cm)")
    play.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    play.set_defaults(run=command_play)

    export_policy = commands.add_parser("export-policy", help="write a trained policy with its normaliser and action mapping as ONNX")
    export_policy.add_argument("--run-dir", required=True, help="a training run or a shipped policy (train.py ship)")
    export_policy.add_argument("--out", required=True, help="output .onnx (docs/policy-onnx.md)")
    export_policy.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    export_policy.set_defaults(run=command_export_policy)

    blender = commands.add_parser("blender", help="a .blend of a USD file: stage frame rate and range, ground, sun, following camera")
    blender.add_argument("usd", help="a USD file of export or play")
    blender.add_argument("--out", help="output .blend (default: beside the USD file)")
    blender.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    blender.set_defaults(run=command_blender)

    preview = commands.add_parser("render", help="a preview of a USD file (Blender's Cycles on the CPU) as .png, .gif or .mp4")
    preview.add_argument("usd", help="a USD file of export or play")
    preview.add_argument("--out", required=True, help="output .png (one frame), .gif or .mp4")
    preview.add_argument("--size", type=int, nargs=2, default=[320, 240], metavar=("WIDTH", "HEIGHT"))
    preview.add_argument("--every", type=int, default=1, help="render every N-th frame (default 1)")
    preview.add_argument("--frames", type=int, help="at most this many frames (default: to the end)")
    preview.add_argument("--start", type=int, help="first frame (default: the stage's start)")
    preview.add_argument("--samples", type=int, default=16, help="Cycles samples per pixel (default 16)")
    preview.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    preview.set_defaults(run=command_render)

    evaluation = commands.add_parser("eval", help="measure a trained policy: speed ratio (Fig. 8), direction error, falls")
    evaluation.add_argument("--run-dir", required=True, help="a training run or a shipped policy (train.py ship)")
    evaluation.add_argument("--envs", type=int, default=16)
    evaluation.add_argument("--seconds", type=float, default=10.0, help="episode length (default 10)")
    evaluation.add_argument("--speed", type=float, help="one fixed goal speed (m/s) instead of random goals and the scenarios")
    evaluation.add_argument("--direction-deg", type=float, help="the fixed goal's direction from the starting heading (default 0)")
    evaluation.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    evaluation.set_defaults(run=command_eval)

    plot = commands.add_parser("plot", help="draw a run's learning curves (metrics.jsonl) against samples")
    plot.add_argument("--run-dir", required=True)
    plot.add_argument("--out", required=True, help="output image, e.g. curves.png")
    plot.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    plot.set_defaults(run=command_plot)

    shipping = commands.add_parser("ship", help="write a run's policy, normalisers and config as a small directory for play and eval")
    shipping.add_argument("--run-dir", required=True, help="the training run (its checkpoint.pt and config.yaml)")
    shipping.add_argument("--out", required=True, help="the directory to write, e.g. pretrained/humanoid_walk")
    shipping.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    shipping.set_defaults(run=command_ship)

    validate = commands.add_parser("validate", help="compare our FK, H, C and accelerations with MuJoCo on a character")
    validate.add_argument("--character", required=True, help="bundled character name or MJCF file")
    validate.add_argument("--states", type=int, default=8, help="random non-zero states to compare (default 8)")
    validate.add_argument("--device", default=None, help="cpu or cuda (default: Warp's default device)")
    validate.add_argument("--seed", type=int, default=0)
    validate.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    validate.set_defaults(run=command_validate, failed=lambda report: not report["passed"])

    conversion = commands.add_parser("convert", help="write a public MJCF in our subset (both our loader and MuJoCo load it)")
    conversion.add_argument("--character", required=True, help="the MJCF file to convert")
    conversion.add_argument("--out", required=True, help="the MJCF file to write")
    conversion.add_argument("--kp-max", type=float, help="servo stiffness max (N·m/rad) of DOFs the file gives no position servo")
    conversion.add_argument("--kd-max", type=float, help="servo damping max (N·m·s/rad) of those DOFs")
    conversion.add_argument("--torque-max", type=float, help="torque limit (N·m) of DOFs the file gives none")
    conversion.add_argument("--springs-as-servos", action="store_true",
                            help="joint stiffness/damping are PD gains (Isaac Gym files): make them servo maxima, not springs")
    conversion.add_argument("--feet", nargs="+", help="foot links (default: inferred from the rest pose)")
    conversion.add_argument("--hands", nargs="+", help="hand links (default: inferred)")
    conversion.add_argument("--head", help="head link (default: inferred)")
    conversion.add_argument("--device", default=None, help="cpu or cuda (the rest-overlap check)")
    conversion.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    conversion.set_defaults(run=command_convert)

    stress_test = commands.add_parser("stress", help="random targets and gains on a character: NaN envs, penetration, joint and torque limits")
    stress_test.add_argument("--character", required=True, help="bundled character name or MJCF file")
    stress_test.add_argument("--envs", type=int, default=32)
    stress_test.add_argument("--steps", type=int, default=300, help="control steps (30 Hz)")
    stress_test.add_argument("--terrain", choices=["flat", "perlin"], default="flat")
    stress_test.add_argument("--projectiles", action="store_true", help="throw a cube at a random link of every env each second")
    stress_test.add_argument("--pgs-iterations", type=int, default=None, help="constraint solver sweeps per solve (default: the simulator's)")
    stress_test.add_argument("--device", default=None, help="cpu or cuda")
    stress_test.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    stress_test.set_defaults(run=command_stress)

    bench = commands.add_parser("bench", help="benchmarks (see bench/)")
    bench.add_argument("what", choices=["physics"], help="what to measure")
    bench.add_argument("--character", default="humanoid", help="bundled character name or MJCF file")
    bench.add_argument("--device", default=None, help="cpu or cuda")
    bench.add_argument("--envs", type=int, nargs="+", default=[64], help="numbers of envs to run")
    bench.add_argument("--seconds", type=float, default=2.0, help="timed seconds per run")
    bench.add_argument("--contacts", action="store_true", help="standing on the ground, with contacts and self-collision")
    bench.add_argument("--terrain", choices=["flat", "perlin"], default="flat", help="ground for --contacts")
    bench.add_argument("--block-dim", type=int, default=None, help="threads per block of the simulator's launches (default: 32 on CUDA)")
    bench.add_argument("--state", choices=["standing", "fallen"], default="standing",
                       help="fallen: lying on the ground after a ragdoll fall (implies --contacts)")
    bench.add_argument("--profile", action="store_true", help="time per pipeline stage (a table, and 'profile' in --json)")
    bench.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    bench.set_defaults(run=command_bench)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    import warp as wp

    from warp_regail.errors import USER_ERRORS

    wp.config.log_level = wp.LOG_WARNING

    try:
        report = args.run(args)
    except USER_ERRORS as error:
        print(f"train.py {args.command}: error: {error}", file=sys.stderr)
        if getattr(args, "json", False):  # the problems as data: a file's every problem, one string each
            print(json.dumps({"error": str(error).splitlines()[0], "problems": getattr(error, "problems", [str(error)])}))
        return 1
    print_report(report, args.json)
    return 1 if getattr(args, "failed", lambda report: False)(report) else 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""warp-regail command line: thin; it parses, calls warp_regail, and prints.

Every command takes --json to print one JSON object as the last line. Bad input ends in one line
`train.py COMMAND: error: ...` on stderr (a character file's several problems: then one line each;
`{"error": ..., "problems": [...]}` as the last stdout line with --json), before anything is
written: exit status 2 for a flag argparse rejects alone (type, range, choice),
1 for everything else (files, paths, the device, goal scripts, checkpoints). The checks of paths,
the device and goal scripts (warp_regail/tools/arguments.py, with the parser) run before torch or warp
are imported.
"""

from __future__ import annotations

import json
import math
import os
import sys

from warp_regail.tools.arguments import CHECKPOINT, CONFIG_DIR, UsageError, input_error, own_character
from warp_regail.tools.arguments import build_parser as _build_parser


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
        raise input_error(f"character {args.character} has no bundled clip: give --clip FILE")
    clip = load_clip_of(args, character, path)
    failed = (clip.report or motion.validate(clip, character)).errors()
    if failed:  # written all the same (to look at it), but said first
        print(f"train.py export: warning: {path} fails validation: " + "; ".join(f"{check.name}: {check.message}" for check in failed),
              file=sys.stderr)
    export_clip(character, clip.q(), clip.fps, args.out, skel=args.skel)
    return {"character": character.name, "clip": path, "out": args.out, "frames": clip.num_frames, "fps": clip.fps}


def command_convert(args) -> dict:
    from warp_regail.tools.convert import convert

    return convert(args.character, args.out, args.kp_max, args.kd_max, args.torque_max, args.springs_as_servos,
                   args.feet, args.hands, args.head, args.device)


def say(command: str, message: str):
    """A start-up step on stderr, so that the first minute (imports, kernels, envs) is not silent."""
    print(f"train.py {command}: {message}", file=sys.stderr, flush=True)


def command_train(args) -> dict:
    import signal

    say("train", "loading torch and warp")
    import torch

    from warp_regail.config import load_config
    from warp_regail.errors import RunStopped
    from warp_regail.learn import distributed
    from warp_regail.runner import Runner, last_checkpoint, rank_share, train_run
    from warp_regail.tools.progress import progress_bar

    budget = [] if args.max_samples is None else [f"train.max_samples={args.max_samples}"]  # saved in config.yaml: a resume keeps it
    if args.resume:
        run_dir = args.resume
        config = load_config(os.path.join(run_dir, "config.yaml"), list(args.overrides) + budget)
    else:
        overrides = list(args.overrides) + budget + [f"device={args.device}"]
        if own_character(args.character):
            overrides.append(f"character={args.character}")
        if args.clip is not None:
            overrides.append(f"clip={args.clip}")
        if args.envs is not None:
            overrides.append(f"env.num_envs={args.envs}")
        if args.init is not None:
            overrides.append(f"train.init={args.init}")
        config = load_config(args.config, overrides)
        run_dir = args.run_dir or os.path.join("runs", f"{os.path.splitext(os.path.basename(config.character))[0]}_{config.task.name}")
    for name in ("env.num_envs", "train.rollout_steps", "train.max_samples", "train.checkpoint_every"):  # counts an override may set
        value = getattr(getattr(config, name.split(".")[0]), name.split(".")[1])
        if value < 1:
            raise input_error(f"config {name} must be at least 1, got {value}")
    say("train", f"building {config.env.num_envs} envs of {os.path.basename(config.character)} on {config.device} "
                 "(Warp compiles its kernels on a first run, about a minute, then reuses its cache)")
    if args.nproc > 1 and not distributed.launched():  # start the ranks: each runs this command as one of them
        if config.device == "cuda" and args.nproc > torch.cuda.device_count():
            raise input_error(f"--nproc {args.nproc} puts a rank on each GPU, but this machine has {torch.cuda.device_count()}")
        rank_share(config, args.nproc)  # a config that does not split fails here once, not on every rank
        try:
            interrupted = distributed.launch(args.nproc, os.path.abspath(__file__), sys.argv[1:])
        except RunStopped as error:
            print(file=sys.stderr)  # ends rank 0's progress line
            raise RunStopped(f"{error}; {last_checkpoint(run_dir)}") from None
        if interrupted:  # Ctrl-C, as in one process: not an error
            print(f"train.py train: stopped by {interrupted}; {last_checkpoint(run_dir)}", file=sys.stderr)
        return None  # rank 0 reported
    distributed.init(config.device)
    if config.device == "cpu" and "OMP_NUM_THREADS" not in os.environ:  # the ranks of this machine share its cores;
        # a user's OMP_NUM_THREADS wins: runs side by side each given more threads spin in OpenMP (measured 30x slower)
        torch.set_num_threads(max(1, min(4, (os.cpu_count() or 1) // distributed.local_world_size())))
    runner = Runner(config, run_dir)
    if args.resume:
        runner.load(os.path.join(run_dir, CHECKPOINT))
        say("train", f"resumed {run_dir} at {runner.samples} samples (iteration {runner.iteration})")
    elif config.train.init:
        runner.start_from(config.train.init)
        say("train", f"the policy, critic and normalisers start as {config.train.init}'s")
    max_samples = config.train.max_samples
    stop = {"now": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))  # finish the iteration, save, exit cleanly
    if runner.samples < max_samples and runner.rank == 0:
        say("train", f"training to {max_samples} samples; the first iteration also compiles the step's kernels")
    # elapsed, ETA and samples/s from tqdm; smoothing=0.1 makes the rate a moving average over ~10 iterations
    with progress_bar(total=max_samples, initial=min(runner.samples, max_samples), desc="training", unit=" samples",
                      smoothing=0.1, disable=runner.rank > 0) as bar:
        def progress(runner, statistics):
            disc_accuracy = 0.5 * (statistics["gail/agent_accuracy"] + statistics["gail/expert_accuracy"])
            bar.set_postfix_str(f"r_D {statistics['disc_reward']:.3f}, r_v {statistics['r_v']:.3f}, "
                                f"episode {statistics['episode_seconds']:.2f} s, falls {statistics['fall_rate']:.2f}, "
                                f"KL {statistics['ppo/approx_kl']:.3f}, disc acc {disc_accuracy:.2f}", refresh=False)
            bar.update(min(runner.samples, max_samples) - bar.n)

        def on_stage(index, runner):
            if runner.rank == 0:
                bar.write(f"train.py train: stage {index + 1} at {runner.samples} samples: "
                          + " ".join(runner.config.stages[index].overrides), file=sys.stderr)

        runner = train_run(runner, progress=None if runner.rank else progress, stop=lambda: stop["now"], on_stage=on_stage)
    distributed.finish()
    if runner.rank:
        return None  # rank 0 reports
    interrupted = runner.samples < max_samples  # Ctrl-C on any rank stops every rank before the budget
    report = {"run_dir": run_dir, "iterations": runner.iteration, "samples": runner.samples,
              "checkpoint": os.path.join(run_dir, CHECKPOINT), "interrupted": interrupted}
    if not interrupted and not args.no_usd:
        from warp_regail.tools.play import play

        goals = os.path.join(CONFIG_DIR, "goals_demo.json")
        say("train", f"recording a 10 s rollout of the policy to {os.path.join(run_dir, 'rollout.usd')}")
        report["usd"] = play(run_dir, goals, 10.0, os.path.join(run_dir, "rollout.usd"))["out"]
    return report


def command_play(args) -> dict:
    from warp_regail.tools.play import play

    say("play", f"loading the policy of {args.run_dir} and building its env")
    return play(args.run_dir, args.goals, args.seconds, args.out, skel=args.skel, bvh=args.bvh)


def command_export_policy(args) -> dict:
    from warp_regail.tools.policy_export import export_policy

    return export_policy(args.run_dir, args.out)


def command_blender(args) -> dict:
    from warp_regail.tools.dcc import to_blender

    say("blender", f"importing {args.usd} into Blender (its own python, .venv-blender)")
    return to_blender(args.usd, args.out)


def command_render(args) -> dict:
    from warp_regail.tools.dcc import render

    say("render", f"rendering {args.usd} with Blender's Cycles on the CPU")
    return render(args.usd, args.out, size=args.size, every=args.every, max_frames=args.frames, start=args.start,
                  samples=args.samples)


def command_eval(args) -> dict:
    from warp_regail.tools.play import evaluate

    say("eval", f"loading the policy of {args.run_dir} and building {args.envs} envs")
    return evaluate(args.run_dir, args.envs, args.seconds, args.speed, args.direction_deg, threads=args.threads,
                    device=args.device)


def command_plot(args) -> dict:
    from warp_regail.tools.plot import plot

    return plot(args.run_dir, args.out, args.smooth)


def command_ship(args) -> dict:
    from warp_regail.tools.ship import ship

    say("ship", f"loading the run in {args.run_dir}")
    return ship(args.run_dir, args.out)


def command_stress(args) -> dict:
    from warp_regail.tools.stress import stress

    solver = {} if args.pgs_iterations is None else {"pgs_iterations": args.pgs_iterations}
    return stress(args.character, args.envs, args.steps, args.terrain, args.device, projectiles=args.projectiles,
                  physics_hz=args.physics_hz, fused=args.fused, **solver)


def command_validate(args) -> dict:
    from warp_regail.tools.validate import validate

    return validate(args.character, states=args.states, device=args.device, seed=args.seed)


def command_bench(args) -> dict:
    from warp_regail.tools.bench import bench_physics, profile_table

    runs = [bench_physics(args.character, args.device, envs, args.seconds, contacts=args.contacts or args.state == "fallen",
                          terrain=args.terrain, block_dim=args.block_dim, state=args.state, profile=args.profile, pgs=args.pgs,
                          env_minor=args.env_minor, fused=args.fused,
                          threads=args.threads, lanes=args.lanes, max_registers=args.max_registers)
            for envs in args.envs]
    for run in runs if args.profile else ():  # the table first; the profile stays in the report only for --json
        print(f"{run['envs']} envs, {run['state']}:\n{profile_table(run['profile'] if args.json else run.pop('profile'))}")
    return {"benchmark": args.what, "runs": {str(run["envs"]): run for run in runs}}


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
                if set(fields) == {"ok", "severity", "message"}:  # a clip check: its verdict, then why
                    verdict = "ok" if fields["ok"] else "FAILS" if fields["severity"] == "error" else "warning"
                    print(f"{'':>28}{name}: {verdict}: {fields['message']}")
                else:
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


def build_parser():
    return _build_parser(__doc__.splitlines()[0], {
        "clip": command_clip, "export": command_export, "train": command_train, "play": command_play,
        "export-policy": command_export_policy, "blender": command_blender, "render": command_render, "eval": command_eval,
        "plot": command_plot, "ship": command_ship, "validate": command_validate, "convert": command_convert,
        "stress": command_stress, "bench": command_bench})


def fail(prog: str, error: Exception, as_json: bool, status: int) -> int:
    """One line on stderr; a file's several problems (CharacterError) a summary line, then one line each."""
    problems = getattr(error, "problems", None) or []
    text = str(error).strip() if len(problems) > 1 else " ".join(str(error).split())
    print(f"{prog}: error: {text}", file=sys.stderr)
    if as_json:  # the problems as data too: a file's every problem, one string each
        print(json.dumps({"error": text.splitlines()[0], "problems": problems or [text]}))
    return status


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        args, unknown = build_parser().parse_known_args(argv)
        if unknown:  # named by the subcommand, as its other errors are
            raise UsageError(f"train.py {args.command}", f"unrecognized arguments: {' '.join(unknown)}")
    except UsageError as error:
        return fail(error.prog, error, "--json" in argv, 2)
    from warp_regail.errors import USER_ERRORS

    try:
        getattr(args, "check", lambda args: None)(args)
        import warp as wp

        wp.config.log_level = wp.LOG_WARNING
        report = args.run(args)
    except USER_ERRORS as error:
        return fail(f"train.py {args.command}", error, args.json, 1)
    if report is None:  # a rank other than 0 of a multi-process run, or the launcher of its ranks
        return 0
    print_report(report, args.json)
    return 1 if getattr(args, "failed", lambda report: False)(report) else 0


if __name__ == "__main__":
    sys.exit(main())

"""train.py's command line up to the point where a command runs: the parser (every command and flag,
argparse types that reject a bad number in one line) and the checks of paths, the device and goal
scripts (check_*), which run before torch or warp are imported. Light on purpose: it imports the
standard library and, inside the checks, warp_regail.errors, tools.script and tools.plot (no device,
no torch); train.py holds what each command runs."""

from __future__ import annotations

import argparse
import math
import os
import re

class UsageError(Exception):
    """An argparse rejection, carried to main() so that it is printed like every other error."""

    def __init__(self, prog: str, message: str):
        super().__init__(message)
        self.prog = prog


class Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(self.prog, message)


def number(kind, minimum=None, above=None, maximum=None):
    """An argparse type: an int or finite float, at least `minimum` or more than `above`, at most `maximum`."""
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {'a whole' if kind is int else 'a'} number, got {text!r}") from None
        if not math.isfinite(value) or (minimum is not None and value < minimum) or (above is not None and value <= above):
            bound = (f"at least {minimum}" if minimum is not None else "positive" if above == 0 else
                     f"more than {above}" if above is not None else "a finite number")
            raise argparse.ArgumentTypeError(f"must be {bound}, got {text}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be at most {maximum}, got {text}")
        return value

    parse.__name__ = kind.__name__  # argparse names the type in its 'invalid ... value' message
    return parse


POSITIVE_INT, POSITIVE_FLOAT = number(int, minimum=1), number(float, above=0)

def check_device(device):
    if device is None:
        return
    if not re.fullmatch(r"cpu|cuda(:\d+)?", device):
        raise input_error(f"--device {device}: not a device (cpu, cuda or cuda:N)")
    if device.startswith("cuda"):
        index, count = int(device.partition(":")[2] or 0), cuda_device_count()
        if index >= count:
            raise input_error(f"--device {device}: no such CUDA device on this machine ({count} found); use --device cpu")


def check_bench(args):
    check_device(args.device)
    if args.threads > 1 and not args.fused:
        raise input_error(f"--threads {args.threads}: needs --fused (the envs of one fused kernel are what is split over threads)")
    if args.threads > 1 and (args.device or "cpu").startswith("cuda"):
        raise input_error(f"--threads {args.threads}: CPU only (on CUDA the envs are the GPU's threads)")
    if args.max_registers is not None and not args.fused:
        raise input_error(f"--max-registers {args.max_registers}: needs --fused (it caps the fused kernel's registers)")
    if args.lanes is not None and not args.fused:
        raise input_error(f"--lanes {args.lanes}: needs --fused (the lanes are those of the fused kernel's block per env)")
    if args.threads > min(args.envs):
        raise input_error(f"--threads {args.threads}: more than the {min(args.envs)} envs of a run")


def cuda_device_count() -> int:
    """CUDA devices the driver sees, asked of libcuda directly: silent, and no warp or torch import."""
    import ctypes

    try:
        driver = ctypes.CDLL("libcuda.so.1")
    except OSError:  # no NVIDIA driver installed
        return 0
    count = ctypes.c_int(0)
    if driver.cuInit(0) != 0 or driver.cuDeviceGetCount(ctypes.byref(count)) != 0:
        return 0
    return count.value


def check_writable_file(flag: str, path: str, extensions: tuple | None = None):
    """`path` can be created or overwritten: tried for real (access() says yes to root everywhere), and
    a file the check creates is removed again."""
    if extensions and os.path.splitext(path)[1].lower() not in extensions:
        raise input_error(f"{flag} {path}: must end in {', '.join(extensions)}")
    if os.path.isdir(path):
        raise input_error(f"{flag} {path}: is a directory")
    existed = os.path.exists(path)
    try:
        os.close(os.open(path, os.O_WRONLY | (0 if existed else os.O_CREAT | os.O_EXCL), 0o666))
    except OSError as error:
        raise input_error(f"{flag} {path}: cannot write there ({error.strerror})") from None
    if not existed:
        os.unlink(path)


def check_writable_directory(flag: str, path: str):
    """`path` is a directory or can be made one: its nearest existing ancestor is a writable directory."""
    ancestor = os.path.abspath(path)
    while not os.path.exists(ancestor):
        ancestor = os.path.dirname(ancestor)
    if not os.path.isdir(ancestor):
        raise input_error(f"{flag} {path}: {ancestor if ancestor != os.path.abspath(path) else 'it'} is a file, not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise input_error(f"{flag} {path}: cannot write in {ancestor}")


def check_run(flag: str, run_dir: str, shipped: bool = False):
    """`run_dir` holds a training run (its checkpoint and config) or, where `shipped`, a shipped policy too."""
    if shipped:
        if not os.path.isfile(os.path.join(run_dir, "config.yaml")) or not any(
                os.path.isfile(os.path.join(run_dir, name)) for name in (CHECKPOINT, POLICY)):
            raise input_error(f"{flag} {run_dir}: neither a training run nor a shipped policy "
                              f"(config.yaml and {CHECKPOINT} or {POLICY} are needed)")
        return
    for name in (CHECKPOINT, "config.yaml"):
        if not os.path.isfile(os.path.join(run_dir, name)):
            raise input_error(f"{flag} {run_dir}: not a training run directory ({name} is missing)")


def own_character(name: str) -> bool:
    """A character file of one's own (trained with the humanoid recipe), not a bundled name."""
    return name.endswith(".xml") or os.path.sep in name


def check_train(args):
    check_device(args.device)
    if args.resume:
        given = [flag for flag, value in (("--envs", args.envs), ("--config", args.config), ("--run-dir", args.run_dir),
                                          ("--init", args.init)) if value is not None]
        if given:
            raise input_error(f"--resume continues the run as configured; {', '.join(given)} cannot be changed")
        check_run("--resume", args.resume)
        check_writable_directory("--resume", args.resume)
    else:
        own = own_character(args.character)
        for flag, path in {"--config": args.config, "--clip": args.clip, "--character": args.character if own else None}.items():
            if path is not None and not os.path.isfile(path):
                raise input_error(f"{flag} {path}: no such file")
        if args.init:
            check_run("--init", args.init, shipped=True)
            args.config = args.config or os.path.join(args.init, "config.yaml")
        args.config = args.config or config_path("humanoid" if own else args.character, args.task, args.device)
        check_writable_directory("--run-dir", args.run_dir or "runs")
    bad = [item for item in args.overrides if "=" not in item or not item.partition("=")[0]]
    if bad:
        raise input_error(f"config override {bad[0]!r} is not key=value (e.g. ppo.learning_rate=1e-4)")


def check_play(args):
    from .script import read_goal_script

    check_run("--run-dir", args.run_dir, shipped=True)
    read_goal_script(args.goals)
    check_writable_file("--out", args.out, USD_EXTENSIONS)
    if args.bvh is not None:
        check_writable_file("--bvh", args.bvh, (".bvh",))


def check_export(args):
    check_writable_file("--out", args.out, USD_EXTENSIONS)


def check_convert(args):
    check_device(args.device)
    if not os.path.isfile(args.character):
        raise input_error(f"--character {args.character}: no such file")
    check_writable_file("--out", args.out)


def check_export_policy(args):
    check_writable_file("--out", args.out, (".onnx",))
    check_run("--run-dir", args.run_dir, shipped=True)


def check_blender_output(args):
    """The output can be written (its format is the Blender tools' to check); the run takes minutes."""
    if args.out is not None:
        check_writable_file("--out", args.out)


def check_eval(args):
    check_run("--run-dir", args.run_dir, shipped=True)
    check_device(args.device)
    if args.speed is None and args.direction_deg is not None:
        raise input_error("--direction-deg needs --speed (a fixed goal is a speed and a direction)")
    if args.threads is not None and args.threads > args.envs:
        raise input_error(f"--threads {args.threads}: more than the {args.envs} envs")


def check_plot(args):
    from .plot import read_metrics

    for run_dir in args.run_dir:
        read_metrics(run_dir)
    check_writable_file("--out", args.out)


def check_ship(args):
    check_run("--run-dir", args.run_dir)
    check_writable_directory("--out", args.out)
    if os.path.isdir(args.out) and set(os.listdir(args.out)) - set(SHIPPED_FILES):
        raise input_error(f"--out {args.out}: exists and holds other files than a shipped policy's "
                          f"({', '.join(SHIPPED_FILES)}); choose a new directory")


# warp_regail.io.usd.EXTENSIONS, warp_regail.runner.CHECKPOINT and POLICY, warp_regail.tools.ship.FILES,
# warp_regail.sim.simulator.PGS_VARIANTS: named here to check paths and choices before importing warp or torch
USD_EXTENSIONS, CHECKPOINT, POLICY = (".usd", ".usdc", ".usda"), "checkpoint.pt", "policy.pt"
SHIPPED_FILES = (POLICY, "config.yaml", "README.md")
PGS_VARIANTS = ("thread", "block")


# configs/ of the checkout that train.py runs from: beside warp_regail/, as train.py is
CONFIG_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "configs")


def config_path(character: str, task: str, device: str) -> str:
    """configs/<character>_<task>.yaml, or its _cpu variant (the short CPU recipe) on the CPU."""
    base = os.path.join(CONFIG_DIR, f"{character}_{task}")
    if device == "cpu" and os.path.exists(base + "_cpu.yaml"):
        return base + "_cpu.yaml"
    if not os.path.exists(base + ".yaml"):
        known = sorted(f[:-5] for f in os.listdir(CONFIG_DIR) if f.endswith(".yaml") and not f.endswith("_cpu.yaml"))
        raise input_error(f"no config for character '{character}' and task '{task}' (known: {', '.join(known)}; or --config FILE)")
    return base + ".yaml"


def input_error(message):
    from ..errors import InputError

    return InputError(message)


def build_parser(description: str, run: dict) -> argparse.ArgumentParser:
    """train.py's parser; `run` maps each command's name to what runs it (train.py's command_*), set as
    args.run beside args.check (the checks above) and, for clip and validate, args.failed (exit 1)."""
    parser = Parser(prog="train.py", description=description)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    add_clip_commands(commands, run)
    add_train_command(commands, run)
    add_policy_commands(commands, run)
    add_character_commands(commands, run)
    return parser


def add_clip_source(command, required_character=True):
    """The flags of a clip and its import, shared by clip and export."""
    command.add_argument("--character", required=required_character, help="bundled character name or MJCF file")
    command.add_argument("--clip", help="clip file: ours, DeepMimic, BVH or AMP .npy (default: the character's bundled walk)")
    command.add_argument("--format", choices=["native", "deepmimic", "bvh", "amp"], help="clip format (default: from the content)")
    command.add_argument("--joint-map", help="JSON file mapping the clip's joint names to ours (DeepMimic, BVH, AMP)")
    command.add_argument("--skeleton", help="DeepMimic: the clip's character file (default: the humanoid3d layout)")
    command.add_argument("--units", type=POSITIVE_FLOAT, default=0.01, help="BVH: metres per file unit (default 0.01, centimetres)")
    command.add_argument("--up", default="y", help="BVH: the file's up axis, e.g. y, z, -z (default y)")
    command.add_argument("--forward", default="z", help="BVH: the axis its character faces at rest (default z)")
    command.add_argument("--loop", action="store_true", help="BVH, AMP: the frames are one open cycle")
    command.add_argument("--ground", choices=["lowest", "feet", "none"], default="lowest",
                         help="imports: z = 0 at the clip's lowest foot point (default), at the lower foot in "
                              "every frame (feet: a walk's mocap feet that hover or dig in), or the file's heights")
    command.add_argument("--no-blend", action="store_true", help="imports: keep a loop's seam as the file has it")
    command.add_argument("--stance-height", type=POSITIVE_FLOAT, help="stance check: foot height in m (default: 0.02 scaled with speed)")
    command.add_argument("--stance-speed", type=POSITIVE_FLOAT, help="stance check: foot speed in m/s (default: 0.1 scaled with speed, fps)")
    command.add_argument("--strict", action="store_true", help="warnings (seam, stance, alternation) fail too")
    command.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def add_clip_commands(commands, run: dict):
    """clip, export."""
    clip = commands.add_parser("clip", help="load and validate a reference clip, print its summary")
    add_clip_source(clip)
    clip.set_defaults(run=run["clip"], failed=lambda report: report.get("passed") is False)

    export = commands.add_parser("export", help="write a reference clip as a USD file")
    add_clip_source(export)
    export.add_argument("--out", required=True, help="output .usd (binary) or .usda file")
    export.add_argument("--skel", action="store_true", help="a UsdSkel skeleton and animation (for retargeting) instead of one Xform per link")
    export.set_defaults(run=run["export"], check=check_export)


def add_train_command(commands, run: dict):
    train = commands.add_parser("train", help="train a policy with PPO + GAIL (default: a short humanoid walk on the CPU)")
    train.add_argument("--character", default="humanoid",
                       help="bundled character name (default humanoid), or an MJCF file (trained with the humanoid recipe)")
    train.add_argument("--clip", help="reference clip: ours, DeepMimic, BVH or AMP .npy (default: the bundled walk)")
    train.add_argument("--task", default="walk", help="task preset: configs/<character>_<task>.yaml (default walk)")
    train.add_argument("--envs", type=POSITIVE_INT, help="number of parallel envs (config: env.num_envs)")
    train.add_argument("--device", default="cpu", choices=["cpu", "cuda"], help="simulation and learner device")
    train.add_argument("--max-samples", type=POSITIVE_INT,
                       help="stop after this many env steps (config: train.max_samples; a resumed run keeps its own)")
    train.add_argument("--run-dir", help="where checkpoints, TensorBoard events and the config go (default runs/<character>_<task>)")
    train.add_argument("--config", help="a config YAML instead of the preset")
    train.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its checkpoint")
    train.add_argument("--init", metavar="DIR", help="a new run whose policy, critic and their normalisers start as those of DIR "
                                                      "(a run or a shipped policy), with DIR's config unless --config; the "
                                                      "discriminator, optimisers and sample count start anew (config: train.init)")
    train.add_argument("--nproc", type=POSITIVE_INT, default=1, metavar="N",
                       help="ranks (processes) of this machine, each with env.num_envs / N envs on a GPU of its own (cuda) "
                            "or the CPU; gradients and normalisers are merged over them (default 1)")
    train.add_argument("--no-usd", action="store_true", help="skip the final rollout's USD file")
    train.add_argument("overrides", nargs="*", metavar="key=value", help="config overrides, e.g. ppo.learning_rate=1e-4")
    train.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    train.set_defaults(run=run["train"], check=check_train)


def add_policy_commands(commands, run: dict):
    """What takes a trained policy or its outputs: play, export-policy, blender, render, eval, plot, ship."""
    play = commands.add_parser("play", help="drive a trained policy with a goal script and record it to USD")
    play.add_argument("--run-dir", required=True, help="a training run or a shipped policy (train.py ship)")
    play.add_argument("--goals", required=True, help="JSON or YAML list of timed goals, e.g. [{\"t\": 0, \"speed\": 1.0}]")
    play.add_argument("--seconds", type=POSITIVE_FLOAT, default=10.0)
    play.add_argument("--out", required=True, help="output .usd or .usda")
    play.add_argument("--skel", action="store_true", help="a UsdSkel skeleton and animation (for retargeting) instead of one Xform per link")
    play.add_argument("--bvh", help="also write the rollout as BVH on the character's own skeleton (y up, cm)")
    play.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    play.set_defaults(run=run["play"], check=check_play)

    export_policy = commands.add_parser("export-policy", help="write a trained policy with its normaliser and action mapping as ONNX")
    export_policy.add_argument("--run-dir", required=True, help="a training run or a shipped policy (train.py ship)")
    export_policy.add_argument("--out", required=True, help="output .onnx (docs/policy-onnx.md)")
    export_policy.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    export_policy.set_defaults(run=run["export-policy"], check=check_export_policy)

    blender = commands.add_parser("blender", help="a .blend of a USD file: stage frame rate and range, ground, sun, following camera")
    blender.add_argument("usd", help="a USD file of export or play")
    blender.add_argument("--out", help="output .blend (default: beside the USD file)")
    blender.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    blender.set_defaults(run=run["blender"], check=check_blender_output)

    preview = commands.add_parser("render", help="a preview of a USD file (Blender's Cycles on the CPU) as .png, .gif or .mp4")
    preview.add_argument("usd", help="a USD file of export or play")
    preview.add_argument("--out", required=True, help="output .png (one frame), .gif or .mp4")
    preview.add_argument("--size", type=number(int, minimum=16), nargs=2, default=[320, 240], metavar=("WIDTH", "HEIGHT"))
    preview.add_argument("--every", type=POSITIVE_INT, default=1, help="render every N-th frame (default 1)")
    preview.add_argument("--frames", type=POSITIVE_INT, help="at most this many frames (default: to the end)")
    preview.add_argument("--start", type=int, help="first frame (default: the stage's start)")
    preview.add_argument("--samples", type=POSITIVE_INT, default=16, help="Cycles samples per pixel (default 16)")
    preview.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    preview.set_defaults(run=run["render"], check=check_blender_output)

    evaluation = commands.add_parser("eval", help="measure a trained policy: speed ratio (Fig. 8), direction error, falls")
    evaluation.add_argument("--run-dir", required=True, help="a training run or a shipped policy (train.py ship)")
    evaluation.add_argument("--envs", type=POSITIVE_INT, default=16)
    evaluation.add_argument("--seconds", type=POSITIVE_FLOAT, default=10.0, help="episode length (default 10)")
    evaluation.add_argument("--speed", type=number(float, minimum=0), help="one fixed goal speed (m/s) instead of random goals and the scenarios")
    evaluation.add_argument("--direction-deg", type=number(float), help="the fixed goal's direction from the starting heading (default 0)")
    evaluation.add_argument("--device", default=None, help="cpu or cuda (default: the run's own)")
    evaluation.add_argument("--threads", type=POSITIVE_INT, default=None,
                            help="step the envs on this many CPU cores (default: the config's env.threads, 0 = all; the same results)")
    evaluation.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    evaluation.set_defaults(run=run["eval"], check=check_eval)

    plot = commands.add_parser("plot", help="draw a run's learning curves (metrics.jsonl) against samples, or several runs' on the same axes")
    plot.add_argument("--run-dir", required=True, nargs="+", help="one run, or several to compare (one colour each)")
    plot.add_argument("--smooth", type=number(int, minimum=1), default=1, help="draw the trailing mean of this many iterations (default 1: none)")
    plot.add_argument("--out", required=True, help="output image, e.g. curves.png")
    plot.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    plot.set_defaults(run=run["plot"], check=check_plot)

    shipping = commands.add_parser("ship", help="write a run's policy, normalisers and config as a small directory for play and eval")
    shipping.add_argument("--run-dir", required=True, help="the training run (its checkpoint.pt and config.yaml)")
    shipping.add_argument("--out", required=True, help="the directory to write, e.g. pretrained/humanoid_walk")
    shipping.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    shipping.set_defaults(run=run["ship"], check=check_ship)


def add_character_commands(commands, run: dict):
    """What takes a character: validate, convert, stress, bench."""
    validate = commands.add_parser("validate", help="compare our FK, H, C and accelerations with MuJoCo on a character")
    validate.add_argument("--character", required=True, help="bundled character name or MJCF file")
    validate.add_argument("--states", type=POSITIVE_INT, default=8, help="random non-zero states to compare (default 8)")
    validate.add_argument("--device", default=None, help="cpu or cuda (default: Warp's default device)")
    validate.add_argument("--seed", type=int, default=0)
    validate.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    validate.set_defaults(run=run["validate"], check=lambda args: check_device(args.device), failed=lambda report: not report["passed"])

    conversion = commands.add_parser("convert", help="write a public MJCF in our subset (both our loader and MuJoCo load it)")
    conversion.add_argument("--character", required=True, help="the MJCF file to convert")
    conversion.add_argument("--out", required=True, help="the MJCF file to write")
    conversion.add_argument("--kp-max", type=POSITIVE_FLOAT, help="servo stiffness max (N·m/rad) of DOFs the file gives no position servo")
    conversion.add_argument("--kd-max", type=POSITIVE_FLOAT, help="servo damping max (N·m·s/rad) of those DOFs")
    conversion.add_argument("--torque-max", type=POSITIVE_FLOAT, help="torque limit (N·m) of DOFs the file gives none")
    conversion.add_argument("--springs-as-servos", action="store_true",
                            help="joint stiffness/damping are PD gains (Isaac Gym files): make them servo maxima, not springs")
    conversion.add_argument("--feet", nargs="+", help="foot links (default: inferred from the rest pose)")
    conversion.add_argument("--hands", nargs="+", help="hand links (default: inferred)")
    conversion.add_argument("--head", help="head link (default: inferred)")
    conversion.add_argument("--device", default=None, help="cpu or cuda (the rest-overlap check)")
    conversion.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    conversion.set_defaults(run=run["convert"], check=check_convert)

    stress_test = commands.add_parser("stress", help="random targets and gains on a character: NaN envs, penetration, joint and torque limits")
    stress_test.add_argument("--character", required=True, help="bundled character name or MJCF file")
    stress_test.add_argument("--envs", type=POSITIVE_INT, default=32)
    stress_test.add_argument("--steps", type=POSITIVE_INT, default=300, help="control steps (30 Hz)")
    stress_test.add_argument("--terrain", choices=["flat", "perlin"], default="flat")
    stress_test.add_argument("--projectiles", action="store_true", help="throw a cube at a random link of every env each second")
    stress_test.add_argument("--pgs-iterations", type=POSITIVE_INT, default=None, help="constraint solver sweeps per solve (default: the simulator's)")
    stress_test.add_argument("--physics-hz", type=POSITIVE_FLOAT, default=240.0, help="physics substeps per second (default 240)")
    stress_test.add_argument("--fused", action="store_true", help="the control step as one kernel (Simulator(fused=True))")
    stress_test.add_argument("--device", default=None, help="cpu or cuda")
    stress_test.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    stress_test.set_defaults(run=run["stress"], check=lambda args: check_device(args.device))

    bench = commands.add_parser("bench", help="benchmarks (see bench/)")
    bench.add_argument("what", choices=["physics"], help="what to measure")
    bench.add_argument("--character", default="humanoid", help="bundled character name or MJCF file")
    bench.add_argument("--device", default=None, help="cpu or cuda")
    bench.add_argument("--envs", type=POSITIVE_INT, nargs="+", default=[64], help="numbers of envs to run")
    bench.add_argument("--seconds", type=POSITIVE_FLOAT, default=2.0, help="timed seconds per run")
    bench.add_argument("--contacts", action="store_true", help="standing on the ground, with contacts and self-collision")
    bench.add_argument("--terrain", choices=["flat", "perlin"], default="flat", help="ground for --contacts")
    bench.add_argument("--block-dim", type=number(int, minimum=1, maximum=1024), default=None, help="threads per block of the simulator's launches (default: 32 on CUDA)")
    bench.add_argument("--state", choices=["standing", "fallen"], default="standing",
                       help="fallen: lying on the ground after a ragdoll fall (implies --contacts)")
    bench.add_argument("--profile", action="store_true", help="time per pipeline stage (a table, and 'profile' in --json)")
    bench.add_argument("--pgs", choices=PGS_VARIANTS, default=None,
                       help="PGS kernel: one thread per env or a block of threads per env (default: block on CUDA, thread on CPU)")
    bench.add_argument("--env-minor", action="store_true",
                       help="per-env arrays with the env index fastest in memory (Simulator(env_minor=True))")
    bench.add_argument("--fused", action="store_true",
                       help="the control step as one kernel per env (Simulator(fused=True); its first run compiles it)")
    bench.add_argument("--threads", type=number(int, minimum=1), default=1,
                       help="with --fused on the CPU: step the envs on this many cores (Simulator(threads=N))")
    bench.add_argument("--lanes", type=number(int, minimum=1, maximum=1024), default=None,
                       help="with --fused: a block of this many threads per env instead of one (Simulator(lanes=L))")
    bench.add_argument("--max-registers", type=number(int, minimum=16, maximum=255), default=None,
                       help="with --fused on CUDA: cap the fused kernel's registers per thread (Simulator(max_registers=R))")
    bench.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    bench.set_defaults(run=run["bench"], check=check_bench)

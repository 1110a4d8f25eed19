"""Run configuration: nested dataclasses built from a YAML file (configs/*.yaml, each value with its
source), `key=value` overrides with dotted keys, and the resolved config written back as YAML.

Values live in the YAML files, not here: the learner's and the run's fields have no defaults, so a
file that omits one is an error. The env-side sections reuse the dataclasses of tasks.py,
features.py and terrain.py, whose defaults fill any field a file leaves out.
"""

from __future__ import annotations

import dataclasses
import os
import typing
from dataclasses import dataclass

import yaml

from .errors import InputError
from .kernels.rewards import SPEED_REWARDS
from .task.features import ObservationConfig
from .learn.gail import GAILConfig
from .learn.networks import NetworkConfig
from .learn.normalizer import NormalizerConfig
from .learn.ppo import PPOConfig
from .task.goals import GoalRanges
from .sim.simulator import MAX_LANES, PGS_VARIANTS
from .sim.terrain import TerrainConfig


@dataclass
class EnvConfig:
    num_envs: int
    control_hz: float  # policy decisions per second
    episode_seconds: float  # timeout (truncation, bootstrapped), not a termination
    fixed_gains: bool  # ablation (§6.1): PD gains fixed at half of max instead of chosen by the policy
    terrain: TerrainConfig
    physics_hz: float = 240.0  # physics substeps per second: a control step is physics_hz / control_hz of them
    pgs: str = "auto"  # the PGS kernel, Simulator(pgs=...): "thread", "block", or "auto" (block on CUDA, thread on CPU)
    env_minor: bool = False  # Simulator(env_minor=...): per-env arrays with the env index fastest in memory
    fused: bool = True  # on the CPU, the control step as one kernel (Simulator(fused=True)); CUDA runs the pipeline's graph
    threads: int = 0  # on the CPU with fused, the envs stepped on this many cores; 0: this process's share of them
    lanes: int = 0  # on CUDA: 0, the pipeline's graph; L, the fused control step with L threads per env (Simulator(lanes=L))

    def __post_init__(self):
        if self.physics_hz < self.control_hz:
            raise ValueError(f"env.physics_hz={self.physics_hz} is below env.control_hz={self.control_hz}: "
                             "a control step needs at least one physics substep")
        if self.pgs not in ("auto",) + PGS_VARIANTS:
            raise ValueError(f"env.pgs={self.pgs!r} is not one of 'auto', " + ", ".join(map(repr, PGS_VARIANTS)))
        if self.threads < 0 or (self.threads > 1 and not self.fused):
            raise ValueError(f"env.threads={self.threads} needs to be 0 (all cores) or 1, or more with env.fused=true")
        if not 0 <= self.lanes <= MAX_LANES:
            raise ValueError(f"env.lanes={self.lanes} needs to be 0 (the pipeline's graph on CUDA) or 1 to {MAX_LANES}")


@dataclass
class TaskConfig:
    name: str
    goals: GoalRanges
    observation: ObservationConfig  # which goals the task has, ablation switches
    w_gail: float  # weight of r_D in the total reward
    w_task: float  # weight of the summed task rewards (r_v, r_d, gaze, r_h of the task's goals)
    fall_fraction: float  # fall when the height h < fall_fraction · h_max (eq. 5)
    fall_penalty: float  # reward −fall_penalty on the step that falls (§5.5), which terminates the episode
    # r_v (kernels/rewards.py): "paper", eq. 2 clamped to [0, 1], flat above the goal speed; or "exp", ASE's heading
    # reward exp(−k (error² + 0.1 sideways²)) with k = speed_error_scale, which also costs overshoot. Defaults: runs
    # saved before the fields existed resume as they were.
    speed_reward: str = "paper"
    speed_error_scale: float = 0.25  # ASE HumanoidHeading vel_err_scale

    def __post_init__(self):
        if self.speed_reward not in SPEED_REWARDS:
            raise ValueError(f"task.speed_reward={self.speed_reward!r} is not one of " + ", ".join(map(repr, SPEED_REWARDS)))
        if self.speed_error_scale <= 0.0:
            raise ValueError(f"task.speed_error_scale must be above 0, got {self.speed_error_scale}")


@dataclass
class TrainConfig:
    rollout_steps: int  # control steps per env per iteration
    max_samples: int  # env steps over all envs, then training stops
    checkpoint_every: int  # iterations between checkpoints
    init: str = ""  # a new run's policy, critic and normalisers from this run or shipped policy ("": random); train --init


@dataclass
class Stage:
    """A change of settings part-way through a run (e.g. every goal direction after the walk is learned): at
    the first iteration whose sample count reaches `samples`, the run is checkpointed and resumed with
    `overrides`, as `train --resume DIR OVERRIDES` would."""

    samples: int
    overrides: tuple  # key=value, as train.py takes them
    done: bool = False  # set in the run's config.yaml once applied: a resume neither repeats it nor undoes a later override


# What a stage cannot change: the shapes of the envs, networks and observations that a checkpoint carries
FIXED_IN_STAGES = ("character", "clip", "seed", "device", "stages", "env.num_envs", "env.fixed_gains", "task.observation",
                   "networks.policy_hidden", "networks.critic_hidden", "networks.discriminator_hidden", "networks.std_type",
                   "train.rollout_steps")


@dataclass
class Config:
    character: str  # bundled name or MJCF path
    seed: int
    device: str  # "cpu" or "cuda"
    env: EnvConfig
    task: TaskConfig
    networks: NetworkConfig
    normalizer: NormalizerConfig
    ppo: PPOConfig
    gail: GAILConfig
    train: TrainConfig
    # The reference clip, any format train.py clip reads; "" = the character's bundled walk. A default, so
    # that runs saved before the field existed still resume.
    clip: str = ""
    stages: tuple[Stage, ...] = ()  # in order of samples; runs saved before the field existed have none

    def __post_init__(self):
        counts = [stage.samples for stage in self.stages]
        if counts != sorted(counts):
            raise ValueError(f"stages must be in order of samples, got {counts}")


def _is_section(kind) -> bool:
    return dataclasses.is_dataclass(kind) and isinstance(kind, type)


def _convert(kind, value, key: str, source: str):
    """`value` as a field of type `kind`; strings that spell a number count for number fields
    (PyYAML reads 1e-4, without a dot, as a string)."""
    def fail(what):
        raise InputError(f"{source}: {key} must be {what}, got {value!r}")

    if _is_section(kind):
        return _build(kind, value, key + ".", source)
    if typing.get_origin(kind) is tuple:  # a list of sections
        if not isinstance(value, (list, tuple)):
            fail("a list")
        section = typing.get_args(kind)[0]  # items an override already built stay as they are
        return tuple(item if isinstance(item, section) else _build(section, item, f"{key}[{i}].", source)
                     for i, item in enumerate(value))
    if kind is bool:
        return value if isinstance(value, bool) else fail("true or false")
    if kind is str:
        return value if isinstance(value, str) else fail("a string")
    if kind is tuple:
        if not isinstance(value, (list, tuple)) or any(isinstance(v, (list, tuple, dict)) for v in value):
            fail("a list of values")
        return tuple(value)
    if kind in (int, float):
        number = value
        if isinstance(value, str):
            try:
                number = float(value)
            except ValueError:
                fail("a number")
        if isinstance(number, bool) or not isinstance(number, (int, float)):
            fail("a number")
        if kind is int:
            return int(number) if float(number).is_integer() else fail("an integer")
        return float(number)
    raise TypeError(f"config field {key} has an unsupported type {kind}")


def _build(cls, data, prefix: str, source: str):
    if not isinstance(data, dict):
        raise InputError(f"{source}: {prefix.rstrip('.') or 'the file'} must be a mapping of keys, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for name in data:
        if name not in fields:
            raise InputError(f"{source}: unknown key '{prefix}{name}' (known in {prefix.rstrip('.') or 'the top level'}: "
                             f"{', '.join(fields)})")
    hints, values = typing.get_type_hints(cls), {}
    for name, f in fields.items():
        if name in data:
            values[name] = _convert(hints[name], data[name], prefix + name, source)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise InputError(f"{source}: missing key '{prefix}{name}'")
    try:
        return cls(**values)
    except ValueError as error:
        raise InputError(f"{source}: {error}") from None


def _apply_override(data: dict, override: str):
    """Set one `dotted.key=value` in the raw mapping, checking the key and the value's type first."""
    key, separator, text = override.partition("=")
    if not separator or not key:
        raise InputError(f"override '{override}' must look like key=value, e.g. ppo.learning_rate=1.0e-4")
    source, cls, node = f"override '{override}'", Config, data
    names = key.split(".")
    for depth, name in enumerate(names):
        fields = {f.name for f in dataclasses.fields(cls)}
        if name not in fields:
            raise InputError(f"{source}: unknown key '{'.'.join(names[:depth + 1])}'")
        kind = typing.get_type_hints(cls)[name]
        if depth < len(names) - 1:
            if not _is_section(kind):
                raise InputError(f"{source}: '{'.'.join(names[:depth + 1])}' is a value, not a section")
            cls = kind
            node = node.setdefault(name, {})
            if not isinstance(node, dict):
                raise InputError(f"{source}: '{'.'.join(names[:depth + 1])}' is not a mapping in the config file")
    if _is_section(kind):
        raise InputError(f"{source}: '{key}' is a section; set one of its keys, e.g. {key}.{dataclasses.fields(kind)[0].name}=...")
    try:
        value = text if kind is str else yaml.safe_load(text)
    except yaml.YAMLError:
        raise InputError(f"{source}: cannot read the value '{text}'") from None
    node[names[-1]] = _convert(kind, value, key, source)


def _read_yaml(path: str, seen: tuple = ()) -> dict:
    """A config file's mapping; `base: other.yaml` (relative to the file) is read first and the file's
    keys are merged over it, so that a preset states only what it changes."""
    if path in seen:
        raise InputError(f"{path}: 'base' files include each other in a cycle")
    try:
        with open(path) as file:
            data = yaml.safe_load(file)
    except FileNotFoundError:
        raise InputError(f"{path}: no such config file") from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark else path
        raise InputError(f"{where}: not valid YAML ({getattr(error, 'problem', None) or error})") from None
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise InputError(f"{path}: the file must be a mapping of keys")
    base = data.pop("base", None)
    if base is None:
        return data
    return _merge(_read_yaml(os.path.join(os.path.dirname(path), base), seen + (path,)), data)


def _merge(base: dict, changes: dict) -> dict:
    merged = dict(base)
    for key, value in changes.items():
        merged[key] = _merge(merged[key], value) if isinstance(value, dict) and isinstance(merged.get(key), dict) else value
    return merged


def load_config(path: str, overrides: typing.Sequence[str] = ()) -> Config:
    """Config from a YAML file plus `key=value` overrides; bad input gives a one-line InputError, also for a
    stage whose overrides would not apply."""
    data = _read_yaml(path)
    for override in overrides:
        _apply_override(data, override)
    config = _build(Config, data, "", path)
    for index in range(len(config.stages)):
        apply_stage(config, index, f"{path}: stages[{index}]")
    return config


def apply_stage(config: Config, index: int, source: str = "") -> Config:
    """`config` with stage `index`'s overrides applied and the stage marked done."""
    source = source or f"stages[{index}]"
    data = config_dict(config)
    for override in config.stages[index].overrides:
        key = override.partition("=")[0]
        if any(key == fixed or key.startswith(fixed + ".") for fixed in FIXED_IN_STAGES):
            raise InputError(f"{source}: '{key}' cannot change during a run (the checkpoint carries its shapes); "
                             "start a new run to change it")
        try:
            _apply_override(data, override)
        except InputError as error:
            raise InputError(f"{source}: {error}") from None
    data["stages"][index]["done"] = True
    return _build(Config, data, "", source)


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def config_dict(config: Config) -> dict:
    """The config as plain python values (YAML, JSON and checkpoints take it as is)."""
    return _plain(dataclasses.asdict(config))


def save_config(config: Config, path: str):
    """Write the resolved config; `load_config(path)` gives it back."""
    with open(path, "w") as file:
        yaml.safe_dump(config_dict(config), file, sort_keys=False)

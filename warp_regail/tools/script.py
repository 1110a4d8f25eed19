"""Goal scripts for `play`, read and checked with no device or torch, so that train.py rejects a
bad script before any setup: a JSON or YAML list of timed goals, each field's type and range checked."""

from __future__ import annotations

import json
import math

import yaml

from ..errors import InputError

# field: (what it must be, accepts null); numbers are finite ints or floats, never booleans
NUMBER_FIELDS = {"t": (0.0, False), "speed": (0.0, False), "direction_deg": (None, False), "facing_deg": (None, True),
                 "gaze_yaw_deg": (None, False), "gaze_pitch_deg": (None, False)}
GOAL_KEYS = set(NUMBER_FIELDS) | {"hand", "throw", "pull"}
# A scripted throw: a cube at a link, from a side relative to the character's facing (0 = from the front).
THROW_DEFAULTS = {"link": None, "size": 0.2, "mass": 5.0, "speed": 5.0, "from_deg": 0.0, "elevation_deg": 10.0, "distance": 1.5}


def is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def is_vector(value) -> bool:
    return isinstance(value, list) and len(value) == 3 and all(is_number(v) for v in value)


def _check_goal(where: str, goal: dict):
    for key, (minimum, nullable) in NUMBER_FIELDS.items():
        if key not in goal or (nullable and goal[key] is None):
            continue
        value = goal[key]
        if not is_number(value) or (minimum is not None and value < minimum):
            kind = "a number" if minimum is None else f"a number >= {minimum:g}"
            raise InputError(f"{where}: '{key}' must be {kind}, got {value!r}")
    if goal.get("hand") is not None and not is_vector(goal["hand"]):
        raise InputError(f"{where}: 'hand' is a position [x, y, z] (m, character frame), got {goal['hand']!r}")
    if "throw" in goal:
        throw = goal["throw"]
        if not isinstance(throw, dict) or set(throw) - set(THROW_DEFAULTS):
            raise InputError(f"{where}: 'throw' is a mapping of {', '.join(THROW_DEFAULTS)}")
        goal["throw"] = throw = {**THROW_DEFAULTS, **throw}
        if throw["link"] is not None and not isinstance(throw["link"], str):
            raise InputError(f"{where}: throw link must be a link name, got {throw['link']!r}")
        for key in ("size", "mass", "speed", "distance", "from_deg", "elevation_deg"):
            positive = key in ("size", "mass", "speed", "distance")
            if not is_number(throw[key]) or (positive and throw[key] <= 0):
                raise InputError(f"{where}: throw {key} must be a {'positive ' if positive else ''}number, got {throw[key]!r}")
    pull = goal.get("pull")
    if pull is not None and not (isinstance(pull, dict) and set(pull) == {"link", "force"} and isinstance(pull["link"], str)
                                 and is_vector(pull["force"])):
        raise InputError(f"{where}: 'pull' is null (release) or {{\"link\": NAME, \"force\": [fx, fy, fz]}} (N, world)")


def read_goal_script(path: str) -> list:
    """The goals of the script at `path`, sorted by time, throws filled in with their defaults."""
    try:
        with open(path) as f:
            goals = yaml.safe_load(f) if path.endswith((".yaml", ".yml")) else json.load(f)
    except (json.JSONDecodeError, yaml.YAMLError) as error:
        raise InputError(f"{path}: not a valid goal script ({' '.join(str(error).split())})") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a valid goal script (not text)") from None
    if not isinstance(goals, list) or not goals:
        raise InputError(f"{path}: a goal script is a non-empty list of timed goals, e.g. [{{\"t\": 0, \"speed\": 1.0}}]")
    for i, goal in enumerate(goals):
        if not isinstance(goal, dict) or "t" not in goal:
            raise InputError(f"{path}: goal {i} must be a mapping with a time 't' (s)")
        unknown = set(goal) - GOAL_KEYS
        if unknown:
            raise InputError(f"{path}: goal {i} has unknown keys {sorted(unknown)} (known: {', '.join(sorted(GOAL_KEYS))})")
        _check_goal(f"{path}: goal {i}", goal)
    sizes = {goal["throw"]["size"] for goal in goals if "throw" in goal}
    if len(sizes) > 1:
        raise InputError(f"{path}: the throws use sizes {sorted(sizes)}; one script throws one size of cube (the USD has one)")
    return sorted(goals, key=lambda goal: goal["t"])

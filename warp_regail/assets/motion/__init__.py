"""Reference clips: our format and its checks (clip, checks), DeepMimic and BVH import, BVH
export (deepmimic, bvh, through retarget), and a loader for any of them."""

from __future__ import annotations

import os

from ..character import Character
from .bvh import load_bvh, read_bvh, save_bvh, write_bvh
from .checks import ValidationReport, foot_contact_points, summary, validate
from .clip import Clip, ClipError, bundled_clip_path, joint_layout, load_clip, playback, save_clip
from .deepmimic import load_deepmimic

__all__ = ["CLIP_FORMATS", "Clip", "ClipError", "ValidationReport", "bundled_clip_path", "clip_format", "foot_contact_points",
           "joint_layout", "load_any_clip", "load_bvh", "load_clip", "load_deepmimic", "playback", "read_bvh", "save_bvh",
           "save_clip", "summary", "validate", "write_bvh"]

CLIP_FORMATS = ("native", "deepmimic", "bvh")


def clip_format(path: str) -> str:
    """The clip format a file's extension implies: .bvh, DeepMimic's .txt, else ours."""
    return {".bvh": "bvh", ".txt": "deepmimic"}.get(os.path.splitext(path)[1].lower(), "native")


def load_any_clip(path: str, character: Character, kind: str | None = None, joint_map: dict | None = None) -> Clip:
    """A clip in any supported format, reported rather than rejected when it fails validation."""
    kind = kind or clip_format(path)
    if kind == "native":
        return load_clip(path, character, strict=False)
    if kind == "deepmimic":
        return load_deepmimic(path, character, joint_map)
    if kind == "bvh":
        return load_bvh(path, character, joint_map, fit=True)
    raise ClipError(f"{path}: unknown clip format '{kind}' (known: {', '.join(CLIP_FORMATS)})")

"""Reference clips: our format and its checks (clip, checks), DeepMimic, BVH and AMP (poselib .npy)
import, BVH export (through retarget), and a loader for any of them that tells the format from the
file's content."""

from __future__ import annotations

import json

from ..character import Character
from .amp import load_amp
from .bvh import load_bvh, read_bvh, save_bvh, write_bvh
from .checks import ValidationReport, foot_contact_points, summary, validate
from .clip import FORMAT, Clip, ClipError, ClipOptions, bundled_clip_path, joint_layout, load_clip, playback, save_clip
from .deepmimic import load_deepmimic

__all__ = ["CLIP_FORMATS", "Clip", "ClipError", "ClipOptions", "ValidationReport", "bundled_clip_path", "clip_format",
           "foot_contact_points", "joint_layout", "load_amp", "load_any_clip", "load_bvh", "load_clip", "load_deepmimic",
           "playback", "read_bvh", "save_bvh", "save_clip", "summary", "validate", "write_bvh"]

CLIP_FORMATS = ("native", "deepmimic", "bvh", "amp")


def clip_format(path: str) -> str:
    """The format of a clip file from its content: a .npy header (AMP / poselib), BVH's HIERARCHY, or
    JSON with our 'format' field (native) or DeepMimic's 'Frames'."""
    with open(path, "rb") as f:
        head = f.read(64)
    if head.startswith(b"\x93NUMPY"):
        return "amp"
    text = head.decode("utf-8", errors="replace").lstrip("\ufeff \t\r\n")
    if text.upper().startswith("HIERARCHY"):
        return "bvh"
    if text.startswith("{"):
        try:
            with open(path) as f:
                data = json.load(f)
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            raise ClipError(f"{path}: looks like JSON but is not valid JSON ({error})") from None
        if isinstance(data, dict) and data.get("format") == FORMAT:
            return "native"
        if isinstance(data, dict) and "Frames" in data:
            return "deepmimic"
        raise ClipError(f"{path}: JSON with neither our 'format': '{FORMAT}' nor DeepMimic's 'Frames'")
    raise ClipError(f"{path}: not a clip format we read ({', '.join(CLIP_FORMATS)}: JSON, BVH or a poselib .npy); "
                    "give --format if it is one of them")


def load_any_clip(path: str, character: Character, kind: str | None = None, joint_map: dict | None = None,
                  options: ClipOptions | None = None, skeleton: str | None = None, units_m: float = 0.01,
                  up: str = "y", forward: str = "z", loop: bool = False) -> Clip:
    """A clip in any supported format (`kind`, else clip_format). Importers fit it to the character
    (leg length, ground); skeleton: a DeepMimic character file; units_m, up, forward: BVH axes and
    units; loop: a BVH or AMP clip's frames are one open cycle."""
    kind = kind or clip_format(path)
    if kind == "native":
        return load_clip(path, character, options)
    if kind == "deepmimic":
        return load_deepmimic(path, character, joint_map, skeleton, options)
    if kind == "bvh":
        return load_bvh(path, character, joint_map, units_m, up, forward, fit=True, loop=loop, options=options)
    if kind == "amp":
        return load_amp(path, character, joint_map, loop, options)
    raise ClipError(f"{path}: unknown clip format '{kind}' (known: {', '.join(CLIP_FORMATS)})")

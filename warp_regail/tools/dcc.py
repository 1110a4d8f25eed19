"""`train.py blender` and `train.py render`: our USD files in Blender (README "Blender, previews").

Both run tools/blender_scene.py under Blender's python, a venv of its own with PyPI `bpy` (it pins
numpy < 2): $WARP_REGAIL_BLENDER_PYTHON, else .venv-blender/bin/python beside the package (.ci/run
makes it). `render` previews with Cycles on the CPU: PNG frames, assembled into a GIF with Pillow,
or an MP4 from Blender's own FFmpeg.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile

from pxr import Tf, Usd, UsdGeom, UsdSkel

from ..errors import InputError

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_scene.py")
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
IMAGES = (".png", ".gif", ".mp4")


def blender_python() -> str:
    path = os.environ.get("WARP_REGAIL_BLENDER_PYTHON") or os.path.join(REPO, ".venv-blender", "bin", "python")
    if not os.path.exists(path):
        raise InputError(f"no Blender python at {path} (python3 -m venv .venv-blender && .venv-blender/bin/pip install "
                         "bpy==4.5.15, or set WARP_REGAIL_BLENDER_PYTHON)")
    return path


def open_stage(path: str) -> Usd.Stage:
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such USD file")
    try:
        stage = Usd.Stage.Open(path)
    except Tf.ErrorException:
        raise InputError(f"{path}: not a USD file USD can open") from None
    if not stage.GetPrimAtPath("/World/Characters/c0"):
        raise InputError(f"{path}: not a warp_regail USD file (no /World/Characters/c0)")
    return stage


def root_of(stage: Usd.Stage) -> tuple:
    """(prim path, bone name) that carries the first character's root pose: its first link Xform,
    or its skeleton and the skeleton's first joint (Blender names bones after the joint path's end)."""
    character = stage.GetPrimAtPath("/World/Characters/c0")
    for prim in Usd.PrimRange(character):
        if prim.IsA(UsdSkel.Skeleton):
            return str(prim.GetPath()), UsdSkel.Skeleton(prim).GetJointsAttr().Get()[0].split("/")[-1]
    return str(next(p for p in character.GetChildren() if p.GetTypeName() == "Xform").GetPath()), ""


def size_of(stage: Usd.Stage) -> float:
    """The first character's size (m) at the stage's start: the largest side of its bounds (a
    skeleton's shapes at their bind pose), a humanoid's height or a quadruped's length."""
    box = UsdGeom.BBoxCache(stage.GetStartTimeCode(), [UsdGeom.Tokens.default_]).ComputeWorldBound(
        stage.GetPrimAtPath("/World/Characters/c0")).ComputeAlignedRange()
    return max(box.GetSize()) if not box.IsEmpty() else 1.0


def run_blender(usd: str, arguments: list):
    stage = open_stage(usd)
    root, bone = root_of(stage)
    command = ([blender_python(), SCRIPT, os.path.abspath(usd), "--root", root, "--size-m", f"{size_of(stage):.4f}"]
               + (["--bone", bone] if bone else []) + arguments)
    run = subprocess.run(command, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    if run.returncode != 0:
        lines = [line for line in (run.stderr + run.stdout).splitlines() if line.strip()]
        raise InputError(f"Blender failed on {usd}: {lines[-1] if lines else f'exit status {run.returncode}'}")
    return stage


def to_blender(usd: str, out: str | None = None) -> dict:
    """A .blend of the USD file with the stage's frame rate and range, ground, sun and a following camera."""
    out = out or os.path.splitext(usd)[0] + ".blend"
    if not out.endswith(".blend"):
        raise InputError(f"Blender output {out} must end in .blend")
    stage = run_blender(usd, ["--blend", os.path.abspath(out)])
    return {"usd": usd, "out": out, "fps": stage.GetFramesPerSecond(),
            "frames": [int(stage.GetStartTimeCode()), int(stage.GetEndTimeCode())]}


def render(usd: str, out: str, size=(320, 240), every: int = 1, max_frames: int | None = None, start: int | None = None,
           samples: int = 16) -> dict:
    """A preview of the USD file: .png one frame (`start`), .gif or .mp4 every `every`-th frame from `start`,
    at most `max_frames`."""
    extension = os.path.splitext(out)[1].lower()
    if extension not in IMAGES:
        raise InputError(f"render output {out} must end in {', '.join(IMAGES)}")
    if every < 1 or samples < 1 or min(size) < 16 or (max_frames is not None and max_frames < 1):
        raise InputError(f"--every, --samples and --frames must be positive and --size at least 16 pixels, got "
                         f"{every}, {samples}, {max_frames} and {list(size)}")
    if extension == ".mp4" and (size[0] % 2 or size[1] % 2):
        raise InputError(f"an MP4 (H.264) needs an even width and height, got --size {size[0]} {size[1]}")
    stage = open_stage(usd)
    first, last = int(stage.GetStartTimeCode()), int(stage.GetEndTimeCode())
    start = first if start is None else start
    if not first <= start <= last:
        raise InputError(f"--start {start} is outside the stage's frames {first}..{last}")
    frames = list(range(start, last + 1, every))[:1 if extension == ".png" else max_frames]
    fps = stage.GetFramesPerSecond() / every
    with tempfile.TemporaryDirectory(prefix="regail-render-") as directory:
        arguments = ["--render", directory, "--frames", *map(str, frames), "--size", *map(str, size), "--samples", str(samples)]
        if extension == ".mp4":
            arguments += ["--movie", os.path.abspath(out), "--movie-fps", str(fps)]
        run_blender(usd, arguments)
        pictures = [os.path.join(directory, f"{frame:06d}.png") for frame in frames]
        if extension == ".png":
            shutil.move(pictures[0], out)
        elif extension == ".gif":
            from PIL import Image

            # one palette per frame without dithering: flat colours stay flat (and the file small)
            images = [Image.open(path).convert("RGB").quantize(dither=Image.Dither.NONE) for path in pictures]
            images[0].save(out, save_all=True, append_images=images[1:], duration=round(1000.0 / fps), loop=0)
    return {"usd": usd, "out": out, "frames": len(frames), "first_frame": frames[0], "fps": fps, "size": list(size)}

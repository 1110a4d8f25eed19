"""Our clip format: the `Clip` (q per frame, finite-difference velocities, resampling, kinematic
playback) and its JSON file.

A clip stores q per frame in the character's layout (root position, root quaternion w,x,y,z, Euler
angles in the character's DOF order). A looping clip is "open": the frame after the last is the
first one again, with the root shifted by `loop_offset` (one cycle's advance), so a loop of T frames
lasts T / fps seconds. The format is documented in characters/README.md, "Clip format".
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field

import numpy as np

from ..character import CHARACTER_DIR, Character
from ...errors import InputError
from ..kinematics import evaluate
from ..rotations import quat_to_matrix, quat_multiply, quat_conjugate, quat_log, slerp
from .checks import SEAM_BLEND_FRAMES, Check, ValidationReport, blend_seams, validate


FORMAT = "warp-regail-clip"
VERSION = 1
GROUND = ("lowest", "feet", "none")


class ClipError(InputError):
    """A clip file is malformed, does not fit its character, or fails validation."""


@dataclass
class ClipOptions:
    """How a clip is read and checked (the `train.py clip` flags)."""

    strict: bool = True  # raise ClipError when an error check fails (unusable clip)
    warnings_fatal: bool = False  # ... or any check (train.py clip --strict)
    blend_seams: bool = True  # importers: blend a clip's seams (checks.blend_seams); our own format is never changed
    stance_height_m: float | None = None  # stance thresholds; None: scaled with the clip (checks.stance_thresholds)
    stance_speed_m_s: float | None = None
    # Importers that fit the clip to the character: z = 0 at the clip's lowest foot point ("lowest"), at the
    # lower foot in every frame ("feet": a foot-height correction for walks whose mocap feet hover or dig
    # in), or the file's heights ("none").
    ground: str = "lowest"

    def __post_init__(self):
        if self.ground not in GROUND:
            raise ClipError(f"ground must be one of {', '.join(GROUND)}, got {self.ground!r}")
        for name in ("stance_height_m", "stance_speed_m_s"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ClipError(f"{name} must be positive, got {value}")


# ---------------------------------------------------------------------------------------------
# The clip


@dataclass
class Clip:
    """One reference motion: q per frame at a fixed rate. Angles (T, character.num_dofs) in the
    character's DOF order; root linear quantities in metres, world frame (z up)."""

    character: str
    joints: list  # [(joint name, [hinge names])] in the character's order: the layout of joint_angles
    fps: float
    loop: bool
    root_pos: np.ndarray  # (T, 3) m
    root_quat: np.ndarray  # (T, 4) w, x, y, z
    joint_angles: np.ndarray  # (T, num_dofs) rad
    loop_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))  # root shift per cycle (m)
    source: str = ""
    notes: list = field(default_factory=list)  # importer remarks: clamping, ignored joints, fitting
    report: "ValidationReport | None" = None

    @property
    def num_frames(self) -> int:
        return len(self.root_pos)

    @property
    def dt(self) -> float:
        return 1.0 / self.fps

    @property
    def duration(self) -> float:
        """Seconds covered: T / fps for a loop (the wrap step included), (T - 1) / fps otherwise."""
        return (self.num_frames if self.loop else self.num_frames - 1) / self.fps

    def q(self) -> np.ndarray:
        """(T, nq): root position, root quaternion w,x,y,z, joint angles."""
        return np.concatenate([self.root_pos, self.root_quat, self.joint_angles], axis=1)

    def _neighbours(self):
        """q of the frames before and after each frame (a loop wraps with loop_offset; an open clip
        repeats its end frames), and the time between them."""
        q = self.q()
        before, after = np.roll(q, 1, axis=0), np.roll(q, -1, axis=0)
        span = np.full(len(q), 2.0 * self.dt)
        if self.loop:
            before[0, :3] -= self.loop_offset
            after[-1, :3] += self.loop_offset
        else:
            before[0], after[-1] = q[0], q[-1]
            span[0] = span[-1] = self.dt
        return before, after, span

    def qd(self) -> np.ndarray:
        """(T, nv) central finite differences in MuJoCo's convention: root linear velocity in world,
        root angular velocity in the root frame, angle rates."""
        q = self.q()
        before, after, span = self._neighbours()
        qd = np.empty((len(q), q.shape[1] - 1))
        qd[:, :3] = (after[:, :3] - before[:, :3]) / span[:, None]
        # World-frame rotation from the frame before to the frame after, then into the root frame.
        world = quat_log(quat_multiply(after[:, 3:7], quat_conjugate(before[:, 3:7]))) / span[:, None]
        qd[:, 3:6] = np.einsum("nji,nj->ni", quat_to_matrix(q[:, 3:7]), world)
        qd[:, 6:] = (after[:, 7:] - before[:, 7:]) / span[:, None]
        return qd

    def sample(self, times) -> np.ndarray:
        """q (N, nq) at arbitrary times (s): root position and angles linear, root orientation slerp.
        A loop repeats forever (the root advancing by loop_offset per cycle); an open clip holds its
        end frames."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        q = self.q()
        cycles = np.zeros(len(times))
        if self.loop:
            cycles = np.floor(times / self.duration)
            local = (times - cycles * self.duration) * self.fps
            extended = np.concatenate([q, q[:1]])
            extended[-1, :3] += self.loop_offset
        else:
            local = np.clip(times * self.fps, 0.0, self.num_frames - 1)
            extended = np.concatenate([q, q[-1:]])
        index = np.minimum(np.floor(local).astype(int), len(extended) - 2)
        t = local - index
        a, b = extended[index], extended[index + 1]
        out = a + (b - a) * t[:, None]
        out[:, 3:7] = slerp(a[:, 3:7], b[:, 3:7], t)
        out[:, :3] += cycles[:, None] * self.loop_offset
        return out

    def resample(self, fps: float) -> "Clip":
        """The clip at another rate. A loop keeps its period exactly, so its new rate is the nearest
        one that fits a whole number of frames into the period."""
        if not fps > 0:
            raise ValueError(f"fps must be positive, got {fps}")
        if self.loop:
            count = max(1, int(round(self.duration * fps)))
            times, new_fps = np.arange(count) * (self.duration / count), count / self.duration
        else:
            count = int(math.floor(self.duration * fps + 1e-9)) + 1
            times, new_fps = np.arange(count) / fps, fps
        q = self.sample(times)
        return Clip(self.character, self.joints, new_fps, self.loop, q[:, :3], q[:, 3:7], q[:, 7:],
                    self.loop_offset.copy(), self.source, list(self.notes))


def playback(clip: Clip, character: Character) -> dict:
    """Kinematic playback on the kernels: per-frame link poses and velocities (world frame), from
    the clip's q and its finite-difference qd. Keys as warp_regail.kinematics.evaluate."""
    return evaluate(character, clip.q(), clip.qd())


# ---------------------------------------------------------------------------------------------
# Our JSON format


def bundled_clip_path(character: Character) -> str | None:
    """The walk cycle shipped with a bundled character (characters/<name>_walk.json); None for a
    character file of one's own, whatever its model name."""
    path = os.path.join(CHARACTER_DIR, f"{character.name}_walk.json")
    ours = os.path.abspath(os.path.join(CHARACTER_DIR, f"{character.name}.xml")) == os.path.abspath(character.path)
    return path if ours and os.path.exists(path) else None


def joint_layout(character: Character) -> list:
    """[(joint name, [hinge names])] in the character's DOF order."""
    return [(joint.name, list(joint.dof_names)) for joint in character.joints]


def save_clip(clip: Clip, path: str):
    """Write `clip` as JSON, atomically (a temporary file in the same folder, then a rename)."""
    joints, dof_names, start = {}, {}, 0
    for name, hinges in clip.joints:
        joints[name] = clip.joint_angles[:, start: start + len(hinges)]
        dof_names[name] = hinges
        start += len(hinges)

    def rows(array):  # one frame per line: readable and diffable
        return "[\n    " + ",\n    ".join(json.dumps([float(v) for v in row]) for row in array) + "\n  ]"
    parts = [
        f'  "format": {json.dumps(FORMAT)}',
        f'  "version": {VERSION}',
        f'  "character": {json.dumps(clip.character)}',
        f'  "source": {json.dumps(clip.source)}',
        f'  "fps": {json.dumps(float(clip.fps))}',
        f'  "loop": {json.dumps(bool(clip.loop))}',
        f'  "loop_offset": {json.dumps([float(v) for v in clip.loop_offset])}',
        f'  "dof_names": {json.dumps(dof_names)}',
        f'  "root_pos": {rows(clip.root_pos)}',
        f'  "root_quat": {rows(clip.root_quat)}',
        '  "joints": {\n' + ",\n".join(f'  {json.dumps(name)}: {rows(block)}' for name, block in joints.items()) + "\n  }",
    ]
    write_atomically(path, "{\n" + ",\n".join(parts) + "\n}\n")


def write_atomically(path: str, text: str):
    """Write a temporary file next to `path`, then rename it: readers never see half a file."""
    handle, temporary = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)), prefix=".tmp-")
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp makes 0600; a clip is an ordinary file
        with os.fdopen(handle, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.remove(temporary)
        raise


def _field(data: dict, key: str, path: str, kind=None):
    if key not in data:
        raise ClipError(f"{path}: missing field '{key}'")
    value = data[key]
    if kind is not None and not isinstance(value, kind):
        raise ClipError(f"{path}: field '{key}' must be {kind.__name__ if isinstance(kind, type) else 'a number'}, "
                        f"got {type(value).__name__}")
    return value


def _matrix(value, path: str, key: str, frames: int | None, width: int) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ClipError(f"{path}: field '{key}' must be a list of lists of numbers") from None
    if array.ndim != 2 or array.shape[1] != width or (frames is not None and len(array) != frames):
        expected = f"({frames if frames is not None else 'T'}, {width})"
        raise ClipError(f"{path}: field '{key}' has shape {array.shape}, expected {expected}")
    bad = np.argwhere(~np.isfinite(array))
    if len(bad):
        raise ClipError(f"{path}: field '{key}' frame {bad[0][0]}: non-finite number {array[tuple(bad[0])]}")
    return array


def load_clip(path: str, character: Character, options: ClipOptions | None = None) -> Clip:
    """Read a clip in our format onto `character` and validate it (clip.report); `options` (default
    ClipOptions()) says which failed checks raise ClipError, naming the file and the checks."""
    try:
        with open(path) as f:
            data = json.load(f)
    except json.JSONDecodeError as error:
        raise ClipError(f"{path}:{error.lineno}: not valid JSON ({error.msg})") from None
    if not isinstance(data, dict):
        raise ClipError(f"{path}: the top level must be a JSON object")
    if data.get("format") != FORMAT:
        raise ClipError(f"{path}: field 'format' must be '{FORMAT}', got {data.get('format')!r}")
    if data.get("version") != VERSION:
        raise ClipError(f"{path}: field 'version' {data.get('version')!r} is not supported (this reader: {VERSION})")
    fps = _field(data, "fps", path, (int, float))
    if isinstance(fps, bool) or not (math.isfinite(fps) and fps > 0):
        raise ClipError(f"{path}: field 'fps' must be a positive number, got {fps!r}")
    loop = _field(data, "loop", path, bool)
    root_pos = _matrix(_field(data, "root_pos", path), path, "root_pos", None, 3)
    frames = len(root_pos)
    if frames < 2:
        raise ClipError(f"{path}: field 'root_pos' has {frames} frame(s); a clip needs at least 2")
    root_quat = _matrix(_field(data, "root_quat", path), path, "root_quat", frames, 4)
    norms = np.linalg.norm(root_quat, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-3)
    if len(bad):
        raise ClipError(f"{path}: field 'root_quat' frame {bad[0]}: not a unit quaternion (norm {norms[bad[0]]:.6g})")
    root_quat = root_quat / norms[:, None]
    loop_offset = np.zeros(3)
    if loop:
        loop_offset = _matrix([_field(data, "loop_offset", path)], path, "loop_offset", 1, 3)[0]

    joints = _field(data, "joints", path, dict)
    dof_names = data.get("dof_names", {})
    if not isinstance(dof_names, dict):
        raise ClipError(f"{path}: field 'dof_names' must be an object of joint name -> list of hinge names")
    known = {joint.name for joint in character.joints}
    for name in joints:
        if name not in known:
            raise ClipError(f"{path}: field 'joints': unknown joint name '{name}' (character '{character.name}' "
                            f"has {', '.join(sorted(known))})")
    angles = np.zeros((frames, character.num_dofs))
    for joint in character.joints:
        if joint.name not in joints:
            raise ClipError(f"{path}: field 'joints': joint '{joint.name}' of character '{character.name}' is missing")
        key = f"joints.{joint.name}"
        block = _matrix(joints[joint.name], path, key, frames, joint.num_dofs)
        if joint.name in dof_names and list(dof_names[joint.name]) != list(joint.dof_names):
            raise ClipError(f"{path}: field 'dof_names.{joint.name}' is {dof_names[joint.name]}, but the character's "
                            f"hinges are {joint.dof_names} (angles would land on the wrong axes)")
        angles[:, joint.dof_start: joint.dof_start + joint.num_dofs] = block
    clip = Clip(str(data.get("character", character.name)), joint_layout(character), float(fps), loop, root_pos,
                root_quat, angles, loop_offset, str(data.get("source", "")))
    return _finish(clip, character, path, options or ClipOptions(), imported=False)


def _finish(clip: Clip, character: Character, path: str, options: ClipOptions, imported: bool = True) -> Clip:
    """Blend an imported loop's seam (noted, and kept as a warning: the file's own loop jumps), validate,
    and raise as `options` say."""
    seams = blend_seams(clip, character) if imported and options.blend_seams else []
    if seams:
        clip.notes.append(f"blended {len(seams)} seams over {SEAM_BLEND_FRAMES} frames on each side: " + "; ".join(seams))
    clip.report = validate(clip, character, options.stance_height_m, options.stance_speed_m_s)
    if seams:
        clip.report.checks.append(Check("seams", False, f"the file jumps at {len(seams)} seams ({'; '.join(seams)}): "
                                                        f"blended over {SEAM_BLEND_FRAMES} frames on each side"))
    fatal = clip.report.failures() if options.warnings_fatal else clip.report.errors()
    if options.strict and fatal:
        raise ClipError(f"{path}: validation failed: " + "; ".join(c.message for c in fatal))
    return clip

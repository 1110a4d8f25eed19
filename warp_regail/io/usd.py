"""USD export of clips and rollouts.

`Recorder` buffers per-frame data on the simulator's device (one device copy per recorded channel
and frame, no host transfer) and `Recorder.save` writes one stage at the end: binary crate for
`.usd`/`.usdc`, text for `.usda`. Layout:

    /World                                   defaultPrim; Z up, 1 m per unit, tcps = fps = export fps
      Looks/<colour>                         UsdPreviewSurface materials
      Terrain                                static Mesh (optional; or c<i>_terrain per env)
      Characters/c<i>                        one Xform per recorded env (customLayerData "envs" maps i to
                                             the env index), static env offset;
                                             regail:stiffness / regail:damping float[] per frame
        c<i>_<link>                          world pose of the link: double3 translate + quatd orient
          c<i>_<shape>                       static Capsule / Sphere / Cube = the collision shape
        c<i>_goal_velocity, c<i>_goal_facing arrows (+x, length = |vector|) at the root link
        c<i>_projectile<k>                   thrown cubes: pose per frame, visibility when in flight

With `skel=True` (`export --skel`, `play --skel`) the links are UsdSkel instead, for retargeting
(usd_skel.py: its layout).

Links are siblings (world-space poses, not nested), prim names are unique over the whole stage
(Blender's object names are global) and time codes are frame numbers. The structure is authored
with the Usd schema API (a few hundred prims; usd_prims.py: the gprims, arrows, meshes and materials
both layouts use); the time samples, which are the bulk, go straight into the Sdf layer with no stage
attached, and the layer is exported to a temporary file in the target directory that is renamed over
`path` only once complete.
"""

from __future__ import annotations

import os
import secrets

import numpy as np
import warp as wp
from pxr import Gf, Sdf, Usd, UsdGeom, UsdPhysics, Vt

from ..assets.character import Character
from ..errors import InputError
from ..assets.kinematics import evaluate
from .usd_prims import _animated_xform, _arrow, _look, _Looks, _mesh, _Names, _shape, _visibility
from .usd_skel import _skeleton

EXTENSIONS = (".usd", ".usdc", ".usda")
COLOURS = {
    "body": [(0.80, 0.55, 0.35), (0.35, 0.55, 0.80), (0.45, 0.72, 0.40), (0.75, 0.40, 0.65)],
    "goal_velocity": (0.10, 0.75, 0.20),
    "goal_facing": (0.15, 0.35, 0.90),
    "projectile": (0.85, 0.15, 0.10),
    "terrain": (0.55, 0.55, 0.52),
}
# Channels `record` takes besides the link poses.
CHANNELS = ("stiffness", "damping", "target_velocity", "facing", "projectile_transform", "projectile_active")


class Recorder:
    """Buffers `capacity` frames of the envs `envs` on the device, then writes them with `save`.

    Every `record` call appends one frame. `link_transform` is the simulator's (num_envs, num_links)
    Warp array of wp.transform (x, y, z, qx, qy, qz, qw); numpy arrays shaped (num_envs, num_links, 7)
    are taken too (a host copy; wrap torch tensors with wp.from_torch on the right stream). The
    optional channels, given on the first frame and then
    on every frame: `stiffness`, `damping` (num_envs, num_dofs) servo gains (N·m/rad, N·m·s/rad);
    `target_velocity`, `facing` (num_envs, 2 or 3) world goal vectors drawn as arrows;
    `projectile_transform` (num_envs, num_cubes) wp.transform and `projectile_active`
    (num_envs, num_cubes), non-zero while a cube is in flight. Each channel's buffer is allocated
    once, on the first frame, on the source's device."""

    def __init__(self, character: Character, capacity: int, fps: float, envs=(0,)):
        if capacity < 1:
            raise InputError(f"recorder capacity must be at least 1 frame, got {capacity}")
        if not fps > 0:
            raise InputError(f"export fps must be positive, got {fps}")
        envs = [int(e) for e in envs]
        if not envs or min(envs) < 0 or len(set(envs)) != len(envs):
            raise InputError(f"envs {envs} must be distinct non-negative env indices, at least one")
        self.character = character
        self.capacity = int(capacity)
        self.fps = float(fps)
        self.envs = envs
        self.num_frames = 0
        self.buffers: dict[str, wp.array] = {}
        # Contiguous runs of recorded envs, (first row in the buffer, first env, count): one copy each.
        self.runs = []
        for row, env in enumerate(envs):
            if self.runs and self.runs[-1][1] + self.runs[-1][2] == env:
                first_row, first_env, count = self.runs[-1]
                self.runs[-1] = (first_row, first_env, count + 1)
            else:
                self.runs.append((row, env, 1))

    def record(self, link_transform, **channels):
        if self.num_frames >= self.capacity:
            raise InputError(f"recorder is full: capacity is {self.capacity} frames (raise it or save first)")
        unknown = set(channels) - set(CHANNELS)
        if unknown:
            raise InputError(f"record() got unknown channels {sorted(unknown)}; known: {', '.join(CHANNELS)}")
        given = {"link_transform": _as_warp(link_transform, "link_transform", transform=True)}
        for name, value in channels.items():
            if value is not None:
                given[name] = _as_warp(value, name, transform=name == "projectile_transform")
        if self.num_frames == 0:
            self._allocate(given)
        elif set(given) != set(self.buffers):
            raise InputError(f"frame {self.num_frames} records {sorted(given)}, frame 0 recorded "
                             f"{sorted(self.buffers)}: give the same channels on every frame")
        for name, source in given.items():
            buffer = self.buffers[name]
            if source.dtype != buffer.dtype or source.shape[1:] != buffer.shape[2:]:
                raise InputError(f"{name} on frame {self.num_frames} has shape {source.shape} of "
                                 f"{wp.types.type_repr(source.dtype)}, frame 0 had (num_envs,) + {buffer.shape[2:]} of "
                                 f"{wp.types.type_repr(buffer.dtype)}")
            if source.shape[0] <= max(self.envs):
                raise InputError(f"{name} has {source.shape[0]} envs, the recorder records env {max(self.envs)}")
            # Flat element offsets into contiguous arrays: slicing views per frame costs more than the copy.
            width = buffer.size // (self.capacity * len(self.envs))
            for row, env, count in self.runs:
                wp.copy(buffer, source, dest_offset=(self.num_frames * len(self.envs) + row) * width,
                        src_offset=env * width, count=count * width)
        self.num_frames += 1

    def _allocate(self, given: dict):
        links = given["link_transform"]
        if links.ndim != 2 or links.shape[1] != self.character.num_links:
            raise InputError(f"link_transform has shape {links.shape}, expected (num_envs, {self.character.num_links}) "
                             f"for character '{self.character.name}'")
        widths = {"stiffness": (self.character.num_dofs,), "damping": (self.character.num_dofs,),
                  "target_velocity": ((2,), (3,)), "facing": ((2,), (3,))}
        for name in ("stiffness", "damping"):
            if name in given and given[name].shape[1:] != widths[name]:
                raise InputError(f"{name} has shape {given[name].shape}, "
                                 f"expected (num_envs, {self.character.num_dofs})")
        for name in ("target_velocity", "facing"):
            if name in given and given[name].shape[1:] not in widths[name]:
                raise InputError(f"{name} has shape {given[name].shape}, expected (num_envs, 2) or (num_envs, 3)")
        if ("projectile_transform" in given) != ("projectile_active" in given):
            raise InputError("projectile_transform and projectile_active go together")
        cubes = [given[name].shape[1:] for name in ("projectile_transform", "projectile_active") if name in given]
        if len(cubes) == 2 and cubes[0] != cubes[1]:
            raise InputError(f"projectile_transform (num_envs,) + {cubes[0]} and projectile_active (num_envs,) + "
                             f"{cubes[1]} disagree on the number of cubes")
        for name, source in given.items():
            self.buffers[name] = wp.zeros((self.capacity, len(self.envs)) + source.shape[1:], dtype=source.dtype,
                                          device=source.device)

    def frames(self) -> dict:
        """The recorded frames on the host: {channel: (num_frames, num_recorded_envs, ...)} float64;
        link_transform and projectile_transform as (..., 7) x, y, z, qx, qy, qz, qw."""
        return {name: buffer.numpy()[:self.num_frames].astype(np.float64) for name, buffer in self.buffers.items()}

    def save(self, path: str, env_offsets=None, terrain=None, projectile_half_extent: float = 0.1,
             metadata: dict | None = None, skel: bool = False) -> str:
        """Write the recorded frames to `path` (.usd / .usdc crate, .usda text).

        env_offsets: (num_recorded_envs, 3) static translation of each env (m), to spread them apart;
        terrain: (points (N, 3), faces (F, k) vertex indices), e.g. from `heightfield_mesh`, one mesh
        in world, or a list of them, one per recorded env, that move with the env's offset;
        metadata: extra customLayerData entries (str, int, float); skel: the links as a UsdSkel
        skeleton and animation with the shapes bound to its joints instead of one Xform per link."""
        if self.num_frames == 0:
            raise InputError(f"nothing to write to {path}: the recorder holds no frames")
        offsets = np.zeros((len(self.envs), 3)) if env_offsets is None else np.asarray(env_offsets, dtype=np.float64)
        if offsets.shape != (len(self.envs), 3):
            raise InputError(f"env_offsets has shape {offsets.shape}, expected ({len(self.envs)}, 3)")
        if isinstance(terrain, list):
            if len(terrain) != len(self.envs):
                raise InputError(f"{len(terrain)} terrain meshes for {len(self.envs)} recorded envs")
            terrain = [_check_terrain(*mesh) for mesh in terrain]
        elif terrain is not None:
            terrain = _check_terrain(*terrain)
        if not projectile_half_extent > 0:
            raise InputError(f"projectile_half_extent must be positive, got {projectile_half_extent}")
        frames = self.frames()
        return _write_atomically(path, lambda layer: _author(layer, self, frames, offsets, terrain,
                                                             projectile_half_extent, metadata or {}, skel))


def export_clip(character: Character, q_frames: np.ndarray, fps: float, path: str, **save_options) -> str:
    """Write a reference clip, (T, nq) generalised coordinates at `fps`, as link poses from FK."""
    q = np.asarray(q_frames, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != character.nq:
        raise InputError(f"clip frames have shape {q.shape}, expected (num_frames, {character.nq}) for character "
                         f"'{character.name}'")
    if len(q) == 0:
        raise InputError(f"nothing to write to {path}: the clip has no frames")
    poses = evaluate(character, q)
    transforms = np.concatenate([poses["link_pos"], poses["link_quat"][..., [1, 2, 3, 0]]], axis=-1)
    frames = wp.array(transforms.astype(np.float32), dtype=wp.transform, device="cpu")
    recorder = Recorder(character, len(q), fps)
    for t in range(len(q)):
        recorder.record(frames[t:t + 1])
    return recorder.save(path, **save_options)


def heightfield_mesh(heights: np.ndarray, cell_size: float, origin=(0.0, 0.0)):
    """A heightfield as the simulator's triangles (kernels/terrain.py): heights[i, j] (m) sits at
    x = origin[0] + j·cell_size, y = origin[1] + i·cell_size, and each cell is split along its
    (x+1, y)-(x, y+1) diagonal. Returns (points (rows·cols, 3), faces (2·cells, 3)), counter-clockwise
    seen from above so that the normals point up."""
    heights = np.asarray(heights, dtype=np.float64)
    if heights.ndim != 2 or min(heights.shape) < 2:
        raise InputError(f"heightfield has shape {heights.shape}, expected (rows >= 2, cols >= 2)")
    if not cell_size > 0:
        raise InputError(f"heightfield cell size must be positive, got {cell_size}")
    rows, cols = heights.shape
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    points = np.stack([origin[0] + j * cell_size, origin[1] + i * cell_size, heights], axis=-1).reshape(-1, 3)
    corner = (i[:-1, :-1] * cols + j[:-1, :-1]).reshape(-1)
    right, up = corner + 1, corner + cols
    faces = np.concatenate([np.stack([corner, right, up], axis=-1), np.stack([up + 1, up, right], axis=-1)])
    return points, faces


# ---------------------------------------------------------------------------------------------
# Input checks


def _as_warp(value, name: str, transform: bool) -> wp.array:
    """A Warp array as it is, or a numpy array copied into one on the host."""
    if isinstance(value, wp.array):
        array = value
    else:
        value = np.asarray(value)
        if transform:
            array = wp.array(value.astype(np.float32), dtype=wp.transform, device="cpu")
        else:
            array = wp.array(value.astype(np.int32 if value.dtype.kind in "biu" else np.float32), device="cpu")
    if transform and array.dtype != wp.transform:
        raise InputError(f"{name} must hold wp.transform (or float (..., 7) x, y, z, qx, qy, qz, qw), got "
                         f"{wp.types.type_repr(array.dtype)}")
    if array.ndim < 1:
        raise InputError(f"{name} must be shaped (num_envs, ...), got a scalar")
    return array if array.is_contiguous else array.contiguous()


def _check_terrain(points, faces):
    points = np.asarray(points, dtype=np.float64)
    faces = np.asarray(faces)
    if points.ndim != 2 or points.shape[1] != 3 or not len(points):
        raise InputError(f"terrain points have shape {points.shape}, expected (N, 3)")
    if faces.ndim != 2 or faces.shape[1] < 3 or faces.dtype.kind not in "iu" or not len(faces):
        raise InputError(f"terrain faces have shape {faces.shape} of {faces.dtype}, expected (F, k >= 3) integers")
    if faces.min() < 0 or faces.max() >= len(points):
        raise InputError(f"terrain faces index vertices {faces.min()}..{faces.max()}, the mesh has {len(points)}")
    if not np.all(np.isfinite(points)):
        raise InputError("terrain points are not all finite")
    return points, faces


# ---------------------------------------------------------------------------------------------
# Writing


def _write_atomically(path: str, author) -> str:
    """Author a new layer and export it to a temporary file beside `path`, renamed over it at the end,
    so that a failure leaves neither a partial file nor a stray temporary."""
    path = os.path.abspath(path)
    stem, extension = os.path.splitext(path)
    extension = extension.lower()
    if extension not in EXTENSIONS:
        raise InputError(f"USD output {path} must end in {', '.join(EXTENSIONS)}")
    directory = os.path.dirname(path)
    if not os.path.isdir(directory):
        raise FileNotFoundError(f"cannot write {path}: directory {directory} does not exist")
    if os.path.isdir(path):
        raise IsADirectoryError(f"cannot write {path}: it is a directory")
    if not os.access(directory, os.W_OK):
        raise PermissionError(f"cannot write {path}: directory {directory} is not writable")
    layer = Sdf.Layer.CreateAnonymous(extension)
    author(layer)
    # USD creates the file itself (with the process umask's mode; mkstemp would leave it 0600)
    temporary = os.path.join(directory, f".{os.path.basename(stem)}.{os.getpid()}-{secrets.token_hex(4)}{extension}")
    try:
        arguments = {"format": "usda" if extension == ".usda" else "usdc"}
        if not layer.Export(temporary, args=arguments):
            raise OSError(f"cannot write {path}: USD failed to export the layer")
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.remove(temporary)
        raise
    return path


def _author(layer: Sdf.Layer, recorder: Recorder, frames: dict, offsets, terrain, half_extent: float, metadata: dict,
            skel: bool):
    character = recorder.character
    num_frames, num_envs = frames["link_transform"].shape[:2]
    stage = Usd.Stage.Open(layer)
    layer.defaultPrim = "World"
    layer.timeCodesPerSecond = recorder.fps
    layer.framesPerSecond = recorder.fps
    layer.startTimeCode = 0
    layer.endTimeCode = num_frames - 1
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdPhysics.SetStageKilogramsPerUnit(stage, 1.0)
    layer.customLayerData = {"generator": "warp_regail", "character": character.name,
                             "envs": Vt.IntArray(recorder.envs), **metadata}
    UsdGeom.Xform.Define(stage, "/World")
    looks = _Looks(stage)
    names = _Names()
    samples = []  # (attribute path, values (num_frames, ...)) written after the stage is released

    if isinstance(terrain, tuple):
        _mesh(stage, f"/World/{names('Terrain')}", *terrain, looks("terrain", COLOURS["terrain"]))

    UsdGeom.Scope.Define(stage, "/World/Characters")
    links = frames["link_transform"]
    dof_names = [name for joint in character.joints for name in joint.dof_names]
    for e in range(num_envs):
        prefix = f"c{e}"
        root = UsdGeom.Xform.Define(stage, f"/World/Characters/{names(prefix)}")
        root.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*offsets[e]))
        root_path = root.GetPath()
        body = looks(f"body{e % len(COLOURS['body'])}", COLOURS["body"][e % len(COLOURS["body"])])
        if isinstance(terrain, list):
            _mesh(stage, root_path.AppendChild(names(f"{prefix}_terrain")), *terrain[e],
                  looks("terrain", COLOURS["terrain"]))
        if skel:
            samples += _skeleton(stage, root_path.AppendChild(names(f"{prefix}_skel")), prefix, character, links[:, e], body,
                                 names)
        else:
            link_names = [names(f"{prefix}_{link.name}") for link in character.links]  # before shapes take names
            for link_index, link_name in enumerate(link_names):
                path = root_path.AppendChild(link_name)
                samples += _animated_xform(stage, path, links[:, e, link_index])
                for shape in character.shapes:
                    if shape.link == link_index:
                        _shape(stage, path.AppendChild(names(f"{prefix}_{shape.name}")), shape, body)
        for name in ("stiffness", "damping"):
            if name in frames:
                attribute = root.GetPrim().CreateAttribute(f"regail:{name}", Sdf.ValueTypeNames.FloatArray, custom=True)
                unit = "N·m/rad" if name == "stiffness" else "N·m·s/rad"
                attribute.SetDocumentation(f"servo {name} per DOF ({unit}), in the order of regail:dofNames")
                samples.append((attribute.GetPath(), [Vt.FloatArray.FromNumpy(row) for row in
                                                      frames[name][:, e].astype(np.float32)]))
        if "stiffness" in frames or "damping" in frames:
            root.GetPrim().CreateAttribute("regail:dofNames", Sdf.ValueTypeNames.TokenArray, custom=True,
                                           variability=Sdf.VariabilityUniform).Set(dof_names)
        for name in ("target_velocity", "facing"):
            if name in frames:
                arrow = "goal_velocity" if name == "target_velocity" else "goal_facing"
                path = root_path.AppendChild(names(f"{prefix}_{arrow}"))
                samples += _arrow(stage, path, links[:, e, 0, :3], frames[name][:, e], looks(arrow, COLOURS[arrow]),
                                  names)
        if "projectile_transform" in frames:
            samples += _projectiles(stage, root_path, prefix, frames, e, half_extent, looks, names)
    del stage  # no stage listens to the layer while the samples go in
    _write_samples(layer, samples, num_frames)


def _projectiles(stage, root_path, prefix, frames: dict, e: int, half_extent: float, looks, names) -> list:
    """Env e's thrown cubes, one animated Xform each holding its cube; returns their time samples."""
    samples = []
    cube_look = looks("projectile", COLOURS["projectile"])
    for k in range(frames["projectile_transform"].shape[2]):
        path = root_path.AppendChild(names(f"{prefix}_projectile{k}"))
        active = frames["projectile_active"][:, e, k] != 0
        # Scale 0 while not in flight too: Blender's importer ignores animated visibility.
        samples += _animated_xform(stage, path, frames["projectile_transform"][:, e, k], scale=active * 1.0)
        cube = UsdGeom.Cube.Define(stage, path.AppendChild(names(f"{path.name}_geom")))
        cube.CreateSizeAttr(2.0 * half_extent)
        cube.CreateExtentAttr([Gf.Vec3f(-half_extent), Gf.Vec3f(half_extent)])
        _look(cube, cube_look)
        samples += _visibility(stage.GetPrimAtPath(path), active)
    return samples


def _write_samples(layer: Sdf.Layer, samples: list, num_frames: int):
    """(attribute path, values) into the layer's specs: one value per frame, or sparse {time: value}."""
    times = np.arange(num_frames, dtype=np.float64).tolist()
    with Sdf.ChangeBlock():
        for path, values in samples:
            spec = layer.GetAttributeAtPath(path)
            if isinstance(values, dict):  # sparse samples: {time: value}
                for time, value in values.items():
                    spec.SetTimeSample(time, value)
            else:
                list(map(spec.SetTimeSample, times, values))

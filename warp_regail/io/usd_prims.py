"""The prims of a USD export that both layouts use (usd.py: one Xform per link; usd_skel.py: UsdSkel):
stage-wide unique prim names, animated Xforms and visibility as time samples (returned, for usd.py to
write into the layer), the collision shapes' gprims, goal arrows, meshes and their materials."""

from __future__ import annotations

import numpy as np
from pxr import Gf, Sdf, Tf, UsdGeom, UsdShade, Vt

MAX_NAME = 63  # Blender truncates longer object names, which would make them collide
ARROW_SHAFT = (0.8, 0.02)  # length, radius of a unit arrow (m); the head fills the rest
ARROW_HEAD = (0.2, 0.05)


class _Names:
    """Valid, stage-wide unique prim names no longer than Blender's object-name limit."""

    def __init__(self):
        self.used = set()

    def __call__(self, name: str) -> str:
        base = Tf.MakeValidIdentifier(name)[:MAX_NAME]
        unique, k = base, 1
        while unique in self.used:
            suffix = f"_{k}"
            unique, k = base[:MAX_NAME - len(suffix)] + suffix, k + 1
        self.used.add(unique)
        return unique


def _animated_xform(stage, path, transforms, scale=None):
    """An Xform whose translate (double3) and orient (quatd) follow `transforms` (T, 7) xyz + xyzw,
    and, given `scale` (T,), a uniform scale."""
    xform = UsdGeom.Xform.Define(stage, path)
    translate = xform.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble)
    orient = xform.AddOrientOp(UsdGeom.XformOp.PrecisionDouble)
    quat = transforms[:, 3:7] / np.linalg.norm(transforms[:, 3:7], axis=1, keepdims=True)
    # Vt's quaternion arrays store (i, j, k, real): Warp's x, y, z, w order.
    samples = [(translate.GetAttr().GetPath(), Vt.Vec3dArray.FromNumpy(np.ascontiguousarray(transforms[:, :3]))),
               (orient.GetAttr().GetPath(), Vt.QuatdArray.FromNumpy(np.ascontiguousarray(quat)))]
    if scale is not None:
        scale_op = xform.AddScaleOp(UsdGeom.XformOp.PrecisionDouble)
        samples.append((scale_op.GetAttr().GetPath(), Vt.Vec3dArray.FromNumpy(np.repeat(scale[:, None], 3, axis=1))))
    return samples


def _visibility(prim, visible: np.ndarray):
    """Visibility samples where it changes (tokens are held between samples)."""
    attribute = UsdGeom.Imageable(prim).CreateVisibilityAttr()
    changes = np.flatnonzero(np.diff(visible.astype(np.int8), prepend=-1))
    tokens = {True: UsdGeom.Tokens.inherited, False: UsdGeom.Tokens.invisible}
    return [(attribute.GetPath(), {float(f): tokens[bool(visible[f])] for f in changes})]


def _shape(stage, path, shape, look):
    """A static gprim equal to the collision shape, posed in its link's frame."""
    if shape.kind == "capsule":
        radius, half_length = shape.size
        gprim = UsdGeom.Capsule.Define(stage, path)
        gprim.CreateAxisAttr(UsdGeom.Tokens.z)
        gprim.CreateRadiusAttr(float(radius))
        gprim.CreateHeightAttr(2.0 * float(half_length))  # USD's height excludes the caps
        half = np.array([radius, radius, half_length + radius])
    elif shape.kind == "sphere":
        gprim = UsdGeom.Sphere.Define(stage, path)
        gprim.CreateRadiusAttr(float(shape.size[0]))
        half = np.full(3, shape.size[0])
    else:
        gprim = UsdGeom.Cube.Define(stage, path)
        gprim.CreateSizeAttr(2.0)
        half = np.ones(3)
    gprim.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*shape.pos))
    w, x, y, z = shape.quat
    gprim.AddOrientOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Quatd(w, x, y, z))
    if shape.kind == "box":  # a size-2 cube scaled by the half extents
        gprim.AddScaleOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*shape.size))
    gprim.CreateExtentAttr([Gf.Vec3f(*(-half)), Gf.Vec3f(*half)])
    _look(gprim, look)
    return gprim


def _arrow(stage, path, origins, vectors, look, names):
    """An arrow along local +x scaled to |vector| (m) at `origins`, turned onto `vectors` (T, 2|3)."""
    vectors = np.concatenate([vectors, np.zeros((len(vectors), 3 - vectors.shape[1]))], axis=1)
    length = np.linalg.norm(vectors, axis=1)
    direction = np.divide(vectors, length[:, None], out=np.tile([1.0, 0.0, 0.0], (len(vectors), 1)),
                          where=length[:, None] > 1e-9)
    # Shortest rotation +x -> direction: (x, y, z, w) = (0, -dz, dy, 1 + dx), normalised; a half
    # turn about z where the direction is -x.
    quat = np.stack([np.zeros(len(direction)), -direction[:, 2], direction[:, 1], 1.0 + direction[:, 0]], axis=1)
    quat[quat[:, 3] < 1e-9] = [0.0, 0.0, 1.0, 0.0]
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    samples = _animated_xform(stage, path, np.concatenate([origins, quat], axis=1), scale=length)
    (shaft_length, shaft_radius), (head_length, head_radius) = ARROW_SHAFT, ARROW_HEAD
    for kind, schema, length_m, radius, start in (("shaft", UsdGeom.Cylinder, shaft_length, shaft_radius, 0.0),
                                                  ("head", UsdGeom.Cone, head_length, head_radius, shaft_length)):
        gprim = schema.Define(stage, path.AppendChild(names(f"{path.name}_{kind}")))
        gprim.CreateAxisAttr(UsdGeom.Tokens.x)
        gprim.CreateHeightAttr(length_m)
        gprim.CreateRadiusAttr(radius)
        gprim.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(start + 0.5 * length_m, 0.0, 0.0))
        gprim.CreateExtentAttr([Gf.Vec3f(-0.5 * length_m, -radius, -radius), Gf.Vec3f(0.5 * length_m, radius, radius)])
        _look(gprim, look)
    return samples


def _mesh(stage, path, points, faces, look):
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(faces), faces.shape[1], dtype=np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.reshape(-1).astype(np.int32)))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    low, high = points.min(axis=0), points.max(axis=0)
    mesh.CreateExtentAttr([Gf.Vec3f(*low), Gf.Vec3f(*high)])
    _look(mesh, look)


class _Looks:
    """One UsdPreviewSurface material per named colour, under /World/Looks."""

    def __init__(self, stage):
        self.stage, self.materials = stage, {}

    def __call__(self, name: str, colour) -> tuple:
        if name not in self.materials:
            UsdGeom.Scope.Define(self.stage, "/World/Looks")
            material = UsdShade.Material.Define(self.stage, f"/World/Looks/{name}")
            shader = UsdShade.Shader.Define(self.stage, material.GetPath().AppendChild("surface"))
            shader.CreateIdAttr("UsdPreviewSurface")
            shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*colour))
            shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.6)
            material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
            self.materials[name] = (material, Gf.Vec3f(*colour))
        return self.materials[name]


def _look(gprim, look):
    """Bind the material and set the same colour as constant displayColor (clients read either)."""
    material, colour = look
    UsdShade.MaterialBindingAPI.Apply(gprim.GetPrim()).Bind(material)
    gprim.CreateDisplayColorAttr([colour])

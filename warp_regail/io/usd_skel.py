"""UsdSkel export (`Recorder.save(skel=True)`, `export --skel`, `play --skel`): the links as a skeleton and its
animation, for retargeting, under each recorded env's Xform (usd.py: the rest of the stage):

      Characters/c<i>/c<i>_skel              SkelRoot
        c<i>_skeleton                        Skeleton: one joint per link (paths follow the link tree),
                                             bind transforms = rest pose (q = rest_q) in skeleton space,
                                             rest transforms = the same pose joint-local
        c<i>_animation                       SkelAnimation: joint-local translations (float3) and
                                             rotations (quatf) per frame, unit scales
        c<i>_<link>                          static Xform at the link's bind pose, holding its shapes,
                                             each rigidly bound to the link's joint (weight 1)
"""

from __future__ import annotations

import numpy as np
from pxr import Gf, UsdGeom, UsdSkel, Vt

from ..assets.character import Character
from ..assets.kinematics import evaluate
from ..assets.rotations import quat_conjugate, quat_multiply, quat_to_matrix
from .usd_prims import _Names, _shape


def joint_paths(character: Character) -> list:
    """UsdSkel joint paths, one per link: the valid link names along the tree, e.g. pelvis/torso/head."""
    paths, names = [], _Names()
    for link in character.links:
        name = names(link.name)
        paths.append(name if link.parent < 0 else f"{paths[link.parent]}/{name}")
    return paths


def joint_local(character: Character, transforms: np.ndarray) -> np.ndarray:
    """Link poses (..., L, 7) xyz + xyzw in world -> the same in the parent link's frame (the root's
    stays in world), as xyz + xyzw."""
    quat = transforms[..., [6, 3, 4, 5]] / np.linalg.norm(transforms[..., 3:7], axis=-1, keepdims=True)  # w, x, y, z
    parents = np.array([max(link.parent, 0) for link in character.links])
    has_parent = np.array([link.parent >= 0 for link in character.links])[:, None]
    inverse = quat_conjugate(quat[..., parents, :])
    local_quat = np.where(has_parent, quat_multiply(inverse, quat), quat)
    offset = transforms[..., :3] - transforms[..., parents, :3]
    local_pos = np.where(has_parent, np.einsum("...ij,...j->...i", quat_to_matrix(inverse), offset), transforms[..., :3])
    return np.concatenate([local_pos, local_quat[..., [1, 2, 3, 0]]], axis=-1)


def _matrices(transforms: np.ndarray) -> Vt.Matrix4dArray:
    """(L, 7) xyz + xyzw -> USD's row-vector matrices."""
    matrices = np.zeros((len(transforms), 4, 4))
    matrices[:, :3, :3] = np.swapaxes(quat_to_matrix(transforms[:, [6, 3, 4, 5]]), 1, 2)
    matrices[:, 3, :3], matrices[:, 3, 3] = transforms[:, :3], 1.0
    return Vt.Matrix4dArray.FromNumpy(matrices)


def _skeleton(stage, path, prefix, character, transforms, look, names):
    """A SkelRoot at `path` holding the skeleton, its animation of `transforms` (T, L, 7) and the
    collision shapes rigidly bound to the joints; returns the animation's time samples."""
    root = UsdSkel.Root.Define(stage, path)
    joints = joint_paths(character)
    rest = evaluate(character, character.rest_q())
    bind = np.concatenate([rest["link_pos"][0], rest["link_quat"][0][:, [1, 2, 3, 0]]], axis=-1)
    skeleton = UsdSkel.Skeleton.Define(stage, path.AppendChild(names(f"{prefix}_skeleton")))
    skeleton.CreateJointsAttr(joints)
    skeleton.CreateJointNamesAttr([link.name for link in character.links])
    skeleton.CreateBindTransformsAttr(_matrices(bind))
    skeleton.CreateRestTransformsAttr(_matrices(joint_local(character, bind)))
    animation = UsdSkel.Animation.Define(stage, path.AppendChild(names(f"{prefix}_animation")))
    animation.CreateJointsAttr(joints)
    animation.CreateScalesAttr(Vt.Vec3hArray([Gf.Vec3h(1.0)] * character.num_links))
    UsdSkel.BindingAPI.Apply(skeleton.GetPrim()).CreateAnimationSourceRel().SetTargets([animation.GetPath()])
    local = joint_local(character, transforms)
    quat = local[..., 3:7]
    # one hemisphere per joint from frame to frame, so that DCC tools interpolate the short way
    flips = np.cumprod(np.where(np.sum(quat[1:] * quat[:-1], axis=-1) < 0, -1.0, 1.0), axis=0)
    quat[1:] *= flips[..., None]
    samples = [(animation.CreateTranslationsAttr().GetPath(),
                [Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(frame, dtype=np.float32)) for frame in local[..., :3]]),
               (animation.CreateRotationsAttr().GetPath(),
                [Vt.QuatfArray.FromNumpy(np.ascontiguousarray(frame, dtype=np.float32)) for frame in quat])]
    cache = UsdGeom.XformCache()
    shaped = sorted({shape.link for shape in character.shapes})
    link_names = {link: names(f"{prefix}_{character.links[link].name}") for link in shaped}  # before shapes take names
    for link_index in shaped:
        shapes = [shape for shape in character.shapes if shape.link == link_index]
        xform = UsdGeom.Xform.Define(stage, path.AppendChild(link_names[link_index]))
        xform.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*bind[link_index, :3]))
        x, y, z, w = bind[link_index, 3:7]
        xform.AddOrientOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Quatd(w, x, y, z))
        for shape in shapes:
            gprim = _shape(stage, xform.GetPath().AppendChild(names(f"{prefix}_{shape.name}")), shape, look)
            binding = UsdSkel.BindingAPI.Apply(gprim.GetPrim())
            binding.CreateSkeletonRel().SetTargets([skeleton.GetPath()])
            binding.CreateJointIndicesPrimvar(True, 1).Set(Vt.IntArray([link_index]))
            binding.CreateJointWeightsPrimvar(True, 1).Set(Vt.FloatArray([1.0]))
            # the gprim's transform at bind time in skeleton space (the SkelRoot's own offset left out)
            relative, _ = cache.ComputeRelativeTransform(gprim.GetPrim(), root.GetPrim())
            binding.CreateGeomBindTransformAttr(relative)
    return samples

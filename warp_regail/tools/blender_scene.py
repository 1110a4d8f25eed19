"""A Blender scene from one of our USD files; runs under Blender's python (PyPI `bpy`, its own venv),
started by warp_regail/tools/dcc.py (`train.py blender`, `train.py render`). It imports nothing of
warp_regail (that venv has no Warp or torch):

    python blender_scene.py FILE.usd --root PRIM [--bone NAME] [--size-m M] [--blend OUT.blend]
                            [--render DIR --frames 0 5 10 --size 160 120 --samples 8]
                            [--movie OUT.mp4 --movie-fps 15]

Imports the USD, sets the scene's frame rate and range from the stage (Blender's importer leaves the
rate at its default 24 fps, checked with bpy 4.5.15), gives every imported object its prim path as
the custom property `usd_prim`, colours the shapes by their displayColor, parents a UsdSkel file's
link Xforms to their bones (Blender's importer skins only Meshes, not our Capsules), adds a ground
plane with a 1 m grid (unless the stage has a terrain mesh), a sun and a camera that follows the
root link (`--root` the prim the root's pose is on; `--bone` its bone when that prim is a skeleton)
from the side without bobbing, at a distance in proportion to `--size-m`, the character's size
(m). `--blend` saves the scene; `--render` writes DIR/<frame>.png with Cycles on the CPU,
`--samples` paths per pixel, or with `--movie` the same frames (evenly spaced) as one H.264 MP4 at
`--movie-fps`.
"""

import argparse
import glob
import math
import os
import sys

import bpy

# Blender's bundled pxr, which an import hook needs to receive the stage.
sys.path.append(glob.glob(os.path.join(bpy.utils.system_resource("PYTHON"), "lib", "python*", "site-packages"))[0])
from pxr import UsdSkel  # noqa: E402

CAMERA_OFFSET = (0.0, -2.8, 0.8)  # from the root, in character sizes: beside it, looking along +y
SKY = (0.62, 0.70, 0.80)
GROUND, GRID_LINE = (0.45, 0.45, 0.43), (0.28, 0.28, 0.28)
GRID_HALF_WIDTH = 0.015  # m, half the width of a grid line
IMPORTED = {}


class ReadStage(bpy.types.USDHook):
    """Runs inside Blender's USD import: keeps the stage's rates, Blender's prim -> object map and,
    for a UsdSkel file, the joint each link Xform's shapes are bound to."""

    bl_idname = "regail_read_stage"
    bl_label = "Frame rate from the USD stage"

    @staticmethod
    def on_import(context):
        stage = context.get_stage()
        IMPORTED["fps"] = stage.GetFramesPerSecond()
        IMPORTED["range"] = (stage.GetStartTimeCode(), stage.GetEndTimeCode())
        IMPORTED["terrain"] = any(prim.GetTypeName() == "Mesh" for prim in stage.Traverse())
        IMPORTED["prim_map"] = {str(path): [item.name for item in items if isinstance(item, bpy.types.Object)]
                                for path, items in context.get_prim_map().items()}
        bones = {}
        for prim in stage.Traverse():
            binding = UsdSkel.BindingAPI(prim)
            if prim.HasAPI(UsdSkel.BindingAPI) and binding.GetJointIndicesAttr().HasAuthoredValue():
                skeleton = binding.GetSkeletonRel().GetTargets()[0]
                joint = UsdSkel.Skeleton(stage.GetPrimAtPath(skeleton)).GetJointsAttr().Get()[binding.GetJointIndicesAttr().Get()[0]]
                bones[str(prim.GetParent().GetPath())] = (str(skeleton), joint.split("/")[-1])
        IMPORTED["bones"] = bones
        return True


def import_usd(path: str) -> bpy.types.Scene:
    """A fresh scene holding the USD file, at the stage's frame rate and range."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.utils.register_class(ReadStage)
    try:
        if bpy.ops.wm.usd_import(filepath=path) != {"FINISHED"}:
            raise RuntimeError(f"Blender could not import {path}")
    finally:
        bpy.utils.unregister_class(ReadStage)
    scene = bpy.context.scene
    fps = IMPORTED["fps"]
    scene.render.fps = max(1, round(fps))
    scene.render.fps_base = scene.render.fps / fps
    scene.frame_start, scene.frame_end = (int(round(t)) for t in IMPORTED["range"])
    for prim, names in IMPORTED["prim_map"].items():
        for name in names:
            bpy.data.objects[name]["usd_prim"] = prim
    return scene


def object_of(prim: str) -> bpy.types.Object:
    names = IMPORTED["prim_map"].get(prim)
    if not names:
        raise RuntimeError(f"the USD import made no Blender object of {prim}")
    return bpy.data.objects[names[0]]


def attach_to_bones():
    """Parent each link Xform of a UsdSkel file to its bone, keeping its bind-pose world matrix."""
    armatures = {object_of(skeleton) for skeleton, _ in IMPORTED["bones"].values()}
    for armature in armatures:
        armature.data.pose_position = "REST"
    bpy.context.view_layer.update()
    for link, (skeleton, bone) in IMPORTED["bones"].items():
        child, world = object_of(link), object_of(link).matrix_world.copy()
        child.parent, child.parent_type, child.parent_bone = object_of(skeleton), "BONE", bone
        child.matrix_world = world
    for armature in armatures:
        armature.data.pose_position = "POSE"


def colour_by_display_color():
    """One material reading each mesh's displayColor, for meshes the importer left without one."""
    material = bpy.data.materials.new("regail_display_color")
    material.use_nodes = True
    nodes = material.node_tree.nodes
    attribute = nodes.new("ShaderNodeAttribute")
    attribute.attribute_name = "displayColor"
    material.node_tree.links.new(attribute.outputs["Color"], nodes["Principled BSDF"].inputs["Base Color"])
    nodes["Principled BSDF"].inputs["Roughness"].default_value = 0.6
    for ob in bpy.data.objects:
        if ob.type == "MESH" and "displayColor" in ob.data.attributes and not ob.data.materials:
            ob.data.materials.append(material)


def grid_material() -> bpy.types.Material:
    """Grey ground with darker lines every metre along x and y (object coordinates of the plane)."""
    material = bpy.data.materials.new("regail_ground")
    material.diffuse_color = (*GROUND, 1.0)
    material.use_nodes = True
    tree = material.node_tree
    nodes, link = tree.nodes, tree.links.new
    coordinates = nodes.new("ShaderNodeTexCoord")
    separate = nodes.new("ShaderNodeSeparateXYZ")
    link(coordinates.outputs["Object"], separate.inputs["Vector"])
    lines = []
    for axis in ("X", "Y"):
        distance = nodes.new("ShaderNodeMath")  # distance to the nearest whole metre: a triangle wave
        distance.operation, distance.inputs[1].default_value = "PINGPONG", 0.5
        link(separate.outputs[axis], distance.inputs[0])
        line = nodes.new("ShaderNodeMath")
        line.operation, line.inputs[1].default_value = "LESS_THAN", GRID_HALF_WIDTH
        link(distance.outputs[0], line.inputs[0])
        lines.append(line)
    either = nodes.new("ShaderNodeMath")
    either.operation = "MAXIMUM"
    link(lines[0].outputs[0], either.inputs[0])
    link(lines[1].outputs[0], either.inputs[1])
    mix = nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    mix.inputs["A"].default_value, mix.inputs["B"].default_value = (*GROUND, 1.0), (*GRID_LINE, 1.0)
    link(either.outputs[0], mix.inputs["Factor"])
    link(mix.outputs["Result"], nodes["Principled BSDF"].inputs["Base Color"])
    nodes["Principled BSDF"].inputs["Roughness"].default_value = 0.9
    return material


def stage_dressing(scene, root: bpy.types.Object, bone: str, size_m: float):
    """Ground plane with a grid, sky, sun and a camera that follows `root` (or its bone) in x and y,
    framing a character of `size_m` (m)."""
    if not IMPORTED["terrain"]:
        bpy.ops.mesh.primitive_plane_add(size=200.0, location=(0.0, 0.0, 0.0))
        ground = bpy.context.active_object
        ground.name = "regail_ground"
        ground.data.materials.append(grid_material())
    sun = bpy.data.objects.new("regail_sun", bpy.data.lights.new("regail_sun", "SUN"))
    sun.data.energy = 3.0
    sun.rotation_euler = (math.radians(40.0), 0.0, math.radians(30.0))
    scene.collection.objects.link(sun)
    camera = bpy.data.objects.new("regail_camera", bpy.data.cameras.new("regail_camera"))
    camera.location = [size_m * c for c in CAMERA_OFFSET]
    scene.collection.objects.link(camera)
    follow = camera.constraints.new("COPY_LOCATION")
    follow.target, follow.subtarget = root, bone
    follow.use_z, follow.use_offset = False, True
    aim = camera.constraints.new("TRACK_TO")
    aim.target, aim.subtarget = root, bone
    aim.track_axis, aim.up_axis = "TRACK_NEGATIVE_Z", "UP_Y"
    scene.camera = camera
    world = bpy.data.worlds.new("regail_world")
    world.color = SKY
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (*SKY, 1.0)
    scene.world = world
    scene.view_settings.view_transform = "Standard"  # the shapes' own colours, not AgX's film look


def render(scene, directory: str, frames, size, samples: int, movie: str | None, movie_fps: float):
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    scene.cycles.max_bounces = 3  # a preview: direct light and a little bounce
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    if movie:
        scene.render.image_settings.file_format = "FFMPEG"
        scene.render.ffmpeg.format, scene.render.ffmpeg.codec = "MPEG4", "H264"
        scene.render.fps = max(1, round(movie_fps))
        scene.render.fps_base = scene.render.fps / movie_fps
        scene.frame_start, scene.frame_end = frames[0], frames[-1]
        scene.frame_step = frames[1] - frames[0] if len(frames) > 1 else 1
        scene.render.filepath = movie
        bpy.ops.render.render(animation=True)
        return
    for frame in frames:
        scene.frame_set(frame)
        scene.render.filepath = os.path.join(directory, f"{frame:06d}.png")
        bpy.ops.render.render(write_still=True)


def main(argv):
    parser = argparse.ArgumentParser(prog="blender_scene.py")
    parser.add_argument("usd")
    parser.add_argument("--root", required=True)
    parser.add_argument("--bone", default="")
    parser.add_argument("--size-m", type=float, default=1.8)
    parser.add_argument("--blend")
    parser.add_argument("--render")
    parser.add_argument("--frames", type=int, nargs="*", default=[])
    parser.add_argument("--size", type=int, nargs=2, default=[160, 120])
    parser.add_argument("--samples", type=int, default=8)
    parser.add_argument("--movie")
    parser.add_argument("--movie-fps", type=float, default=30.0)
    args = parser.parse_args(argv)
    scene = import_usd(os.path.abspath(args.usd))
    attach_to_bones()
    colour_by_display_color()
    stage_dressing(scene, object_of(args.root), args.bone, args.size_m)
    if args.blend:
        bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(args.blend))
    if args.render:
        render(scene, args.render, args.frames, args.size, args.samples, args.movie, args.movie_fps)


if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except RuntimeError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(1)

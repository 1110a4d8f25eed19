"""Open a .blend (of `train.py blender`) and report what Blender evaluates in it, for tests/test_dcc.py.

Runs with the Blender venv's python (PyPI `bpy`):

    python tests/blend_probe.py FILE.blend REQUEST.json REPORT.json

REQUEST.json: {"frames": [...], "size": [width, height], "points": {frame: [[x, y, z], ...]}}.
REPORT.json: the scene's fps and frame range; per object with a `usd_prim` property its type,
parent, world matrix at every frame (column vectors, p_world = M p); per armature its action and per
bone the rest and posed world matrices at every frame; the camera's world position at every frame and
where it sees the requested points, as pixel coordinates (x right, y down from the top left) of an
image of `size`.
"""

import json
import sys

import bpy
import numpy as np
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Vector


def matrix(m):
    return np.array(m).tolist()


def main(blend_path, request_path, report_path):
    with open(request_path) as f:
        request = json.load(f)
    bpy.ops.wm.open_mainfile(filepath=blend_path)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = request["size"]
    scene.render.resolution_percentage = 100
    width, height = request["size"]
    tagged = [ob for ob in bpy.data.objects if "usd_prim" in ob]
    report = {"fps": scene.render.fps / scene.render.fps_base, "frame_range": [scene.frame_start, scene.frame_end],
              "objects": {ob["usd_prim"]: {"name": ob.name, "type": ob.type, "parent_type": ob.parent_type,
                                           "parent_bone": ob.parent_bone, "materials": [m.name for m in ob.data.materials]
                                           if ob.type == "MESH" else [], "matrices": {}} for ob in tagged},
              "armatures": {}, "camera": {}, "pixels": {}, "names": sorted(ob.name for ob in bpy.data.objects)}
    armatures = [ob for ob in tagged if ob.type == "ARMATURE"]
    for ob in armatures:
        action = ob.animation_data.action if ob.animation_data else None
        report["armatures"][ob["usd_prim"]] = {
            "action": action.name if action else None,
            "bones": {bone.name: {"rest": matrix(ob.matrix_world @ bone.matrix_local), "pose": {}} for bone in ob.data.bones}}
    for frame in request["frames"]:
        scene.frame_set(frame)
        depsgraph = bpy.context.evaluated_depsgraph_get()
        for ob in tagged:
            report["objects"][ob["usd_prim"]]["matrices"][str(frame)] = matrix(ob.evaluated_get(depsgraph).matrix_world)
        for ob in armatures:
            evaluated = ob.evaluated_get(depsgraph)
            for bone in evaluated.pose.bones:
                report["armatures"][ob["usd_prim"]]["bones"][bone.name]["pose"][str(frame)] = matrix(evaluated.matrix_world @ bone.matrix)
        camera = scene.camera.evaluated_get(depsgraph)
        report["camera"][str(frame)] = list(camera.matrix_world.translation)
        seen = [world_to_camera_view(scene, camera, Vector(p)) for p in request["points"].get(str(frame), [])]
        report["pixels"][str(frame)] = [[v.x * width, (1.0 - v.y) * height, v.z] for v in seen]
    with open(report_path, "w") as f:
        json.dump(report, f)


if __name__ == "__main__":
    main(*sys.argv[1:4])

"""A Character written back as MJCF: exactly what we simulate, in the subset our reader takes and in a
form MuJoCo compiles to the same system (`train.py convert` writes it).

Every body carries an explicit <inertial> (its mass, centre of mass and full inertia as we read them,
so cylinders, ellipsoids and mass from density survive unchanged); geoms are the collision shapes
(capsule, sphere, box); each DOF is a hinge with its pivot, range, armature, damping and spring; each
servo a <position kp kv forcerange> actuator; exclusions and the ReGAIL custom fields follow. Angles in
radians.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np

from .character import Character


def _numbers(values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _attributes(**attributes) -> str:
    return " ".join(f"{key}={quoteattr(str(value))}" for key, value in attributes.items() if value is not None)


def character_mjcf(character: Character, comment: list) -> str:
    """The MJCF text of `character`; `comment` lines go into a header comment (what was changed and why)."""
    lines = ["<!-- " + "\n     ".join(line.replace("--", "- -") for line in comment) + " -->",
             f"<mujoco {_attributes(model=character.name)}>",
             '  <compiler angle="radian" inertiafromgeom="false"/>',
             f"  <option {_attributes(timestep=repr(float(character.timestep)), gravity=_numbers(character.gravity))}/>",
             "  <worldbody>",
             '    <geom name="floor" type="plane" size="10 10 0.1"/>']
    children = {i: [] for i in range(-1, character.num_links)}
    for i, link in enumerate(character.links):
        children[link.parent].append(i)

    def body(index: int, depth: int):
        link, pad = character.links[index], "  " * depth
        lines.append(f"{pad}<body {_attributes(name=link.name, pos=_numbers(link.pos), quat=_numbers(link.quat))}>")
        inertia = link.inertia
        full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
        if index == 0:
            lines.append(f"{pad}  <freejoint/>")
        elif link.joint >= 0:
            joint = character.joints[link.joint]
            for k, name in enumerate(joint.dof_names):
                lines.append(f"{pad}  <joint " + _attributes(
                    name=name, type="hinge", pos=_numbers(joint.anchors[k]), axis=_numbers(joint.axes[k]), limited="true",
                    range=_numbers([joint.lower[k], joint.upper[k]]), armature=repr(float(joint.armature[k])),
                    damping=repr(float(joint.damping[k])), stiffness=repr(float(joint.spring_stiffness[k])),
                    springref=repr(float(joint.spring_ref[k]))) + "/>")
        lines.append(f"{pad}  <inertial {_attributes(pos=_numbers(link.com), mass=repr(float(link.mass)), fullinertia=_numbers(full))}/>")
        for shape in character.shapes:
            if shape.link == index:
                lines.append(f"{pad}  <geom " + _attributes(name=shape.name, type=shape.kind, size=_numbers(shape.size),
                                                            pos=_numbers(shape.pos), quat=_numbers(shape.quat)) + "/>")
        for child in children[index]:
            body(child, depth + 1)
        lines.append(f"{pad}</body>")

    body(0, 2)
    lines.append("  </worldbody>")
    if character.excluded:
        lines.append("  <contact>")
        for pair in sorted(tuple(sorted(pair)) for pair in character.excluded):
            names = [character.links[i].name for i in pair]
            lines.append(f"    <exclude {_attributes(body1=names[0], body2=names[1])}/>")
        lines.append("  </contact>")
    actuators = []
    for joint in character.joints:
        for k, name in enumerate(joint.dof_names):
            kp, kd, limit = joint.stiffness_max[k], joint.damping_max[k], joint.torque_limit[k]
            force = {"forcelimited": "true", "forcerange": _numbers([-limit, limit])} if limit > 0 else {}
            if kp > 0:
                actuators.append("    <position " + _attributes(name=name, joint=name, kp=repr(float(kp)), kv=repr(float(kd)), **force) + "/>")
            elif kd > 0:  # damping only: a velocity servo
                actuators.append("    <velocity " + _attributes(name=name, joint=name, kv=repr(float(kd)), **force) + "/>")
    if actuators:
        lines += ["  <actuator>"] + actuators + ["  </actuator>"]
    fields = []
    for key, links in (("regail_feet", character.feet), ("regail_hands", character.hands)):
        if links:
            fields.append(f"    <text {_attributes(name=key, data=' '.join(character.links[i].name for i in links))}/>")
    for key, link in (("regail_head", character.head), ("regail_neck", character.neck)):
        if link >= 0:
            fields.append(f"    <text {_attributes(name=key, data=character.links[link].name)}/>")
    if character.head >= 0:
        fields.append(f"    <numeric {_attributes(name='regail_head_top', data=_numbers(character.head_top))}/>")
        fields.append(f"    <numeric {_attributes(name='regail_gaze_axis', data=_numbers(character.gaze_axis))}/>")
    if fields:
        lines += ["  <custom>"] + fields + ["  </custom>"]
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"

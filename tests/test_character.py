"""The MJCF-subset loader: masses and inertias as MuJoCo computes them, and errors that name the element."""

import os

import numpy as np
import pytest

from conftest import CHARACTERS, FEATURES
from warp_regail import CharacterError, load_character
from warp_regail.assets.rotations import quat_to_matrix

MINIMAL = """<mujoco model="tiny">
  <default><joint armature="0.01"/><geom type="capsule" density="1000"/></default>
  <worldbody>
    <body name="root" pos="0 0 1">
      <freejoint/>
      <geom type="sphere" size="0.1"/>
      <body name="arm" pos="0 0 -0.1">
        <joint name="arm_x" axis="1 0 0" range="-90 90"/>
        <joint name="arm_y" axis="0 1 0" range="-45 45"/>
        <joint name="arm_z" axis="0 0 1" range="-30 30"/>
        <geom fromto="0 0 0 0 0 -0.3" size="0.04"/>
      </body>
    </body>
  </worldbody>
  <actuator><position joint="arm_x" kp="100" kv="10" forcerange="-20 20"/></actuator>
</mujoco>
"""


def write(tmp_path, text):
    path = os.path.join(tmp_path, "character.xml")
    with open(path, "w") as f:
        f.write(text)
    return path


def line_of(text, fragment):
    return next(i + 1 for i, line in enumerate(text.splitlines()) if fragment in line)


def test_minimal_character_loads_with_gains(tmp_path):
    character = load_character(write(tmp_path, MINIMAL))
    joint = character.joints[0]
    assert character.nv == 9 and joint.name == "arm"
    assert joint.stiffness_max[0] == 100 and joint.damping_max[0] == 10 and joint.torque_limit[0] == 20
    assert np.allclose(joint.upper, np.radians([90, 45, 30]))


@pytest.mark.parametrize("name", CHARACTERS + [FEATURES])
def test_masses_and_inertias_match_mujoco(name):
    """Also the rest pose of every body (euler with eulerseq, xyaxes, axisangle, zaxis, <frame>, <include>)."""
    import mujoco

    character = load_character(name)
    model = mujoco.MjModel.from_xml_path(character.path)
    assert model.nv == character.nv and model.nbody == character.num_links + 1
    assert np.isclose(character.total_mass, model.body_mass.sum(), rtol=1e-9)
    for i, link in enumerate(character.links):
        body = i + 1
        assert np.isclose(link.mass, model.body_mass[body], rtol=1e-9), link.name
        assert np.allclose(link.com, model.body_ipos[body], atol=1e-9), link.name
        rotation = quat_to_matrix(model.body_iquat[body])
        inertia = rotation @ np.diag(model.body_inertia[body]) @ rotation.T
        assert np.allclose(link.inertia, inertia, rtol=1e-6, atol=1e-9), link.name
        assert np.allclose(link.pos, model.body_pos[body], atol=1e-9), link.name
        assert np.isclose(abs(np.dot(link.quat, model.body_quat[body])), 1.0, atol=1e-9), link.name
    armature = np.concatenate([j.armature for j in character.joints])
    assert np.allclose(armature, model.dof_armature[6:])
    limited = model.jnt_limited[1:].astype(bool)
    assert np.allclose(character.dof_array("lower")[limited], model.jnt_range[1:, 0][limited])
    assert np.allclose(character.dof_array("damping"), model.dof_damping[6:])
    assert np.allclose(character.dof_array("spring_stiffness"), model.jnt_stiffness[1:])
    assert np.allclose(character.dof_array("spring_ref"), model.qpos_spring[7:])


BAD = [
    # (what is wrong, text replaced, replacement, fragment the message must contain, fragment of the line)
    ("element outside the subset", "<actuator>", "<tendon/><actuator>", "tendons are not simulated", "<tendon/>"),
    ("negative mass", '<geom type="sphere" size="0.1"/>', '<inertial mass="-1" diaginertia="1 1 1"/>', "mass=-1", "inertial"),
    ("range min > max", 'range="-45 45"', 'range="45 -45"', "<joint name='arm_y'>", "arm_y"),
    ("actuator on an unknown joint", 'joint="arm_x" kp', 'joint="leg_x" kp', "unknown joint 'leg_x'", "leg_x"),
    ("two roots: not a tree", "  </worldbody>", '    <body name="other"><freejoint/><geom size="0.1"/></body>\n  </worldbody>',
     "exactly one root body", "<worldbody>"),
    ("duplicate body name: not a tree", 'body name="arm"', 'body name="root"', "used twice", 'body name="root" pos="0 0 -0.1"'),
    ("unsupported geom type", 'type="sphere" size="0.1"', 'type="plane" size="0.1"', "geom type 'plane'", 'type="plane"'),
    ("unsupported attribute", 'axis="0 0 1" range', 'axis="0 0 1" springdamper="1 1" range', "springdamper", "springdamper"),
    ("four hinge DOFs", '<joint name="arm_x" axis="1 0 0" range="-90 90"/>',
     '<joint name="arm_x" axis="1 0 0" range="-90 90"/><joint name="arm_w" axis="1 1 0" range="-9 9"/>', "4 hinge DOFs", 'body name="arm"'),
    ("slide joint", '<joint name="arm_x" axis="1 0 0"', '<joint name="arm_x" type="slide" axis="1 0 0"', "slide joints", "arm_x"),
    ("frictionloss", '<joint name="arm_x" axis="1 0 0"', '<joint name="arm_x" frictionloss="0.2" axis="1 0 0"', "dry joint friction", "arm_x"),
    ("mesh geom", '<geom type="sphere" size="0.1"/>', '<geom type="mesh" mesh="torso"/>', "fromto capsule along the bone", 'mesh="torso"'),
    ("equality", "<actuator>", "<equality/><actuator>", "equality constraints are not simulated", "<equality/>"),
    ("explicit contact pair", "<actuator>", '<contact><pair geom1="a" geom2="b"/></contact><actuator>', "<pair>", "<pair"),
    ("exclude of an unknown body", "<actuator>", '<contact><exclude body1="root" body2="leg"/></contact><actuator>',
     "body2='leg' names no body", "<exclude"),
    ("unknown default class", '<geom fromto', '<geom class="nope" fromto', "unknown default class 'nope'", "nope"),
    ("custom field names an unknown link", "</mujoco>", '<custom><text name="regail_feet" data="foot"/></custom>\n</mujoco>',
     "unknown link 'foot'", "regail_feet"),
    ("actuator on a tendon", 'joint="arm_x" kp', 'tendon="hamstring" kp', "an actuator on tendon 'hamstring'", "hamstring"),
    ("general with activation dynamics", '<position joint="arm_x" kp="100" kv="10" forcerange="-20 20"/>',
     '<general joint="arm_x" dyntype="integrator"/>', "activation dynamics", "dyntype"),
    ("ball joint with a spring", '<joint name="arm_x" axis="1 0 0" range="-90 90"/>\n        <joint name="arm_y" axis="0 1 0" range="-45 45"/>\n        <joint name="arm_z" axis="0 0 1" range="-30 30"/>',
     '<joint name="arm_b" type="ball" stiffness="5"/>', "stiffness on a ball joint", "arm_b"),
    ("joint inside a frame", '<geom fromto', '<frame pos="0 0 0.1"><joint name="lost"/></frame><geom fromto',
     "a joint inside a <frame>", "<frame"),
    ("missing include", "<actuator>", '<include file="nothere.xml"/><actuator>', "nothere.xml not found", "nothere.xml"),
    ("height field geom", 'type="sphere" size="0.1"', 'type="hfield" size="0.1"', "geom type 'hfield'", 'type="hfield"'),
]


@pytest.mark.parametrize("what,old,new,message,line_fragment", BAD, ids=[b[0] for b in BAD])
def test_loader_error_names_element_and_line(tmp_path, what, old, new, message, line_fragment):
    assert old in MINIMAL
    text = MINIMAL.replace(old, new, 1)
    path = write(tmp_path, text)
    with pytest.raises(CharacterError) as error:
        load_character(path)
    text_of_error = str(error.value)
    assert message in text_of_error
    assert f"{path}:{line_of(text, line_fragment)}:" in text_of_error


def test_malformed_xml_and_unknown_name(tmp_path):
    with pytest.raises(CharacterError, match=r"character.xml:3: not well-formed"):
        load_character(write(tmp_path, "<mujoco>\n<worldbody>\n</mujoco>"))
    with pytest.raises(CharacterError, match="unknown character 'robot'"):
        load_character("robot")


def test_every_problem_of_a_file_is_reported_at_once(tmp_path):
    """Three independent problems in three places: one CharacterError lists all of them, each with its line."""
    text = (MINIMAL.replace('<joint name="arm_y" axis="0 1 0"', '<joint name="arm_y" frictionloss="1" axis="0 1 0"')
            .replace('<geom type="sphere" size="0.1"/>', '<geom type="mesh" mesh="m"/><geom type="sphere" size="0.1"/>')
            .replace("<actuator>", "<tendon/><actuator>"))
    path = write(tmp_path, text)
    with pytest.raises(CharacterError) as error:
        load_character(path)
    problems = error.value.problems
    assert len(problems) == 3
    expected = [("arm_y", "frictionloss"), ('mesh="m"', "mesh"), ("<tendon/>", "tendons")]
    for fragment, word in expected:
        assert any(p.startswith(f"{path}:{line_of(text, fragment)}:") and word in p for p in problems), (fragment, problems)
    lines = str(error.value).splitlines()
    assert "3 problems" in lines[0] and len(lines) == 4


@pytest.mark.parametrize("sequence", ["xyz", "zyx", "XYZ", "zXy"])
def test_euler_orientations_follow_compiler_eulerseq_as_mujoco(tmp_path, sequence):
    import mujoco

    text = (MINIMAL.replace("<default>", f'<compiler eulerseq="{sequence}"/><default>')
            .replace('<body name="arm" pos="0 0 -0.1">', '<body name="arm" pos="0 0 -0.1" euler="30 -50 70">'))
    path = write(tmp_path, text)
    quat = load_character(path).links[1].quat
    assert np.isclose(abs(np.dot(quat, mujoco.MjModel.from_xml_path(path).body_quat[2])), 1.0, atol=1e-12)
    assert not np.allclose(np.abs(quat), [1, 0, 0, 0])


def test_features_file_reads_as_stated():
    """Self-collision filter as MuJoCo's (welds from MuJoCo's body_weldid, parent filter, <exclude>),
    actuators mapped to servo maxima by the stated rule, warnings for each assumption."""
    import mujoco

    from warp_regail.assets.reader import DEFAULT_RANGE_DEG, SERVO_DAMPING_RATIO_S, SERVO_SATURATION_RAD

    character = load_character(FEATURES)
    model = mujoco.MjModel.from_xml_path(FEATURES)
    for link in range(character.num_links):
        assert character.weld_link(link) == model.body_weldid[link + 1] - 1
    index = character.link_index
    assert character.adjacent(index("chest"), index("head"))  # only the joint-less neck between them
    assert character.adjacent(index("pelvis"), index("thigh"))  # <exclude>
    assert character.adjacent(index("pelvis"), index("chest"))  # parent and child
    assert not character.adjacent(index("pelvis"), index("shin")) and not character.adjacent(index("head"), index("upper_arm"))
    kp, kd, limit = (dict(zip([n for j in character.joints for n in j.dof_names], character.dof_array(a)))
                     for a in ("stiffness_max", "damping_max", "torque_limit"))
    rule = 100 / SERVO_SATURATION_RAD
    assert (limit["waist_x"], kp["waist_x"], kd["waist_x"]) == (100, rule, SERVO_DAMPING_RATIO_S * rule)  # motor
    assert (kp["waist_y"], kd["waist_y"], limit["waist_y"]) == (200, 20, 80)  # general as a position servo
    assert limit["hip_x"] == 150 and kp["hip_x"] == 150 / SERVO_SATURATION_RAD  # general as a motor
    assert (kd["knee"], limit["knee"], kp["knee"]) == (10, 120, 120 / SERVO_SATURATION_RAD)  # velocity
    assert (kp["hip_y"], kd["hip_y"]) == (300, 30)
    assert kp["elbow"] == 0 and "elbow" in character.servo_inferred
    head = character.joints[character.joint_index("head_z")]
    assert np.allclose(head.upper, np.radians(DEFAULT_RANGE_DEG))
    warnings = "\n".join(character.warnings)
    assert "head_z: no range" in warnings and "byoc_arm.xml:9: <geom name='forearm'>: ellipsoid" in warnings
    assert {s.kind for s in character.shapes} == {"sphere", "capsule", "box"}


BALL = """        <joint name="arm" type="ball" range="0 60"/>"""


def test_ball_joint_reads_as_three_hinges(tmp_path):
    start = MINIMAL.index('        <joint name="arm_x"')
    end = MINIMAL.index("\n", MINIMAL.index('<joint name="arm_z"'))
    text = (MINIMAL[:start] + BALL + MINIMAL[end:]).replace('joint="arm_x"', 'joint="arm_y"')
    character = load_character(write(tmp_path, text))
    joint = character.joints[0]
    assert joint.dof_names == ["arm_x", "arm_y", "arm_z"] and np.allclose(joint.axes, np.eye(3))
    assert np.allclose(joint.upper, np.radians(60)) and np.allclose(joint.lower, -np.radians(60))
    assert joint.stiffness_max[1] == 100 and any("ball joint read as three hinges" in w for w in character.warnings)

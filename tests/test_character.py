"""The MJCF-subset loader: masses and inertias as MuJoCo computes them, and errors that name the element."""

import os

import numpy as np
import pytest

from conftest import CHARACTERS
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


@pytest.mark.parametrize("name", CHARACTERS)
def test_masses_and_inertias_match_mujoco(name):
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
    armature = np.concatenate([j.armature for j in character.joints])
    assert np.allclose(armature, model.dof_armature[6:])
    lower = character.dof_array("lower")
    assert np.allclose(lower, model.jnt_range[1:, 0])


BAD = [
    # (what is wrong, text replaced, replacement, fragment the message must contain, fragment of the line)
    ("element outside the subset", "<actuator>", "<tendon/><actuator>", "<tendon>", "<tendon/>"),
    ("negative mass", '<geom type="sphere" size="0.1"/>', '<inertial mass="-1" diaginertia="1 1 1"/>', "mass=-1", "inertial"),
    ("range min > max", 'range="-45 45"', 'range="45 -45"', "<joint name='arm_y'>", "arm_y"),
    ("actuator on an unknown joint", 'joint="arm_x" kp', 'joint="leg_x" kp', "unknown joint 'leg_x'", "leg_x"),
    ("two roots: not a tree", "  </worldbody>", '    <body name="other"><freejoint/><geom size="0.1"/></body>\n  </worldbody>',
     "exactly one root body", "<worldbody>"),
    ("duplicate body name: not a tree", 'body name="arm"', 'body name="root"', "used twice", 'body name="root" pos="0 0 -0.1"'),
    ("unsupported geom type", 'type="sphere" size="0.1"', 'type="mesh" size="0.1"', "geom type 'mesh'", 'type="mesh"'),
    ("unsupported attribute", 'axis="0 0 1" range', 'axis="0 0 1" springdamper="1 1" range', "springdamper", "springdamper"),
    ("two hinges", '        <joint name="arm_z" axis="0 0 1" range="-30 30"/>\n', "", "2 hinge joints", 'body name="arm"'),
    ("ball joint", '<joint name="arm_x" axis="1 0 0"', '<joint name="arm_x" type="ball" axis="1 0 0"', "type 'ball'", "arm_x"),
    ("hinge without range", ' range="-90 90"', "", "needs a range", "arm_x"),
    ("unknown default class", '<geom fromto', '<geom class="nope" fromto', "unknown default class 'nope'", "nope"),
    ("custom field names an unknown link", "</mujoco>", '<custom><text name="regail_feet" data="foot"/></custom>\n</mujoco>',
     "unknown link 'foot'", "regail_feet"),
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

"""Bring your own character: five public humanoid MJCFs (tests/data/public) load as published or convert
in one command, MuJoCo compiles the converted file to the same system, convert infers what ReGAIL needs,
and validate says why a character fails, in words, with one-line errors."""

import json
import os
import shutil

import mujoco
import numpy as np
import pytest

from conftest import DATA, random_state
from test_cli import train
from warp_regail import CharacterError, load_character
from warp_regail.assets.rotations import euler_from_matrix, quat_to_matrix
from warp_regail.errors import InputError
from warp_regail.tools.convert import convert
from warp_regail.tools.validate import rest_overlaps, validate

PUBLIC = os.path.join(DATA, "public")
AS_PUBLISHED = ["amp_humanoid.xml", "mimickit_humanoid.xml", "dm_control/humanoid.xml", "dm_control/humanoid_CMU.xml"]
ALL = AS_PUBLISHED + ["mujoco_humanoid.xml"]


def public(name):
    return os.path.join(PUBLIC, name)


def oracle(path):
    """MuJoCo with contacts, limits (tendon ranges too), friction loss and actuation off: FK, H, C, q̈."""
    model = mujoco.MjModel.from_xml_path(path)
    model.opt.disableflags |= (mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
                               | mujoco.mjtDisableBit.mjDSBL_ACTUATION | mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS)
    return model, mujoco.MjData(model)


def dynamics(model, data, q, qd, tau):
    data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q, qd, tau
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    return {"xpos": data.xpos[1:].copy(), "xquat": data.xquat[1:].copy(), "mass": mass, "bias": data.qfrc_bias.copy(),
            "passive": data.qfrc_passive.copy(), "qacc": data.qacc.copy()}


@pytest.mark.parametrize("name", AS_PUBLISHED)
def test_public_humanoids_load_as_published(name):
    character = load_character(public(name))
    model = mujoco.MjModel.from_xml_path(public(name))
    assert character.nv == model.nv and character.num_links == model.nbody - 1
    assert np.isclose(character.total_mass, model.body_mass.sum(), rtol=1e-9)
    assert np.allclose(character.dof_array("spring_stiffness"), model.jnt_stiffness[1:])
    assert character.dof_array("stiffness_max").min() > 0  # motors read as servos by the stated rule


def test_a_public_humanoid_with_a_tendon_is_refused_and_converts(tmp_path):
    with pytest.raises(CharacterError) as error:
        load_character(public("mujoco_humanoid.xml"))
    text = open(public("mujoco_humanoid.xml")).read().splitlines()
    line = next(i + 1 for i, row in enumerate(text) if "<tendon>" in row)
    assert f"mujoco_humanoid.xml:{line}: <tendon>" in str(error.value) and "train.py convert" in str(error.value)
    report = convert(public("mujoco_humanoid.xml"), str(tmp_path / "ours.xml"), device="cpu")
    assert any("<tendon>: left out" in change for change in report["changes"])


@pytest.mark.parametrize("name", ALL)
def test_converted_file_is_the_same_system_for_mujoco(name, tmp_path):
    """MuJoCo on the published file and MuJoCo on what convert wrote: the same FK, H, C, passive forces
    and q̈ at random states (the tendon's range and the actuators are off in both), and our loader reads
    the written file with no assumption left to warn about."""
    out = str(tmp_path / "ours.xml")
    report = convert(public(name), out, device="cpu")
    converted = load_character(out)
    assert converted.warnings == [] and converted.servo_inferred == []
    assert report["feet"] and report["head"] and len(report["hands"]) == 2
    original_model, original_data = oracle(public(name))
    model, data = oracle(out)
    assert model.nv == original_model.nv and model.nbody == original_model.nbody
    rng = np.random.default_rng(0)
    q, qd = random_state(converted, rng, 4)
    for i in range(len(q)):
        tau = rng.normal(0.0, 20.0, model.nv)
        ours, theirs = dynamics(model, data, q[i], qd[i], tau), dynamics(original_model, original_data, q[i], qd[i], tau)
        assert np.abs(np.abs(np.sum(ours.pop("xquat") * theirs.pop("xquat"), axis=1)) - 1).max() < 1e-12
        for key, value in theirs.items():
            assert np.abs(ours[key] - value).max() <= 1e-9 * max(1.0, np.abs(value).max()), (key, i)


def test_convert_infers_links_servos_and_exclusions(tmp_path):
    """The CMU humanoid without its <contact> block: five clavicle and neck pairs overlap at rest, which
    validate reports and convert excludes; feet, head and hands come from the rest pose; the heading
    warning names the way the character faces."""
    shutil.copytree(os.path.join(PUBLIC, "dm_control", "common"), tmp_path / "common")
    text = open(public("dm_control/humanoid_CMU.xml")).read()
    source = tmp_path / "cmu.xml"
    source.write_text(text[:text.index("  <contact>")] + text[text.index("</contact>") + len("</contact>"):])
    overlaps = {frozenset(pair) for pair in [("lclavicle", "rclavicle"), ("lowerneck", "lclavicle"), ("lowerneck", "rclavicle"),
                                             ("upperneck", "lclavicle"), ("upperneck", "rclavicle")]}
    bare = load_character(str(source))
    assert {frozenset((bare.links[a].name, bare.links[b].name)) for a, b, _ in rest_overlaps(bare, "cpu")} == overlaps
    out = str(tmp_path / "ours.xml")
    report = convert(str(source), out, device="cpu")
    assert {frozenset(pair) for pair in report["excluded"]} == overlaps
    assert rest_overlaps(load_character(out), "cpu") == []
    assert (report["feet"], report["head"], report["hands"]) == (["lfoot", "rfoot"], "head", ["lhand", "rhand"])
    assert any("faces [-0.0, -1.0, 0.0]" in change and "root's +x" in change for change in report["changes"])


def test_convert_flags_set_servo_maxima(tmp_path):
    """--springs-as-servos: the AMP humanoid's joint stiffness and damping (Isaac Gym's PD gains) become
    kp_max and kd_max, no spring left; --kp-max / --kd-max: the DOFs the file gives no servo take them."""
    report = convert(public("amp_humanoid.xml"), str(tmp_path / "amp.xml"), springs_as_servos=True, device="cpu")
    character = load_character(str(tmp_path / "amp.xml"))
    assert report["servos"]["abdomen_x"] == {"kp_max": 600.0, "kd_max": 60.0, "torque_limit": 125.0}
    assert report["servos"]["right_knee"]["kp_max"] == 300.0 and not character.dof_array("spring_stiffness").any()
    assert not character.dof_array("damping").any()
    report = convert(public("mujoco_humanoid.xml"), str(tmp_path / "mj.xml"), kp_max=250.0, kd_max=25.0, device="cpu")
    assert {(s["kp_max"], s["kd_max"]) for s in report["servos"].values()} == {(250.0, 25.0)}
    assert report["servos"]["hip_y_right"]["torque_limit"] == 120.0  # motor gear 120 × ctrlrange 1
    with pytest.raises(InputError, match="--kp-max must be positive"):
        convert(public("mujoco_humanoid.xml"), str(tmp_path / "x.xml"), kp_max=-1.0)


BALL = """<mujoco model="ball">
  <worldbody>
    <body name="root" pos="0 0 1">
      <freejoint/>
      <geom type="sphere" size="0.1"/>
      <body name="arm" pos="0.1 0 0">
        <joint name="shoulder" type="ball" range="0 80"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.04"/>
        <body name="hand" pos="0.35 0 0">
          <joint name="wrist" type="hinge" axis="0 1 0" range="-40 40"/>
          <geom type="cylinder" size="0.03 0.05"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="wrist" gear="10" ctrlrange="-1 1"/></actuator>
</mujoco>
"""


def test_ball_joint_converts_to_three_hinges_that_mujoco_poses_the_same(tmp_path):
    """A ball joint becomes hinges x, y, z: MuJoCo poses the converted file at the ball's intrinsic x-y-z
    Euler angles exactly where it poses the original at the ball's quaternion."""
    source = tmp_path / "ball.xml"
    source.write_text(BALL)
    out = str(tmp_path / "ours.xml")
    convert(str(source), out, device="cpu")
    original, converted = mujoco.MjModel.from_xml_path(str(source)), mujoco.MjModel.from_xml_path(out)
    assert [converted.joint(j).name for j in range(1, converted.njnt)] == ["shoulder_x", "shoulder_y", "shoulder_z", "wrist"]
    assert np.allclose(converted.body_mass, original.body_mass) and np.allclose(converted.body_inertia, original.body_inertia)
    data, data_converted = mujoco.MjData(original), mujoco.MjData(converted)
    rng = np.random.default_rng(1)
    for _ in range(5):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        wrist = rng.uniform(-0.6, 0.6)
        data.qpos[:] = np.concatenate([[0.2, -0.1, 1.0, 1.0, 0.0, 0.0, 0.0], quat, [wrist]])
        angles = euler_from_matrix(quat_to_matrix(quat), np.eye(3))
        data_converted.qpos[:] = np.concatenate([data.qpos[:7], angles, [wrist]])
        mujoco.mj_kinematics(original, data)
        mujoco.mj_kinematics(converted, data_converted)
        assert np.abs(data.xpos - data_converted.xpos).max() < 1e-12
        assert np.abs(np.abs(np.sum(data.xquat * data_converted.xquat, axis=1)) - 1).max() < 1e-12


OVERLAPPING_AND_UNDRIVEN = """<mujoco model="crossed">
  <worldbody>
    <body name="root" pos="0 0 1">
      <freejoint/>
      <geom type="sphere" size="0.1"/>
      <body name="left" pos="0 0.05 -0.1">
        <joint name="left_y" axis="0 1 0" range="-45 45"/>
        <geom type="capsule" fromto="0 0 0 0 -0.1 -0.4" size="0.05"/>
      </body>
      <body name="right" pos="0 -0.05 -0.1">
        <joint name="right_y" axis="0 1 0" range="-45 45"/>
        <geom type="capsule" fromto="0 0 0 0 0.1 -0.4" size="0.05"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_validate_says_why_a_character_fails(tmp_path):
    """Legs crossing at rest (siblings, so they collide) and no actuators: the dynamics agree with MuJoCo,
    but the rest-overlap, stability and settle checks fail (it blows up on the ground, as such files
    did in stress), each with its reason and what to do."""
    path = tmp_path / "crossed.xml"
    path.write_text(OVERLAPPING_AND_UNDRIVEN)
    report = validate(str(path), states=2, device="cpu")
    assert not report["passed"] and report["checks"]["mass_matrix"] and report["checks"]["acceleration"]
    assert report["rest_overlaps"][0]["links"] == ["left", "right"] and report["rest_overlaps"][0]["overlap_m"] > 0.05
    assert set(report["failed"]) == {"rest_overlap", "stability", "settle"}
    assert "left-right" in report["failed"]["rest_overlap"] and "<exclude" in report["failed"]["rest_overlap"]
    assert "no DOF has a servo" in report["failed"]["stability"] and "--kp-max" in report["failed"]["stability"]
    settle = report["settle"]  # it blows up: to non-finite values, or (float rounding decides) to kilometres of penetration
    assert not settle["finite"] or settle["worst_ground_penetration_m"] > 1000.0
    assert ("non-finite" if not settle["finite"] else "sank") in report["failed"]["settle"]


def test_validate_gives_mujocos_refusal_as_one_line(tmp_path):
    path = tmp_path / "unlit.xml"
    path.write_text(OVERLAPPING_AND_UNDRIVEN.replace('<geom type="sphere" size="0.1"/>',
                                                     '<geom type="sphere" size="0.1" material="skin"/>'))
    load_character(str(path))  # materials are rendering only: our reader passes
    result = train("validate", "--character", str(path), "--states", "1")
    assert result.returncode == 1 and "Traceback" not in result.stderr
    errors = [line for line in result.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and "MuJoCo refuses the file" in errors[0] and "material 'skin' not found" in errors[0]


def test_json_errors_list_every_problem(tmp_path):
    text = (OVERLAPPING_AND_UNDRIVEN.replace('<joint name="left_y" axis="0 1 0" range="-45 45"/>',
                                             '<joint name="left_y" axis="0 1 0" range="-45 45" frictionloss="1"/>')
            .replace('<geom type="sphere" size="0.1"/>', '<geom type="mesh" mesh="m"/><geom type="sphere" size="0.1"/>')
            .replace("</worldbody>", "</worldbody>\n  <equality/>"))
    path = tmp_path / "three.xml"
    path.write_text(text)
    result = train("validate", "--character", str(path), "--json")
    assert result.returncode == 1 and "Traceback" not in result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert "3 problems" in report["error"]
    lines = {i + 1 for i, row in enumerate(text.splitlines()) if any(f in row for f in ("frictionloss", 'mesh="m"', "<equality/>"))}
    assert {int(problem.split(":")[1]) for problem in report["problems"]} == lines and len(report["problems"]) == 3


def test_convert_then_validate_a_public_humanoid_on_the_command_line(tmp_path):
    """The README's first steps on MuJoCo's humanoid (a tendon, hinges at different pivots): convert in
    one command, validate passes, and clip without --clip reports the character, not the bundled walk."""
    out = tmp_path / "ours.xml"
    result = train("convert", "--character", public("mujoco_humanoid.xml"), "--out", str(out), "--json")
    assert result.returncode == 0, result.stderr
    result = train("validate", "--character", str(out), "--states", "2", "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["passed"] and report["failed"] == {} and report["settle"]["finite"]
    result = train("clip", "--character", public("amp_humanoid.xml"), "--json")  # model name "humanoid", like ours
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert result.returncode == 0 and report["links"] == 15 and "clip" not in report

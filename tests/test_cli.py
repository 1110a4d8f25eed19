"""train.py as a user runs it: one JSON object as the last line, one-line errors, exit codes."""

import json
import os
import subprocess
import sys

import pytest

from conftest import DATA, shared_data

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def train(*args):
    return subprocess.run([sys.executable, os.path.join(ROOT, "train.py"), *args], capture_output=True, text=True, cwd=ROOT)


@pytest.mark.parametrize("name", ["humanoid", "quadruped"])
def test_clip_command_validates_the_bundled_walk(name):
    result = train("clip", "--character", name, "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["valid"] and report["frames"] > 10 and report["mean_root_speed_m_s"] > 0.5
    assert all(0.3 < fraction < 0.8 for fraction in report["stance_fraction"].values())


def test_clip_command_imports_deepmimic_and_reports_a_character_file():
    result = train("clip", "--character", "humanoid", "--clip", shared_data("humanoid3d_walk.txt"), "--json")
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["format"] == "deepmimic" and report["touchdown_order"] == ["right_foot", "left_foot"]
    assert report["valid"] and result.returncode == 0  # the clip's known seams are blended, with a warning
    assert [name for name, check in report["checks"].items() if not check["ok"]] == ["seams"]
    result = train("clip", "--character", os.path.join(DATA, "thirdparty_humanoid.xml"), "--json")
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert result.returncode == 0 and report["links"] == 9 and report["dofs"] == 17


def test_bad_input_gives_one_line_errors(tmp_path):
    result = train("clip", "--character", "robot")
    assert result.returncode == 1 and "unknown character 'robot'" in result.stderr
    assert len([line for line in result.stderr.splitlines() if "error" in line]) == 1 and "Traceback" not in result.stderr
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "warp-regail-clip", "version": 1')
    result = train("clip", "--character", "humanoid", "--clip", str(broken))
    assert result.returncode == 1 and "broken.json" in result.stderr and "Traceback" not in result.stderr
    result = train("clip", "--character", "humanoid", "--frobnicate")
    assert result.returncode == 2 and "unrecognized arguments" in result.stderr


def test_export_writes_the_clip_as_usd(tmp_path):
    from pxr import Usd

    out = tmp_path / "walk.usd"
    result = train("export", "--character", "quadruped", "--out", str(out), "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    stage = Usd.Stage.Open(str(out))
    assert stage.GetEndTimeCode() - stage.GetStartTimeCode() + 1 == report["frames"]
    assert stage.GetTimeCodesPerSecond() == report["fps"]
    missing = tmp_path / "no" / "walk.usd"
    result = train("export", "--character", "humanoid", "--out", str(missing))
    assert result.returncode == 1 and f"--out {missing}: cannot write there" in result.stderr and not missing.exists()


def test_validate_agrees_with_mujoco_on_a_third_party_file():
    result = train("validate", "--character", os.path.join(DATA, "thirdparty_humanoid.xml"), "--states", "2", "--json")
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["errors"]["mass_matrix"] <= 1e-5 and report["stability"]["finite"] and report["settle"]["passed"]
    # MuJoCo agrees, but the file's right arm, turned 10 deg inward, rests in the right thigh: validate says so.
    assert result.returncode == 1 and set(report["failed"]) == {"rest_overlap"}
    assert "right_hand-right_thigh" in report["failed"]["rest_overlap"]


@pytest.mark.parametrize("character, physics_hz", [("quadruped", 240), ("humanoid", 120)])  # 120: the training configs' rate
def test_stress_reports_finite_envs_within_joint_limits(character, physics_hz):
    result = train("stress", "--character", character, "--envs", "4", "--steps", "40", "--terrain", "perlin", "--projectiles",
                   "--physics-hz", str(physics_hz), "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["physics_hz"] == physics_hz and report["env_steps"] == 160 and report["nonfinite_envs"] == 0 and report["cubes_thrown"] == 8
    assert report["worst_limit_violation_rad"] <= 0.05  # the simulator's documented limit tolerance
    assert 0.0 < report["worst_torque_ratio"] <= 1.01  # servo torques within their limits
    assert 0.0 <= report["worst_penetration_m"] <= 0.02  # the stress bar
    assert report["worst_projectile_penetration_m"] > 0.0  # the cubes reached the character or the ground
    assert report["contact_overflow"] == 0  # no contact went without a row


def test_output_files_take_the_process_umask(tmp_path):
    import torch

    from warp_regail import load_character
    from warp_regail.assets import motion
    from warp_regail.learn.checkpoint import save_checkpoint

    character = load_character("humanoid")
    previous = os.umask(0o022)
    try:
        save_checkpoint(str(tmp_path / "checkpoint.pt"), {"layer": torch.nn.Linear(2, 2)}, {})
        motion.save_clip(motion.load_clip(motion.bundled_clip_path(character), character), str(tmp_path / "clip.json"))
    finally:
        os.umask(previous)
    result = subprocess.run(["sh", "-c", f"umask 027 && exec {sys.executable} train.py export --character humanoid "
                             f"--out {tmp_path / 'walk.usda'}"], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    modes = {path.name: path.stat().st_mode & 0o777 for path in tmp_path.iterdir()}
    assert modes == {"checkpoint.pt": 0o644, "clip.json": 0o644, "walk.usda": 0o640}  # no leftover temporary files either

"""export-policy: onnxruntime on the exported file against torch and the Warp action kernel, and a
simulator driven by the ONNX policy against the torch rollout."""

import json

import numpy as np
import pytest
import torch
import warp as wp

from conftest import random_policy_run
from test_cli import train

ort = pytest.importorskip("onnxruntime", reason="onnxruntime is a test extra (pip install -e '.[test]')")
pytest.importorskip("onnx", reason="onnx is a test extra (pip install -e '.[test]')")

from warp_regail.kernels import control as control_kernels  # noqa: E402
from warp_regail.task.env import action_layout  # noqa: E402
from warp_regail.tools.play import load_run  # noqa: E402

STEPS = 6


def export(run_dir, tmp_path):
    out = tmp_path / "policy.onnx"
    result = train("export-policy", "--run-dir", str(run_dir), "--out", str(out), "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    return ort.InferenceSession(str(out), providers=["CPUExecutionProvider"]), report


def kernel_servo(character, actions, fixed_gains):
    """Servo targets and gains from kernels/control.py, the env's own mapping."""
    n, dofs = actions.shape[0], character.num_dofs
    dof_action, dof_gain_action, _ = action_layout(character, fixed_gains)
    arrays = [wp.array(a, dtype=int) for a in (dof_action, dof_gain_action)]
    arrays += [wp.array(character.dof_array(name).astype(np.float32)) for name in ("lower", "upper", "stiffness_max", "damping_max")]
    outputs = [wp.zeros((n, dofs), dtype=float) for _ in range(3)]
    wp.launch(control_kernels.actions_to_servo, dim=(n, dofs), inputs=[wp.array(actions, dtype=float), *arrays], outputs=outputs)
    return [o.numpy() for o in outputs]


@pytest.mark.parametrize("fixed_gains", [False, True])
def test_onnxruntime_equals_torch_and_the_action_kernel(tmp_path, fixed_gains):
    run_dir = random_policy_run(tmp_path / "run", [f"env.fixed_gains={str(fixed_gains).lower()}"])
    session, report = export(run_dir, tmp_path)
    assert [i.name for i in session.get_inputs()] == ["observation"]
    assert [o.name for o in session.get_outputs()] == ["action", "target", "stiffness", "damping"]
    config, env, actor_critic = load_run(str(run_dir), 1)
    assert report["observations"] == env.features.observations["policy"].shape[1] and report["actions"] == env.num_actions
    meta = session.get_modelmeta().custom_metadata_map
    assert json.loads(meta["observation_names"]) == env.features.columns["policy"]
    assert float(meta["control_hz"]) == pytest.approx(1.0 / env.dt)
    rng = np.random.default_rng(0)
    mean = actor_critic.policy_normalizer.mean.numpy()
    observation = (mean + rng.normal(0, 4, (64, report["observations"]))).astype(np.float32)  # some past the clip
    action, target, stiffness, damping = session.run(None, {"observation": observation})
    expected = actor_critic.mean_action({"policy": torch.from_numpy(observation)}).clamp(-1, 1).numpy()
    assert np.abs(expected).max() == 1.0 and np.abs(expected).min() < 0.9  # both sides of the clamp are exercised
    assert np.abs(action - expected).max() <= 1e-5
    for ours, theirs in zip((target, stiffness, damping), kernel_servo(env.character, expected, fixed_gains)):
        if fixed_gains and ours is not target:  # the kernel leaves gains alone: the simulator holds half of max
            theirs = np.broadcast_to(0.5 * env.character.dof_array("stiffness_max" if ours is stiffness else "damping_max"), ours.shape)
        assert np.abs(ours - theirs).max() <= 1e-5 * max(1.0, np.abs(theirs).max())


def test_simulator_driven_by_onnx_reproduces_the_torch_rollout(tmp_path):
    run_dir = random_policy_run(tmp_path / "run")
    session, _ = export(run_dir, tmp_path)
    rollouts = []
    for use_onnx in (False, True):
        _, env, actor_critic = load_run(str(run_dir), 1)
        observations, q = env.observations(), []
        for _ in range(STEPS):
            if use_onnx:
                action, target, stiffness, damping = session.run(None, {"observation": observations["policy"].numpy()})
                actions = torch.from_numpy(action)
            else:
                actions = actor_critic.mean_action(observations).clamp(-1.0, 1.0)
            observations, _, terminated, _, _ = env.step(actions)
            assert not terminated.any()
            if use_onnx:  # what the env handed the simulator is what the file says
                for name, value in (("target", target), ("stiffness", stiffness), ("damping", damping)):
                    assert np.abs(getattr(env.sim.control, name).numpy() - value).max() <= 1e-5 * max(1.0, np.abs(value).max()), name
            q.append(env.q.clone().numpy())
        rollouts.append(np.array(q))
    assert np.abs(rollouts[0][-1] - rollouts[0][0]).max() > 1e-2  # the character moved
    # Actions agree to 1e-5; that can move a servo across the band where it gets a torque-limit row, and with
    # a row the solve lands within PGS's residual of the one without (1.1e-4 here, 1.2e-5 before such rows).
    assert np.abs(rollouts[1] - rollouts[0]).max() <= 1e-3


@pytest.mark.parametrize("out, words", [("policy.pt", "must end in .onnx"), ("missing/policy.onnx", "cannot write there (No such file or directory)")])
def test_bad_output_path_gives_a_one_line_error(tmp_path, capsys, out, words):
    from train import main

    status = main(["export-policy", "--run-dir", str(tmp_path), "--out", str(tmp_path / out)])
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert status == 1 and len(errors) == 1 and words in errors[0], errors

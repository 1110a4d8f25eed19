"""`export-policy`: a trained policy as one ONNX file for engines (docs/policy-onnx.md).

The graph holds what runs between the env's raw policy observation and the simulator's servo
controls at play time: the running observation normaliser (frozen), the policy's mean MLP, the
clamp to the [-1, 1] action box, and the action mapping of kernels/control.py onto servo targets
(rad) and gains (N·m/rad, N·m·s/rad). The observation features themselves (Φ, goals, the terrain
ray) are the simulator's; their column names travel in the file's metadata.
"""

from __future__ import annotations

import json
import os

import numpy as np
import torch
from torch import nn

from ..errors import InputError
from ..learn.networks import ActorCritic
from ..task.env import action_layout

INPUTS = ("observation",)
OUTPUTS = ("action", "target", "stiffness", "damping")
OPSET = 17


class DeployedPolicy(nn.Module):
    """observation (batch, obs) float32 -> action (batch, actions) in [-1, 1], target (batch, dofs) rad,
    stiffness (batch, dofs) N·m/rad, damping (batch, dofs) N·m·s/rad; with fixed gains the gains are
    half of max, as the simulator holds them."""

    def __init__(self, actor_critic: ActorCritic, character, fixed_gains: bool):
        super().__init__()
        normalizer = actor_critic.policy_normalizer
        self.mean_mlp = actor_critic.policy.mean
        self.clip = float(normalizer.clip)
        self.register_buffer("obs_mean", normalizer.mean.float().clone())
        self.register_buffer("obs_std", normalizer.var.sqrt().clamp_min(normalizer.min_std).float().clone())
        dof_action, dof_gain_action, _ = action_layout(character, fixed_gains)
        self.fixed_gains = fixed_gains
        self.register_buffer("dof_action", torch.tensor(dof_action, dtype=torch.long))
        self.register_buffer("dof_gain_action", torch.tensor(np.maximum(dof_gain_action, 0), dtype=torch.long))
        for name in ("lower", "upper", "stiffness_max", "damping_max"):
            self.register_buffer(name, torch.tensor(character.dof_array(name), dtype=torch.float32))

    def forward(self, observation: torch.Tensor):
        normalised = ((observation - self.obs_mean) / self.obs_std).clamp(-self.clip, self.clip)
        action = self.mean_mlp(normalised).clamp(-1.0, 1.0)
        target = self.lower + 0.5 * (action[:, self.dof_action] + 1.0) * (self.upper - self.lower)
        if self.fixed_gains:
            half = torch.ones_like(target) * 0.5
            return action, target, half * self.stiffness_max, half * self.damping_max
        stiffness = 0.5 * (action[:, self.dof_gain_action] + 1.0) * self.stiffness_max
        damping = 0.5 * (action[:, self.dof_gain_action + 1] + 1.0) * self.damping_max
        return action, target, stiffness, damping


def metadata(config, env) -> dict:
    """Strings stored in the ONNX file's metadata_props: what a user needs to feed and read it."""
    character = env.character
    return {"generator": "warp_regail", "character": character.name, "control_hz": str(1.0 / env.dt),
            "fixed_gains": str(bool(config.env.fixed_gains)).lower(),
            "observation_names": json.dumps(env.features.columns["policy"]),
            "dof_names": json.dumps([name for joint in character.joints for name in joint.dof_names]),
            "action_layout": json.dumps(dict(zip(("dof_target_column", "dof_gain_column"),
                                                 [a.tolist() for a in action_layout(character, config.env.fixed_gains)[:2]])))}


def export_policy(run_dir: str, out: str) -> dict:
    from .play import load_run

    try:
        import onnx  # an optional dependency: only this command needs it
    except ImportError:
        raise InputError("export-policy needs the onnx package (pip install onnx, or the package's [test] extra)") from None

    if not out.endswith(".onnx"):
        raise InputError(f"policy output {out} must end in .onnx")
    directory = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(directory):
        raise InputError(f"cannot write {out}: directory {directory} does not exist")
    config, env, actor_critic = load_run(run_dir, 1)
    deployed = DeployedPolicy(actor_critic.cpu(), env.character, config.env.fixed_gains).eval()
    example = env.observations()["policy"].cpu()
    torch.onnx.export(deployed, (example,), out, input_names=list(INPUTS), output_names=list(OUTPUTS), opset_version=OPSET,
                      dynamic_axes={name: {0: "batch"} for name in INPUTS + OUTPUTS}, dynamo=False)
    model = onnx.load(out)
    for key, value in metadata(config, env).items():
        model.metadata_props.add(key=key, value=value)
    model.doc_string = __doc__.splitlines()[0]
    onnx.checker.check_model(model)
    onnx.save(model, out)
    return {"run_dir": run_dir, "out": out, "observations": example.shape[1], "actions": env.num_actions,
            "dofs": env.character.num_dofs, "opset": OPSET}

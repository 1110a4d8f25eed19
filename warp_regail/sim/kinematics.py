"""Kinematics stage: link poses from q, link velocities from (q, qd), and clip playback."""

from __future__ import annotations

import numpy as np
import warp as wp

from ..assets.character import Character
from ..kernels import kinematics as kernels
from .model import Model, State


def forward_kinematics(model: Model, state: State):
    wp.launch(
        kernels.forward_kinematics,
        dim=model.num_envs,
        inputs=[state.q, model.link_parent, model.link_pos, model.link_rot, model.dof_anchor,
                model.link_dof_start, model.link_dof_count, model.dof_axis],
        outputs=[state.link_transform, state.dof_anchor_world, state.dof_axis_world],
        device=model.device,
    )


def link_velocities(model: Model, state: State):
    wp.launch(
        kernels.link_velocities,
        dim=model.num_envs,
        inputs=[state.qd, model.link_parent, model.link_dof_start, model.link_dof_count,
                state.link_transform, state.dof_anchor_world, state.dof_axis_world],
        outputs=[state.link_linear_velocity, state.link_angular_velocity],
        device=model.device,
    )


def evaluate(character: Character, q: np.ndarray, qd: np.ndarray | None = None, device: str | None = None) -> dict:
    """Batched kinematics of many states at once (one env per row), returned as numpy arrays:
    link_pos (N, L, 3), link_quat (N, L, 4) as w,x,y,z, and with qd also link_linear_velocity and
    link_angular_velocity (N, L, 3), world frame."""
    q = np.atleast_2d(np.asarray(q, dtype=np.float32))
    if q.shape[1] != character.nq:
        raise ValueError(f"q has {q.shape[1]} coordinates per row, character '{character.name}' has nq = {character.nq}")
    model = Model.from_character(character, len(q), device)
    state = State.zeros(model)
    state.q.assign(q)
    forward_kinematics(model, state)
    transforms = state.link_transform.numpy()
    result = {"link_pos": transforms[..., :3].astype(np.float64),
              "link_quat": transforms[..., [6, 3, 4, 5]].astype(np.float64)}
    if qd is not None:
        qd = np.atleast_2d(np.asarray(qd, dtype=np.float32))
        if qd.shape != (len(q), character.nv):
            raise ValueError(f"qd has shape {qd.shape}, expected ({len(q)}, {character.nv})")
        state.qd.assign(qd)
        link_velocities(model, state)
        result["link_linear_velocity"] = state.link_linear_velocity.numpy().astype(np.float64)
        result["link_angular_velocity"] = state.link_angular_velocity.numpy().astype(np.float64)
    return result

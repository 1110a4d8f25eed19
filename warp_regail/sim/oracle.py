"""Validation helpers of the simulator (numpy, float64): the mass matrix, bias forces, forward
accelerations and ∂C/∂qd at the current state, the quantities MuJoCo computes for the same MJCF. They
launch outside the recorded step."""

from __future__ import annotations

import numpy as np
import torch
import warp as wp

from ..kernels import dynamics


def as_array(value, shape: tuple, name: str) -> np.ndarray | torch.Tensor:
    if isinstance(value, torch.Tensor):
        value = value.detach()
    else:
        value = np.asarray(value, dtype=np.float32)
    if tuple(value.shape) != shape:
        raise ValueError(f"{name} has shape {tuple(value.shape)}, expected {shape}")
    return value


class Oracle:
    """Mixed into Simulator: reads its model, state and recorded kinematics/dynamics launches."""

    def mass_matrix(self) -> np.ndarray:
        """H(q) with armature, (num_envs, nv, nv): MuJoCo's mj_fullM."""
        self._run(self._kinematics + self._dynamics)
        return self.state.mass_matrix.numpy().astype(np.float64)

    def bias_forces(self) -> np.ndarray:
        """C(q, qd) with gravity minus Jᵀ·external wrenches, (num_envs, nv): MuJoCo's qfrc_bias − xfrc term."""
        self._run(self._kinematics + self._dynamics)
        return self.state.bias_force.numpy().astype(np.float64)

    def passive_forces(self) -> np.ndarray:
        """Joint damping and springs, −d qd − k (q − q_ref), (num_envs, nv): MuJoCo's qfrc_passive."""
        c = self.character
        out = np.zeros((self.num_envs, c.nv))
        if c.joints:
            q, qd = self.state.q.numpy().astype(np.float64), self.state.qd.numpy().astype(np.float64)
            out[:, 6:] = -c.dof_array("damping") * qd[:, 6:] - c.dof_array("spring_stiffness") * (q[:, 7:] - c.dof_array("spring_ref"))
        return out

    def forward_acceleration(self, tau) -> np.ndarray:
        """qdd = H⁻¹(τ + passive − C) for generalised forces τ (num_envs, nv), without servos or constraints:
        MuJoCo's qacc with qfrc_applied = τ (its passive forces included)."""
        tau = as_array(tau, (self.num_envs, self.character.nv), "tau")
        tau = tau.cpu().numpy() if isinstance(tau, torch.Tensor) else tau
        rhs = (np.asarray(tau, np.float64) + self.passive_forces() - self.bias_forces()).astype(np.float32)
        n, nv = self.num_envs, self.character.nv
        qdd = wp.zeros((n, nv, 1), dtype=float, device=self.device)

        def zeros(*shape):
            return wp.zeros(shape, dtype=float, device=self.device)

        # The step's solve with no servo terms, θ = 0, qd = 0 and h = 1 returns H⁻¹ rhs.
        factor = zeros(n, nv, nv)
        wp.launch(dynamics.implicit_matrix, dim=(n, nv), device=self.device,
                  inputs=[self.model.dof_parent, self.state.mass_matrix, zeros(n, nv), self.state.bias_velocity_derivative, 0.0,
                          wp.array(rhs, dtype=float, device=self.device), factor, qdd, 0])
        wp.launch(dynamics.implicit_factor_solve, dim=n, device=self.device,
                  inputs=[self.model.dof_parent, self.model.dof_path, self.model.dof_depth, zeros(n, nv), 1.0, factor, qdd])
        return qdd.numpy()[..., 0].astype(np.float64)

    def bias_velocity_derivative(self) -> np.ndarray:
        """∂C/∂qd, (num_envs, nv, nv): the term MuJoCo's implicit integrator puts into its step matrix."""
        self._run(self._kinematics + self._dynamics)
        return self.state.bias_velocity_derivative.numpy().astype(np.float64)

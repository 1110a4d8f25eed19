"""Does our simulator agree with MuJoCo on a character? FK, H, C and q̈ at random non-zero states against
MuJoCo on the same MJCF (float64), and a short max-gain stability check. A user tool: someone who
brings their own character runs it before training (`train.py validate`)."""

from __future__ import annotations

import numpy as np
import warp as wp

from ..assets.character import Character
from ..assets.reader import load_character
from ..assets.rotations import rotation_angle
from ..sim.simulator import Simulator

TOLERANCES = {
    "link_position_m": 1e-5,  # absolute
    "link_rotation_rad": 1e-5,  # absolute
    "mass_matrix": 1e-5,  # relative to max |H|
    "bias_forces": 1e-4,  # relative to max |C|
    "acceleration_abs": 1e-3,  # rad/s², passes if either this or the relative bound holds
    "acceleration_rel": 1e-4,
}
STABILITY_SECONDS = 2.0


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise ImportError("validate needs MuJoCo as the reference: pip install mujoco") from None
    return mujoco


def random_states(character: Character, rng: np.random.Generator, count: int):
    """Non-zero states: angles inside the limits, random root pose, velocities ~ N(0, 1)."""
    q = np.zeros((count, character.nq))
    q[:, 0:3] = rng.normal(0.0, 0.5, (count, 3)) + [0.0, 0.0, 1.0]
    quat = rng.normal(size=(count, 4))
    q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    q[:, 7:] = rng.uniform(character.dof_array("lower"), character.dof_array("upper"), (count, character.num_dofs))
    return q, rng.normal(0.0, 1.0, (count, character.nv))


def _reference(mujoco, character: Character):
    model = mujoco.MjModel.from_xml_path(character.path)
    model.opt.disableflags |= (mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
                               | mujoco.mjtDisableBit.mjDSBL_ACTUATION)
    return model, mujoco.MjData(model)


def compare_dynamics(character: Character, states: int, device: str | None, seed: int) -> dict:
    """Worst errors of FK, H, C and q̈ (random τ) against MuJoCo."""
    mujoco = _mujoco()
    model, data = _reference(mujoco, character)
    rng = np.random.default_rng(seed)
    q, qd = random_states(character, rng, states)
    tau = rng.normal(0.0, 20.0, (states, character.nv))
    simulator = Simulator(character, states, device=device, joint_limits=False)
    simulator.set_state(q, qd)
    poses = simulator.state.link_transform.numpy().astype(np.float64)
    mass_matrix, bias = simulator.mass_matrix(), simulator.bias_forces()
    acceleration = simulator.forward_acceleration(tau)
    errors = dict.fromkeys(["link_position_m", "link_rotation_rad", "mass_matrix", "bias_forces", "acceleration_abs",
                            "acceleration_rel"], 0.0)
    reference_mass = np.zeros((model.nv, model.nv))
    for i in range(states):
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q[i], qd[i], tau[i]
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, reference_mass)
        ours_quat = poses[i, :, [6, 3, 4, 5]].T
        acceleration_error = np.abs(acceleration[i] - data.qacc).max()
        for key, value in [
            ("link_position_m", np.abs(poses[i, :, :3] - data.xpos[1:]).max()),
            ("link_rotation_rad", rotation_angle(ours_quat, data.xquat[1:]).max()),
            ("mass_matrix", np.abs(mass_matrix[i] - reference_mass).max() / np.abs(reference_mass).max()),
            ("bias_forces", np.abs(bias[i] - data.qfrc_bias).max() / max(np.abs(data.qfrc_bias).max(), 1e-12)),
            ("acceleration_abs", acceleration_error),
            ("acceleration_rel", acceleration_error / max(np.abs(data.qacc).max(), 1e-12)),
        ]:
            errors[key] = max(errors[key], float(value))
    return errors


def stability_check(character: Character, device: str | None, seed: int, seconds: float = STABILITY_SECONDS,
                    envs: int = 4) -> dict:
    """Floating without gravity or contact, every servo at kp_max and kd_max, random targets inside the
    limits each control step: no NaN, and kinetic energy (½ qdᵀ H qd) below the servos' elastic capacity
    Σ ½ kp_max (range)²."""
    simulator = Simulator(character, envs, device=device, gravity=False)
    rng = np.random.default_rng(seed)
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    kp = np.tile(character.dof_array("stiffness_max"), (envs, 1))
    kd = np.tile(character.dof_array("damping_max"), (envs, 1))
    bound = float(np.sum(0.5 * character.dof_array("stiffness_max") * (upper - lower) ** 2))
    energy, finite, steps = 0.0, True, round(30 * seconds)
    for step in range(steps):
        simulator.set_targets(rng.uniform(lower, upper, kp.shape), kp, kd)
        simulator.step()
        qd = simulator.qd.cpu().numpy().astype(np.float64)
        if not np.all(np.isfinite(qd)):
            finite = False
            break
        if step % 10 == 9 or step == steps - 1:
            mass = simulator.mass_matrix()
            energy = max(energy, float(np.max(0.5 * np.einsum("ni,nij,nj->n", qd, mass, qd))))
    return {"seconds": seconds, "finite": finite, "max_kinetic_energy_J": energy, "energy_bound_J": bound,
            "passed": finite and energy < bound}


def validate(character_name_or_path: str, states: int = 8, device: str | None = None, seed: int = 0) -> dict:
    """Compare our FK, H, C and q̈ with MuJoCo on `states` random non-zero states and run the stability
    check. Returns worst errors, tolerances, the stability result and an overall `passed`."""
    character = load_character(character_name_or_path)
    device = str(wp.get_device(device))
    errors = compare_dynamics(character, states, device, seed)
    checks = {key: errors[key] <= TOLERANCES[key] for key in ("link_position_m", "link_rotation_rad", "mass_matrix", "bias_forces")}
    checks["acceleration"] = (errors["acceleration_abs"] <= TOLERANCES["acceleration_abs"]
                              or errors["acceleration_rel"] <= TOLERANCES["acceleration_rel"])
    stability = stability_check(character, device, seed)
    return {
        "character": character.name,
        "path": character.path,
        "states": states,
        "device": device,
        "errors": errors,
        "tolerances": dict(TOLERANCES),
        "checks": checks,
        "stability": stability,
        "passed": all(checks.values()) and stability["passed"],
    }

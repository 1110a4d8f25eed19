"""Does our simulator agree with MuJoCo on a character, and will it hold together? FK, H, C and q̈ at
random non-zero states against MuJoCo on the same MJCF (float64), a short max-gain stability check, the
shape pairs that overlap at rest without an exclusion, and a short settle on the ground. A user tool:
someone who brings their own character runs it before training (`train.py validate`); each failed
check comes with its reason in words."""

from __future__ import annotations

import numpy as np
import warp as wp

from ..assets.character import Character
from ..assets.reader import load_character
from ..assets.rotations import rotation_angle
from ..errors import CharacterError
from ..sim.simulator import Simulator
from .stress import lift_clear_of_ground

TOLERANCES = {
    "link_position_m": 1e-5,  # absolute
    "link_rotation_rad": 1e-5,  # absolute
    "mass_matrix": 1e-5,  # relative to max |H|
    "bias_forces": 1e-4,  # relative to max |C|
    "acceleration_abs": 1e-3,  # rad/s², passes if either this or the relative bound holds
    "acceleration_rel": 1e-4,
}
STABILITY_SECONDS = 2.0
REST_OVERLAP_M = 0.001  # shapes of two links that may collide, overlapping deeper than this at q = 0
SETTLE_SECONDS = 1.0
SETTLE_PENETRATION_M = 0.02  # stress's bar for ground and self penetration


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


def mujoco_model(mujoco, path: str):
    """MuJoCo's model of the file, its refusal as one CharacterError line (e.g. a missing material)."""
    try:
        return mujoco.MjModel.from_xml_path(path)
    except ValueError as error:
        reason = "; ".join(line.strip() for line in str(error).splitlines() if line.strip())
        raise CharacterError(f"{path}: MuJoCo refuses the file: {reason}") from None


def _reference(mujoco, character: Character):
    model = mujoco_model(mujoco, character.path)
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


def rest_overlaps(character: Character, device: str | None = None, depth: float = REST_OVERLAP_M) -> list:
    """(link a, link b, overlap m) of the link pairs that self-collision tests (not adjacent, not excluded)
    whose shapes overlap deeper than `depth` at q = 0, deepest first: they would push apart from the start."""
    simulator = Simulator(character, 1, device=device, contacts=True)
    simulator.set_state(character.rest_q()[None], np.zeros((1, character.nv)))
    simulator.collide()
    distance = simulator.contact_distance("self").cpu().numpy()[0]
    first, second = simulator.slots.pair_link_a.numpy(), simulator.slots.pair_link_b.numpy()
    deepest = {}
    for a, b, d in zip(first, second, distance):
        key = (int(min(a, b)), int(max(a, b)))
        deepest[key] = min(deepest.get(key, 0.0), float(d))
    return sorted(((a, b, -d) for (a, b), d in deepest.items() if -d > depth), key=lambda pair: -pair[2])


def settle_check(character: Character, device: str | None, seed: int, seconds: float = SETTLE_SECONDS) -> dict:
    """Four envs put 2 cm above flat ground: servos at max gains holding the rest pose, a ragdoll (gains 0),
    and two at random targets and gains (stress's drive). No NaN, and ground and self penetration within
    SETTLE_PENETRATION_M (slots already overlapping at rest are rest_overlaps' to report, not counted)."""
    envs = 4
    simulator = Simulator(character, envs, device=device, contacts=True)
    lift_clear_of_ground(simulator, np.tile(character.rest_q(), (envs, 1)), 0.02)
    simulator.collide()
    counted = simulator.contact_distance("self").cpu().numpy()[0] >= -REST_OVERLAP_M
    rng = np.random.default_rng(seed)
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    kp_max, kd_max = character.dof_array("stiffness_max"), character.dof_array("damping_max")
    scale = np.array([1.0, 0.0, 1.0, 1.0])[:, None]
    deepest, finite = {"ground": 0.0, "self": 0.0}, True
    for _ in range(round(30 * seconds)):
        target = rng.uniform(lower, upper, (envs, character.num_dofs))
        target[:2] = 0.0
        gains = scale * np.vstack([np.ones((2, character.num_dofs)), rng.uniform(0.0, 1.0, (2, character.num_dofs))])
        simulator.set_targets(target, gains * kp_max, gains * kd_max)
        simulator.step()
        if not (np.isfinite(simulator.q.cpu().numpy()).all() and np.isfinite(simulator.qd.cpu().numpy()).all()):
            finite = False
            break
        for kind in deepest:
            distance = simulator.deepest_contact_distance(kind).cpu().numpy()
            distance = distance[:, counted] if kind == "self" else distance
            deepest[kind] = max(deepest[kind], float(-distance.min()) if distance.size else 0.0)
        simulator.clear_deepest()
    return {"seconds": seconds, "finite": finite, "worst_ground_penetration_m": deepest["ground"],
            "worst_self_penetration_m": deepest["self"],
            "passed": finite and max(deepest.values()) <= SETTLE_PENETRATION_M}


def explain(character: Character, errors: dict, checks: dict, stability: dict, overlaps: list, settle: dict) -> dict:
    """Failed check -> why, in words, with what to do."""
    why = {}
    for key, what in (("link_position_m", "link positions"), ("link_rotation_rad", "link orientations"),
                      ("mass_matrix", "the mass matrix H"), ("bias_forces", "the bias forces C")):
        if not checks[key]:
            why[key] = (f"{what} differ from MuJoCo's by {errors[key]:.3g} (tolerance {TOLERANCES[key]:g}): the file "
                        "uses something this reader takes differently from MuJoCo; please report it with the file")
    if not checks["acceleration"]:
        why["acceleration"] = (f"q̈ differs from MuJoCo's by {errors['acceleration_abs']:.3g} rad/s² "
                               f"({errors['acceleration_rel']:.3g} relative) while H and C agree: joint damping, springs "
                               "or armature are read differently")
    if not stability["passed"]:
        kp = character.dof_array("stiffness_max")
        if not stability["finite"]:
            why["stability"] = "the state went non-finite with every servo at kp_max and kd_max: lower kp_max or raise kd_max"
        elif not kp.any():
            why["stability"] = ("no DOF has a servo (kp_max = 0 everywhere): the file has no position actuators and no "
                                "torque limits; `train.py convert --kp-max N --torque-max N` gives them")
        else:
            why["stability"] = (f"kinetic energy reached {stability['max_kinetic_energy_J']:.4g} J, above what the servos "
                                f"can store ({stability['energy_bound_J']:.4g} J): kd_max is too small for kp_max")
    if overlaps:
        names = ", ".join(f"{character.links[a].name}-{character.links[b].name} {1000 * d:.0f} mm" for a, b, d in overlaps[:5])
        count = len(overlaps)
        why["rest_overlap"] = (f"{count} link pair{'s overlap' if count > 1 else ' overlaps'} at rest and would push apart "
                               "from the first step "
                               f"({names}{', …' if len(overlaps) > 5 else ''}): add <contact><exclude body1 body2/> for "
                               "them, or `train.py convert` the file (it writes the exclusions)")
    if not settle["passed"]:
        if not settle["finite"]:
            why["settle"] = "the state went non-finite within a second on the ground: check rest overlaps, kp_max and masses"
        else:
            worst = max(settle["worst_ground_penetration_m"], settle["worst_self_penetration_m"])
            why["settle"] = (f"shapes sank {1000 * worst:.0f} mm into the ground or each other within a second (allowed "
                             f"{1000 * SETTLE_PENETRATION_M:.0f} mm): links too light or too thin for their servos")
    return why


def validate(character_name_or_path: str, states: int = 8, device: str | None = None, seed: int = 0) -> dict:
    """Compare our FK, H, C and q̈ with MuJoCo on `states` random non-zero states, run the stability check,
    look for shapes overlapping at rest and let the character settle on the ground. Returns worst errors,
    tolerances, every check, why each failed one failed (`failed`), and an overall `passed`."""
    character = load_character(character_name_or_path)
    device = str(wp.get_device(device))
    errors = compare_dynamics(character, states, device, seed)
    checks = {key: errors[key] <= TOLERANCES[key] for key in ("link_position_m", "link_rotation_rad", "mass_matrix", "bias_forces")}
    checks["acceleration"] = (errors["acceleration_abs"] <= TOLERANCES["acceleration_abs"]
                              or errors["acceleration_rel"] <= TOLERANCES["acceleration_rel"])
    stability = stability_check(character, device, seed)
    overlaps = rest_overlaps(character, device)
    settle = settle_check(character, device, seed)
    checks.update(stability=stability["passed"], rest_overlap=not overlaps, settle=settle["passed"])
    return {
        "character": character.name,
        "path": character.path,
        "states": states,
        "device": device,
        "errors": errors,
        "tolerances": dict(TOLERANCES),
        "checks": checks,
        "stability": stability,
        "rest_overlaps": [{"links": [character.links[a].name, character.links[b].name], "overlap_m": d} for a, b, d in overlaps],
        "settle": settle,
        "failed": explain(character, errors, checks, stability, overlaps, settle),
        "passed": all(checks.values()),
    }

"""Dynamics kernels against MuJoCo (float64) on the same MJCF: H, C, ∂C/∂qd, q̈, contact-free
trajectories, and one stable-PD substep against a numpy reference built from MuJoCo's M and C."""

import mujoco
import numpy as np
import pytest

from conftest import CHARACTERS, FEATURES, random_state
from warp_regail import load_character
from warp_regail.sim.model import subtree_ends
from warp_regail.sim.simulator import Simulator

STATES = 6
WITH_PASSIVE = CHARACTERS + [FEATURES]  # FEATURES: passive springs and damping, cylinders, ellipsoids, 2-hinge bodies, offset pivots


def oracle(character, integrator=None, timestep=None):
    """MuJoCo on the character's file with contacts, limits and its own actuators off."""
    model = mujoco.MjModel.from_xml_path(character.path)
    model.opt.disableflags |= (mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
                               | mujoco.mjtDisableBit.mjDSBL_ACTUATION)
    if integrator is not None:
        model.opt.integrator = integrator
    if timestep is not None:
        model.opt.timestep = timestep
    return model, mujoco.MjData(model)


def evaluate(model, data, q, qd):
    data.qpos[:] = q
    data.qvel[:] = qd
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    return mass, data.qfrc_bias.copy()


def bias_derivative(model, data, q, qd, step=1e-3):
    """∂qfrc_bias/∂qvel by central differences: exact up to rounding, C being quadratic in qd."""
    columns = []
    for j in range(model.nv):
        plus, minus = qd.copy(), qd.copy()
        plus[j] += step
        minus[j] -= step
        columns.append((evaluate(model, data, q, plus)[1] - evaluate(model, data, q, minus)[1]) / (2 * step))
    return np.stack(columns, axis=1)


@pytest.fixture(params=CHARACTERS, ids=lambda name: name.rsplit("/", 1)[-1])
def setup(request, device):
    character = load_character(request.param)
    q, qd = random_state(character, np.random.default_rng(3), STATES)
    simulator = Simulator(character, STATES, device=device, joint_limits=False, conserve_momentum=False)
    simulator.set_state(q, qd)
    return character, simulator, q, qd


@pytest.mark.parametrize("setup", WITH_PASSIVE, indirect=True, ids=lambda name: name.rsplit("/", 1)[-1])
def test_mass_matrix_matches_mujoco(setup):
    character, simulator, q, qd = setup
    model, data = oracle(character)
    ours = simulator.mass_matrix()
    for i in range(STATES):
        mass, _ = evaluate(model, data, q[i], qd[i])
        assert np.abs(ours[i] - mass).max() <= 1e-5 * np.abs(mass).max()


@pytest.mark.parametrize("setup", WITH_PASSIVE, indirect=True, ids=lambda name: name.rsplit("/", 1)[-1])
def test_bias_forces_match_mujoco(setup):
    character, simulator, q, qd = setup
    model, data = oracle(character)
    ours = simulator.bias_forces()
    for i in range(STATES):
        _, bias = evaluate(model, data, q[i], qd[i])
        assert np.abs(ours[i] - bias).max() <= 1e-4 * np.abs(bias).max()


@pytest.mark.parametrize("setup", WITH_PASSIVE, indirect=True, ids=lambda name: name.rsplit("/", 1)[-1])
def test_velocity_terms_match_mujoco_without_gravity(setup):
    """Gravity dominates C at moderate speeds; without it C is all Coriolis, centrifugal and the Euler
    joints' apparent-derivative terms."""
    character, simulator, q, qd = setup
    model, data = oracle(character)
    model.opt.gravity[:] = 0.0
    fast = Simulator(character, STATES, device=simulator.device, gravity=False, joint_limits=False)
    fast.set_state(q, 3.0 * qd)
    ours = fast.bias_forces()
    for i in range(STATES):
        _, bias = evaluate(model, data, q[i], 3.0 * qd[i])
        assert np.abs(ours[i] - bias).max() <= 1e-4 * np.abs(bias).max()


def test_external_wrench_enters_bias_as_mujoco_xfrc(setup):
    character, simulator, q, qd = setup
    model, data = oracle(character)
    rng = np.random.default_rng(4)
    force = rng.normal(0.0, 50.0, (STATES, character.num_links, 3))
    torque = rng.normal(0.0, 10.0, (STATES, character.num_links, 3))
    simulator.set_external_wrench(force, torque)
    ours = simulator.bias_forces()
    for i in range(STATES):
        _, bias = evaluate(model, data, q[i], qd[i])
        applied = np.zeros(model.nv)
        for link in range(character.num_links):
            mujoco.mj_applyFT(model, data, force[i, link], torque[i, link], data.xipos[link + 1], link + 1, applied)
        expected = bias - applied
        assert np.abs(ours[i] - expected).max() <= 1e-4 * np.abs(expected).max()


@pytest.mark.parametrize("setup", WITH_PASSIVE, indirect=True, ids=lambda name: name.rsplit("/", 1)[-1])
def test_bias_velocity_derivative_matches_mujoco_differences(setup):
    character, simulator, q, qd = setup
    model, data = oracle(character)
    ours = simulator.bias_velocity_derivative()
    for i in range(2):
        expected = bias_derivative(model, data, q[i], qd[i])
        assert np.abs(ours[i] - expected).max() <= 1e-4 * np.abs(expected).max()


@pytest.mark.parametrize("setup", WITH_PASSIVE, indirect=True, ids=lambda name: name.rsplit("/", 1)[-1])
def test_forward_acceleration_matches_mujoco(setup):
    character, simulator, q, qd = setup
    model, data = oracle(character)
    tau = np.random.default_rng(5).normal(0.0, 20.0, (STATES, character.nv))
    ours = simulator.forward_acceleration(tau)
    for i in range(STATES):
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q[i], qd[i], tau[i]
        mujoco.mj_forward(model, data)
        error = np.abs(ours[i] - data.qacc).max()
        assert error <= 1e-3 or error <= 1e-4 * np.abs(data.qacc).max()
        if character.dof_array("damping").any() or character.dof_array("spring_stiffness").any():
            passive = np.zeros(model.nv)  # what MuJoCo's joint damping and springs add to qacc: far above our error
            mujoco.mj_solveM(model, data, passive.reshape(1, -1), data.qfrc_passive.reshape(1, -1))
            assert error < 0.01 * np.abs(passive).max()


@pytest.mark.parametrize("theta, integrator", [(0.0, mujoco.mjtIntegrator.mjINT_EULER),
                                               (1.0, mujoco.mjtIntegrator.mjINT_IMPLICIT)])
def test_trajectory_matches_mujoco_integrator(setup, theta, integrator):
    """100 contact-free substeps with gravity: θ = 0 is MuJoCo's Euler, θ = 1 its implicit integrator."""
    character, simulator, q, qd = setup
    h = 1.0 / 240.0
    model, data = oracle(character, integrator, h)
    ours = Simulator(character, STATES, device=simulator.device, timestep=h, joint_limits=False, conserve_momentum=False,
                     implicit_coriolis=theta)
    ours.set_state(q, qd)
    for _ in range(100):
        ours.substep()
    final_q, final_qd = ours.q.cpu().numpy(), ours.qd.cpu().numpy()
    for i in range(STATES):
        data.qpos[:], data.qvel[:] = q[i], qd[i]
        for _ in range(100):
            mujoco.mj_step(model, data)
        assert np.abs(final_q[i] - data.qpos).max() <= 1e-3
        assert np.abs(final_qd[i] - data.qvel).max() <= 1e-3 * max(1.0, np.abs(data.qvel).max())


def clamped_servo_step(mass, bias, derivative, q, qd, tau, gain, damping, spring, spring_ref, limit, h, theta):
    """qd⁺ of the stable-PD step whose servo torques are clamp(τ − g Δ, ±limit), Δ = qd⁺ − qd, and those
    torques, solved exactly by active sets: a servo at its limit leaves G and applies ±limit."""
    rate = qd[6:]
    side = np.zeros_like(tau)  # −1, 0, +1: at the lower limit, inside, at the upper limit
    for _ in range(len(tau) + 1):
        step = mass + theta * h * derivative
        step[6:, 6:] += np.diag(h * damping + h * h * spring + np.where(side == 0, h * gain, 0.0))
        force = -bias
        force[6:] += np.where(side == 0, tau, side * limit) - damping * rate - spring * (q[7:] + h * rate - spring_ref)
        velocity = qd + h * np.linalg.solve(step, force)
        torque = tau - gain * (velocity[6:] - rate)
        # a servo held at its limit stays there while its unclamped torque is past it
        held = np.where(np.abs(torque) > limit, np.sign(torque), 0.0)
        if np.array_equal(held, side):
            return velocity, np.clip(torque, -limit, limit)
        side = held
    raise AssertionError("active sets did not settle")


@pytest.mark.parametrize("setup", WITH_PASSIVE, indirect=True, ids=lambda name: name.rsplit("/", 1)[-1])
def test_stable_pd_substep_matches_numpy_reference(setup):
    """One substep with servos at random gains: qd⁺ = qd + h G⁻¹(τ − C − d qd − k (q + h qd − q_ref)) with
    G = M + diag(h (kd + d) + h² (kp + k)) + θ h ∂C/∂qd and τ = clip(kp (q* − q − h qd) − kd qd), from MuJoCo,
    with the total servo torque τ − (h kp + kd) Δ clamped to the limit (a clamped servo out of G, at its limit)."""
    character, simulator, q, qd = setup
    h, theta = 1.0 / 240.0, simulator.implicit_coriolis
    model, data = oracle(character)
    rng = np.random.default_rng(6)
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    kp_max, kd_max = character.dof_array("stiffness_max"), character.dof_array("damping_max")
    target = rng.uniform(lower, upper, (STATES, character.num_dofs))
    kp = rng.uniform(0.0, 1.0, target.shape) * kp_max
    kd = rng.uniform(0.0, 1.0, target.shape) * kd_max
    ours = Simulator(character, STATES, device=simulator.device, timestep=h, joint_limits=False, conserve_momentum=False)
    qd = 10.0 * qd  # fast enough that the servos' implicit part passes some limits
    ours.set_state(q, qd)
    ours.set_targets(target, kp, kd)
    ours.substep()
    passive = character.dof_array("damping")
    spring, spring_ref = character.dof_array("spring_stiffness"), character.dof_array("spring_ref")
    limit = character.dof_array("torque_limit")
    clamped = 0
    for i in range(STATES):
        mass, bias = evaluate(model, data, q[i], qd[i])
        rate = qd[i, 6:]
        tau = np.clip(kp[i] * (target[i] - q[i, 7:] - h * rate) - kd[i] * rate, -limit, limit)
        velocity, torque = clamped_servo_step(mass, bias, bias_derivative(model, data, q[i], qd[i]), q[i], qd[i], tau,
                                              h * kp[i] + kd[i], passive, spring, spring_ref, limit, h, theta)
        clamped += int(np.sum(np.abs(torque) >= limit))
        position = q[i].copy()
        mujoco.mj_integratePos(model, position, velocity, h)
        assert np.abs(ours.applied_torque.cpu().numpy()[i] - torque).max() <= 1e-3 * max(1.0, np.abs(torque).max())
        assert np.abs(ours.qd.cpu().numpy()[i] - velocity).max() <= 1e-4 * max(1.0, np.abs(velocity).max())
        assert np.abs(ours.q.cpu().numpy()[i] - position).max() <= 1e-5
    assert clamped > 0  # the test means something: some servos end at their limits


@pytest.mark.parametrize("name", CHARACTERS + [FEATURES], ids=lambda name: name.rsplit("/", 1)[-1])
def test_subtree_ranges_hold_exactly_each_links_descendants(name):
    """The dynamics kernels visit a link's subtree as the index range [link, link_subtree_end[link])."""
    character = load_character(name)
    parents = [link.parent for link in character.links]
    ends = subtree_ends(np.array(parents, dtype=np.int32), character.name)

    def descends_from(link, ancestor):
        while link > ancestor:
            link = parents[link]
        return link == ancestor

    for link in range(len(parents)):
        below = {other for other in range(len(parents)) if descends_from(other, link)}
        assert below == set(range(link, ends[link])), character.links[link].name


def test_links_out_of_depth_first_order_are_refused():
    # link 3 is a child of link 1, but link 2 (a child of the root) sits between them
    with pytest.raises(ValueError, match="depth-first"):
        subtree_ends(np.array([-1, 0, 0, 1], dtype=np.int32), "shuffled")
    with pytest.raises(ValueError, match="does not come before"):
        subtree_ends(np.array([-1, 2, 0], dtype=np.int32), "child first")

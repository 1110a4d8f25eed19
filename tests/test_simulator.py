"""Simulator behaviour: API checks, momentum and energy, max-gain stability, torque and joint limits.
Energies and momenta are measured with MuJoCo (mass matrix, subtree momenta) at our states."""

import mujoco
import numpy as np
import pytest
import torch

from conftest import CHARACTERS, random_state
from warp_regail import load_character
from warp_regail.sim.simulator import JOINT_LIMIT_TOLERANCE, Simulator

OURS = CHARACTERS[:2]  # the bundled humanoid and quadruped: every DOF has a servo


class Oracle:
    def __init__(self, character):
        self.model = mujoco.MjModel.from_xml_path(character.path)
        self.data = mujoco.MjData(self.model)

    def kinetic_energy(self, q, qd):
        self.data.qpos[:], self.data.qvel[:] = q, qd
        mujoco.mj_forward(self.model, self.data)
        mass = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, mass)
        return 0.5 * qd @ mass @ qd

    def momentum(self, q, qd):
        """World linear momentum and angular momentum about the centre of mass."""
        self.data.qpos[:], self.data.qvel[:] = q, qd
        mujoco.mj_forward(self.model, self.data)
        mujoco.mj_subtreeVel(self.model, self.data)
        return self.model.body_subtreemass[1] * self.data.subtree_linvel[1].copy(), self.data.subtree_angmom[1].copy()


def servo_energy(character):
    """Σ ½ kp_max (range)²: the most elastic energy the servos can hold with targets inside the limits."""
    span = character.dof_array("upper") - character.dof_array("lower")
    return float(np.sum(0.5 * character.dof_array("stiffness_max") * span**2))


def max_gain_drive(character, device, timestep, seconds, damping_scale, past_limits=0.0, envs=4, seed=0):
    """Floating, no gravity, every servo at kp_max and damping_scale·kd_max, targets redrawn each control
    step: uniform inside the limits, or `past_limits` rad beyond a random one of the two. Returns the
    final state, the largest kinetic energy, limit violation and |applied torque| / limit seen, and the
    fraction of control steps (per env) whose last substep had a servo past its torque limit."""
    simulator = Simulator(character, envs, device=device, timestep=timestep, substeps=round(1.0 / (30.0 * timestep)),
                          gravity=False)
    oracle = Oracle(character)
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    kp = np.tile(character.dof_array("stiffness_max"), (envs, 1))
    kd = damping_scale * np.tile(character.dof_array("damping_max"), (envs, 1))
    limit = character.dof_array("torque_limit")
    rng = np.random.default_rng(seed)
    energy = violation = torque = over = 0.0
    steps = round(30 * seconds)
    for step in range(steps):
        if past_limits > 0.0:
            target = np.where(rng.integers(0, 2, kp.shape) == 1, upper + past_limits, lower - past_limits)
        else:
            target = rng.uniform(lower, upper, kp.shape)
        simulator.set_targets(target, kp, kd)
        simulator.step()
        q, qd = simulator.q.cpu().numpy().astype(np.float64), simulator.qd.cpu().numpy().astype(np.float64)
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd)), f"NaN after {step + 1} control steps"
        violation = max(violation, float(np.max(np.maximum(lower - q[:, 7:], q[:, 7:] - upper))))
        ratio = np.abs(simulator.applied_torque.cpu().numpy()) / limit
        torque = max(torque, float(ratio.max()))
        over += float(np.mean(ratio.max(axis=1) > 1.0 + 1e-6)) / steps
        if step % 15 == 14:
            energy = max(energy, max(oracle.kinetic_energy(q[i], qd[i]) for i in range(envs)))
    return q, qd, energy, violation, torque, over


def test_state_shapes_are_checked(device):
    character = load_character(CHARACTERS[2])
    simulator = Simulator(character, 2, device=device)
    with pytest.raises(ValueError, match=r"q has shape \(2, 5\)"):
        simulator.set_state(np.zeros((2, 5)), np.zeros((2, character.nv)))
    with pytest.raises(ValueError, match="qd has shape"):
        simulator.set_state(np.tile(character.rest_q(), (2, 1)), np.zeros((3, character.nv)))
    with pytest.raises(ValueError, match="stiffness has shape"):
        simulator.set_targets(np.zeros((2, character.num_dofs)), np.zeros((2, 1)))


def test_torch_views_are_zero_copy_and_torch_input_works(device):
    character = load_character(CHARACTERS[2])
    q, qd = random_state(character, np.random.default_rng(0), 2)
    simulator = Simulator(character, 2, device=device)
    simulator.set_state(torch.tensor(q), torch.tensor(qd))
    assert np.allclose(simulator.q.cpu().numpy(), q, atol=1e-6)
    view = simulator.qd
    view[:, 6] = 1.5  # written through the view, read back from the Warp array
    if view.is_cuda:
        torch.cuda.synchronize()
    assert np.allclose(simulator.state.qd.numpy()[:, 6], 1.5)
    assert simulator.link_transform.shape == (2, character.num_links, 7)


def test_reset_envs_after_writing_through_the_views(device):
    """Envs reset through the views get fresh poses and no constraint warm start; the others keep theirs."""
    character = load_character(CHARACTERS[0])
    simulator = Simulator(character, 2, device=device, gravity=False)
    kp = np.tile(character.dof_array("stiffness_max"), (2, 1))
    simulator.set_targets(np.tile(character.dof_array("upper") + 1.0, (2, 1)), kp, 0.1 * kp)
    for _ in range(3):
        simulator.step()
    assert np.all(np.abs(simulator.row_impulse.numpy()).sum(axis=1) > 0)
    q, qd = random_state(character, np.random.default_rng(7), 1)
    reference = Simulator(character, 1, device=device)
    reference.set_state(q, qd)
    simulator.q[0] = torch.tensor(q[0], dtype=torch.float32, device=simulator.q.device)
    simulator.qd[0] = torch.tensor(qd[0], dtype=torch.float32, device=simulator.qd.device)
    if simulator.q.is_cuda:
        torch.cuda.synchronize()
    simulator.reset_envs(np.array([1, 0]))
    assert np.allclose(simulator.link_transform.cpu().numpy()[0], reference.link_transform.cpu().numpy()[0], atol=1e-5)
    impulse = simulator.row_impulse.numpy()
    assert not impulse[0].any() and impulse[1].any()


def test_control_step_equals_its_substeps(device):
    """step() (a CUDA graph after the first call on GPU) does what `substeps` substep() calls do."""
    character = load_character(CHARACTERS[0])
    q, qd = random_state(character, np.random.default_rng(1), 2)
    rng = np.random.default_rng(2)
    target = rng.uniform(character.dof_array("lower"), character.dof_array("upper"), (3, 2, character.num_dofs))
    gains = np.tile(character.dof_array("stiffness_max"), (2, 1)), np.tile(character.dof_array("damping_max"), (2, 1))
    stepped, substepped = Simulator(character, 2, device=device, substeps=4), Simulator(character, 2, device=device, substeps=4)
    for simulator in (stepped, substepped):
        simulator.set_state(q, qd)
    for t in target:
        stepped.set_targets(t, *gains)
        stepped.step()
        substepped.set_targets(t, *gains)
        for _ in range(4):
            substepped.substep()
    assert np.allclose(stepped.q.cpu().numpy(), substepped.q.cpu().numpy(), atol=1e-5)
    assert np.allclose(stepped.link_transform.cpu().numpy(), substepped.link_transform.cpu().numpy(), atol=1e-5)


def test_block_dim_changes_nothing_but_the_launch(device):
    """A control step with contacts gives the same state with 7-thread blocks (the envs' last block partly
    empty) as with the default; a block size outside CUDA's range is refused."""
    character = load_character(CHARACTERS[0])
    q, qd = random_state(character, np.random.default_rng(4), 9)
    q[:, 2] = 0.9
    rng = np.random.default_rng(5)
    target = rng.uniform(character.dof_array("lower"), character.dof_array("upper"), (9, character.num_dofs))
    gains = np.tile(character.dof_array("stiffness_max"), (9, 1)), np.tile(character.dof_array("damping_max"), (9, 1))
    results = []
    for block_dim in (None, 7):
        simulator = Simulator(character, 9, device=device, contacts=True, block_dim=block_dim)
        simulator.set_state(q, qd)
        simulator.set_targets(target, *gains)
        for _ in range(2):
            simulator.step()
        results.append(simulator.q.cpu().numpy())
    assert simulator.block_dim == 7
    assert np.all(np.isfinite(results[0])) and np.allclose(results[0], results[1], atol=1e-5)
    with pytest.raises(ValueError, match="block_dim must be in"):
        Simulator(character, 1, device=device, block_dim=2048)


def test_fixed_gains_use_half_of_max(device):
    character = load_character(CHARACTERS[0])
    q, qd = random_state(character, np.random.default_rng(3), 2)
    h = 1.0 / 240.0
    simulator = Simulator(character, 2, device=device, timestep=h, fixed_gains=True)
    simulator.set_state(q, qd)
    target = np.random.default_rng(4).uniform(character.dof_array("lower"), character.dof_array("upper"), (2, character.num_dofs))
    simulator.set_targets(target, np.zeros_like(target), np.zeros_like(target))  # ignored in this mode
    simulator.substep()
    kp, kd = 0.5 * character.dof_array("stiffness_max"), 0.5 * character.dof_array("damping_max")
    limit = character.dof_array("torque_limit")
    explicit = np.clip(kp * (target - q[:, 7:] - h * qd[:, 6:]) - kd * qd[:, 6:], -limit, limit)
    total = explicit - (h * kp + kd) * (simulator.velocity.numpy()[:, 6:] - qd[:, 6:])  # stable PD at the step's qd⁺
    rows = simulator.row_active.numpy()[:, character.num_dofs:simulator.num_dof_rows] != 0  # servos held at their limits
    applied = simulator.applied_torque.cpu().numpy()
    assert rows.any() and not rows.all()
    assert np.abs(applied - total)[~rows].max() <= 1e-3 * np.abs(total[~rows]).max()
    assert np.all(np.abs(applied) <= limit * (1.0 + 1e-5))


@pytest.mark.parametrize("name", OURS)
def test_momentum_is_conserved_under_servo_drive(name, device):
    """Servos and joint limits are internal: floating without gravity, momentum stays zero; with gravity
    the linear momentum grows by m·g·t and the angular momentum about the COM stays zero."""
    character = load_character(name)
    oracle = Oracle(character)
    for gravity in (False, True):
        simulator = Simulator(character, 2, device=device, gravity=gravity)
        rng = np.random.default_rng(5)
        kp = np.tile(character.dof_array("stiffness_max"), (2, 1))
        for _ in range(15):
            target = rng.uniform(character.dof_array("lower"), character.dof_array("upper"), kp.shape)
            simulator.set_targets(target, kp, 0.0 * kp)
            simulator.step()
        q, qd = simulator.q.cpu().numpy().astype(np.float64), simulator.qd.cpu().numpy().astype(np.float64)
        expected = character.total_mass * character.gravity * 0.5 if gravity else np.zeros(3)
        for i in range(2):
            linear, angular = oracle.momentum(q[i], qd[i])
            assert np.abs(linear - expected).max() <= 1e-2
            assert np.abs(angular).max() <= 1e-2


def test_pulling_a_hand_adds_force_times_time(device):
    """The paper's pull (Figure 4): a constant world force on one hand of a floating character changes its
    linear momentum by F·t, whatever the servos do."""
    character = load_character("humanoid")
    oracle = Oracle(character)
    simulator = Simulator(character, 1, device=device, gravity=False)
    kp, kd = character.dof_array("stiffness_max")[None], character.dof_array("damping_max")[None]
    simulator.set_targets(np.zeros((1, character.num_dofs)), 0.5 * kp, 0.5 * kd)
    force = np.zeros((1, character.num_links, 3))
    force[0, character.link_index("right_hand")] = [-150.0, 0.0, 40.0]
    simulator.set_external_wrench(force)
    for _ in range(15):
        simulator.step()
    q, qd = simulator.q.cpu().numpy().astype(np.float64), simulator.qd.cpu().numpy().astype(np.float64)
    linear, _ = oracle.momentum(q[0], qd[0])
    expected = force[0].sum(axis=0) * 0.5
    assert np.abs(linear - expected).max() <= 0.01 * np.linalg.norm(expected)


@pytest.mark.parametrize("name", OURS)
def test_kinetic_energy_drift_without_servos(name, device):
    """No servos, gravity, damping or limits: kinetic energy drifts < 1% over 10 s at h = 1/240 s, from a
    random pose with moderate rates (σ = 0.4 rad/s per coordinate; at 0.5 the humanoid reaches ~1.1%)."""
    character = load_character(name)
    assert not character.dof_array("damping").any()
    oracle = Oracle(character)
    q, qd = random_state(character, np.random.default_rng(6), 2)
    qd *= 0.4
    qd[:, 0:3] = 0.0  # no bulk translation to dilute the relative drift
    simulator = Simulator(character, 2, device=device, timestep=1.0 / 240.0, substeps=240, gravity=False, joint_limits=False)
    simulator.set_state(q, qd)
    start = [oracle.kinetic_energy(q[i], qd[i]) for i in range(2)]
    for _ in range(10):
        simulator.step()
    q, qd = simulator.q.cpu().numpy().astype(np.float64), simulator.qd.cpu().numpy().astype(np.float64)
    for i in range(2):
        assert abs(oracle.kinetic_energy(q[i], qd[i]) / start[i] - 1.0) < 0.01


def check_stability(name, device, timestep, damping_scale, seconds):
    character = load_character(name)
    _, _, energy, _, torque, over = max_gain_drive(character, device, timestep, seconds, damping_scale)
    assert energy < servo_energy(character)
    if damping_scale > 0.0:
        assert torque <= 1.0 + 1e-6
    else:  # undamped, limbs spin at ~100 rad/s: near gimbal lock some servos must stay in G (servo_limits.servo_rows)
        assert over <= 0.03


@pytest.mark.parametrize("name", OURS)
@pytest.mark.parametrize("timestep", [1.0 / 240.0, 1.0 / 120.0])
@pytest.mark.parametrize("damping_scale", [1.0, 0.0])
def test_max_gain_stability_short(name, device, timestep, damping_scale):
    check_stability(name, device, timestep, damping_scale, seconds=2.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", OURS)
@pytest.mark.parametrize("timestep", [1.0 / 240.0, 1.0 / 120.0])
@pytest.mark.parametrize("damping_scale", [1.0, 0.0])
def test_max_gain_stability_60s(name, device, timestep, damping_scale):
    check_stability(name, device, timestep, damping_scale, seconds=60.0)


@pytest.mark.parametrize("name", OURS)
@pytest.mark.parametrize("timestep", [1.0 / 240.0, 1.0 / 120.0])
def test_joint_limits_hold_against_max_gain_drive_past_them(name, device, timestep):
    """Targets 1 rad past a limit at kp_max and kd_max: violations stay within the documented tolerance,
    while without the limit rows the same drive goes far past."""
    character = load_character(name)
    _, _, _, violation, torque, _ = max_gain_drive(character, device, timestep, 2.0, 1.0, past_limits=1.0)
    assert violation <= JOINT_LIMIT_TOLERANCE
    assert torque <= 1.0 + 1e-6
    free = Simulator(character, 1, device=device, timestep=timestep, gravity=False, joint_limits=False)
    kp = character.dof_array("stiffness_max")[None]
    free.set_targets(character.dof_array("upper")[None] + 1.0, kp, character.dof_array("damping_max")[None])
    for _ in range(30):
        free.step()
    assert np.max(free.q.cpu().numpy()[0, 7:] - character.dof_array("upper")) > 10 * JOINT_LIMIT_TOLERANCE


@pytest.mark.parametrize("name", OURS)
def test_total_servo_torque_holds_its_limit_under_impacts(name, device):
    """Stress-like drive (targets redrawn each control step, gains 0, uniform or max) of a character dropped
    on the ground: the servo torque each DOF took over each substep, recovered from the equation of motion
    of the step as H Δ/h + C + θ D Δ + d qd⁺ − Jᵀλ/h (Δ = qd⁺ − qd, λ the limit and contact impulses), never
    passes its limit by 1 %, and applied_torque reports it. (Before servo rows: 6.9× on the humanoid.)"""
    character = load_character(name)
    assert not character.dof_array("spring_stiffness").any()  # no passive spring torque to take out
    envs, rng = 4, np.random.default_rng(21)
    sim = Simulator(character, envs, device, contacts=True)
    q = np.tile(character.rest_q(), (envs, 1))
    q[:, 2] += 0.3  # dropped: impacts on landing
    sim.set_state(q, np.zeros((envs, character.nv)))
    lower, upper = character.dof_array("lower"), character.dof_array("upper")
    limit, passive = character.dof_array("torque_limit"), character.dof_array("damping")
    kp_max, kd_max = character.dof_array("stiffness_max"), character.dof_array("damping_max")
    nv, dofs, rows, h, theta = character.nv, character.num_dofs, sim.num_dof_rows, sim.timestep, sim.implicit_coriolis
    worst = reported = impulse_seen = 0.0
    for step in range(12):
        shape = (envs, character.num_dofs)
        pick = rng.integers(0, 3, shape)
        scale = np.where(pick == 0, 0.0, np.where(pick == 1, rng.uniform(0.0, 1.0, shape), 1.0))
        sim.set_targets(rng.uniform(lower, upper, shape), scale * kp_max, scale * kd_max)
        for _ in range(sim.substeps):
            before = sim.state.qd.numpy().astype(np.float64)
            sim.substep()
            after = sim.velocity.numpy().astype(np.float64)[:, :nv]
            change = after - before
            H, D = sim.state.mass_matrix.numpy().astype(np.float64), sim.state.bias_velocity_derivative.numpy().astype(np.float64)
            bias, impulse = sim.state.bias_force.numpy().astype(np.float64), sim.row_impulse.numpy().astype(np.float64)
            side, jacobian = sim.limit_side.numpy(), sim.row_jacobian.numpy().astype(np.float64)[:, :, :nv]
            active = sim.row_active.numpy() != 0
            applied = sim.applied_torque.cpu().numpy().astype(np.float64)
            for env in range(envs):
                constraint = jacobian[env].T @ np.where(active[env, rows:], impulse[env, rows:], 0.0)
                constraint[6:6 + dofs] += np.where(active[env, :dofs], side[env] * impulse[env, :dofs], 0.0)  # servo rows are the servo's
                force = H[env] @ change[env] / h + bias[env] + theta * D[env] @ change[env] - constraint / h
                servo = force[6:] + passive * after[env, 6:]
                worst = max(worst, float(np.max(np.abs(servo) / limit)))
                reported = max(reported, float(np.max(np.abs(applied[env] - servo) / limit)))
            impulse_seen = max(impulse_seen, float(np.abs(impulse[:, rows:]).max()))
    assert impulse_seen > 1.0  # the test means something: the landing and the drive press limbs into the ground
    assert worst <= 1.01
    assert reported <= 0.01

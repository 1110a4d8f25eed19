"""The block PGS (a block of threads per env sharing each row's residual updates) against the thread PGS: the same
bits on the CPU (the lanes as fibers), on random problems and in the simulator; on CUDA within float rounding (two
kernels, which NVRTC may contract into FMAs differently)."""

import numpy as np
import pytest
import warp as wp

from conftest import cpu_block_lanes, launch_pgs
from warp_regail import load_character
from warp_regail.kernels import constraints
from warp_regail.sim.projectiles import throw_at
from warp_regail.sim.simulator import Simulator
from warp_regail.tools.stress import lift_clear_of_ground

DOFS, SLOTS = 30, 60  # random problems: limit rows 0..29, servo rows 30..59, then 60 contacts of three rows
CAPACITY = 2 * DOFS + 3 * SLOTS  # 240 rows, more than the lanes
MIXES = [(0, 0, 1), (4, 4, 4), (10, 11, 13), (20, 30, 50), (3, 0, 0), (0, 20, 0), (2, 2, 3)]  # limit, servo, contact per env
H, FRICTION = 1.0 / 240.0, 0.8


def random_problem(rng):
    """One env per mix, of 3, 24, 60, 200, 3, 20 and 13 rows: the gathered rows in the order gather_rows leaves
    them, a random Delassus matrix, positive definite but not symmetric (as G's is: a skew part, so that a
    transposed index would show), penetrating normals, warm starts in their bounds; the last env's rows did not
    change (its solve must not run)."""
    envs = len(MIXES)
    index, count = np.zeros((envs, CAPACITY), np.int32), np.zeros(envs, np.int32)
    bias, delassus = np.zeros((envs, CAPACITY), np.float32), np.zeros((envs, CAPACITY * CAPACITY), np.float32)
    warm = np.zeros((envs, CAPACITY), np.float32)
    for env, (limits, servos, contacts) in enumerate(MIXES):
        rows = sorted(rng.choice(DOFS, limits, replace=False)) + sorted(DOFS + rng.choice(DOFS, servos, replace=False))
        rows += [2 * DOFS + 3 * slot + k for slot in sorted(rng.choice(SLOTS, contacts, replace=False)) for k in range(3)]
        n = len(rows)
        jacobian = rng.normal(size=(n, n + 8))
        skew = rng.normal(scale=0.05, size=(n, n))
        matrix = jacobian @ jacobian.T / (n + 8) + 0.05 * np.eye(n) + skew - skew.T
        delassus[env, :n * n] = matrix.T.ravel()  # packed by columns
        index[env, :n], count[env] = rows, n
        for a, r in enumerate(rows):
            normal = r >= 2 * DOFS and (r - 2 * DOFS) % 3 == 0
            bias[env, a] = -abs(rng.normal()) if normal else rng.normal()
            warm[env, r] = rng.uniform(0.0, 0.5) if r < DOFS or normal else rng.uniform(-0.2, 0.2)
    changed = np.ones(envs, np.int32)
    changed[-1] = 0
    arrays = [wp.array(index, dtype=int), wp.array(count, dtype=int), wp.array(bias, dtype=float),
              wp.array(rng.uniform(0.9, 0.99, (envs, CAPACITY)).astype(np.float32), dtype=float), wp.array(delassus, dtype=float)]
    solver = [wp.array(rng.uniform(1.0, 50.0, (envs, DOFS)).astype(np.float32), dtype=float),
              wp.array(rng.uniform(50.0, 300.0, DOFS).astype(np.float32), dtype=float), H, wp.array(changed, dtype=int)]
    return arrays, solver, warm


def solve(pgs, problem, iterations, device, block_dim=None):
    arrays, solver, warm = problem
    impulse = wp.array(warm, dtype=float, device=device)
    inputs = [wp.clone(a, device=device) for a in arrays] + [iterations, 2 * DOFS, FRICTION]
    inputs += [wp.clone(solver[0], device=device), wp.clone(solver[1], device=device), solver[2],
               wp.clone(solver[3], device=device), wp.zeros(warm.shape, dtype=float, device=device),
               wp.zeros(warm.shape, dtype=float, device=device)]
    launch_pgs(pgs, inputs, [impulse], device, block_dim)
    return impulse.numpy()


@pytest.mark.parametrize("block_dim", [1, constraints.PGS_LANES])
@pytest.mark.parametrize("iterations", [20, 200])
def test_block_pgs_solves_random_problems_as_the_thread_pgs(device, block_dim, iterations):
    """Limit, servo and contact rows in blocks of 3 to 200 rows, warm-started, at the default sweep count and at
    one where every env stops early: the same impulses (on CUDA within 1e-5 of each env's largest), the env
    without a solve left at its warm start."""
    for seed in range(3):
        problem = random_problem(np.random.default_rng(seed))
        thread = solve("thread", problem, iterations, device)
        block = solve("block", problem, iterations, device, block_dim)
        warm = problem[2]
        for env in range(len(MIXES) - 1):
            assert np.abs(thread[env] - warm[env]).max() > 1e-2  # the solve moved the impulses
            if device == "cpu":
                assert np.array_equal(block[env], thread[env])
            else:
                assert np.abs(block[env] - thread[env]).max() <= 1e-5 * np.abs(thread[env]).max()
        assert np.array_equal(block[-1], warm[-1]) and np.array_equal(thread[-1], warm[-1])


@pytest.mark.parametrize("pgs", ["thread", "block"])
def test_pgs_meets_the_limit_rows_complementarity(device, pgs):
    """Either PGS's impulses after 200 sweeps, against A as numpy has it (not symmetric, so a transposed read
    would miss): on every limit row of the envs of up to 60 rows, λ ≥ 0, u = b + A λ + R λ ≥ 0 and λ u = 0 within
    1e-4 of the largest |u| (× the largest |λ|)."""
    for seed in range(3):
        problem = random_problem(np.random.default_rng(seed))
        impulse = solve(pgs, problem, 200, device)
        index, count, bias, impedance, delassus = (array.numpy() for array in problem[0])
        for env in range(len(MIXES) - 1):
            n, rows = count[env], index[env, :count[env]]
            if n > 60 or not np.any(rows < DOFS):
                continue
            A = delassus[env, :n * n].reshape(n, n).T.astype(np.float64)  # packed by columns
            lam = impulse[env, rows].astype(np.float64)
            u = bias[env, :n] + A @ lam + (1.0 - impedance[env, rows]) / impedance[env, rows] * np.diag(A) * lam
            limit, scale = rows < DOFS, np.abs(u).max()
            assert lam[limit].min() >= 0.0 and u[limit].min() >= -1e-4 * scale
            assert np.abs(lam[limit] * u[limit]).max() <= 1e-4 * scale * np.abs(lam).max()


@pytest.mark.parametrize("cubes", [0, 1])
def test_block_pgs_steps_the_simulator_as_the_thread_pgs(device, cubes):
    """Humanoids standing on the ground at half gains (and with a cube thrown at the torso, which reaches it
    within them): three control steps with pgs "block" (its lanes run on CPU as fibers) give the q and qd of
    "thread", bit for bit; on CUDA q within 1e-4 and qd within 1e-3 of their largest (a 1e-6 rad/s change of the
    start moves qd by 2e-4 within five steps: contacts and the solve's early stop amplify float rounding)."""
    character = load_character("humanoid")
    envs, rng = 4, np.random.default_rng(0)
    q = np.tile(character.rest_q(), (envs, 1))
    q[:, 7:] += rng.uniform(-0.1, 0.1, (envs, character.num_dofs))
    target = q[:, 7:] + rng.uniform(-0.3, 0.3, (envs, character.num_dofs))
    gains = [0.5 * np.tile(character.dof_array(name), (envs, 1)) for name in ("stiffness_max", "damping_max")]
    states = []
    for pgs in ("thread", "block"):
        with cpu_block_lanes(constraints.PGS_LANES):  # block_dim 1 on CPU: only the PGS runs as lanes
            sim = Simulator(character, envs, device, contacts=True, projectiles=cubes, pgs=pgs,
                            block_dim=1 if device == "cpu" else None)
        lift_clear_of_ground(sim, q.copy(), -0.005)
        if cubes:
            throw_at(sim, link=1, heading=1.0, elevation=0.2, distance=0.6, speed=6.0, size=0.2, mass=3.0)
        sim.set_targets(target, *gains)
        sim.clear_deepest()
        for _ in range(3):
            sim.step()
        assert sim.contact_count.numpy().min() > 0
        assert not cubes or float(sim.deepest_contact_distance("projectile").min(dim=1).values.max()) < sim.contact_margin  # each cube hit
        states.append([sim.q.cpu().numpy(), sim.qd.cpu().numpy()])
    for (thread, block), tolerance in zip(zip(*states), (1e-4, 1e-3)):
        assert np.all(np.isfinite(block))
        if device == "cpu":
            assert np.array_equal(block, thread)
        else:
            assert np.abs(block - thread).max() <= tolerance * np.abs(thread).max()


def test_pgs_variant_is_checked(device):
    with pytest.raises(ValueError, match="pgs must be one of"):
        Simulator("humanoid", 1, device, pgs="warp")

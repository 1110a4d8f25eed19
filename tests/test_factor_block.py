"""The step matrix's LU with a block of lanes per env (implicit_factor_solve.block, the CUDA pipeline's with the block
PGS) against a thread per env and against numpy: the same bits, and qd + h G⁻¹ rhs."""

import numpy as np
import pytest
import warp as wp

from conftest import cpu_block_lanes
from warp_regail import load_character
from warp_regail.kernels import dynamics
from warp_regail.sim.model import Model

H = 1.0 / 120.0


def tree_problem(character, envs, rng):
    """Per env a random unsymmetric G with the tree's sparsity (a DOF with its ancestors only), made diagonally
    dominant so that the LU without pivoting is well posed, a right-hand side and a velocity."""
    model = Model.from_character(character, envs, "cpu")
    parent, nv = model.dof_parent.numpy(), character.nv
    structure = np.eye(nv, dtype=bool)
    for i in range(nv):
        j = parent[i]
        while j >= 0:
            structure[i, j] = structure[j, i] = True
            j = parent[j]
    G = np.where(structure, rng.normal(size=(envs, nv, nv)), 0.0)
    G[:, np.arange(nv), np.arange(nv)] = np.abs(G).sum(axis=2) + 1.0
    return model, structure, G.astype(np.float32), rng.normal(size=(envs, nv)).astype(np.float32), rng.normal(size=(envs, nv)).astype(np.float32)


def factor_solve(model, G, rhs, qd, block_dim):
    factor = wp.array(G, dtype=float, device="cpu")
    velocity = wp.array(rhs[..., None], dtype=float, device="cpu")
    inputs = [model.dof_parent, model.dof_path, model.dof_depth, wp.array(qd, dtype=float, device="cpu"), H, factor, velocity]
    if block_dim is None:
        wp.launch(dynamics.implicit_factor_solve, dim=G.shape[0], inputs=inputs, device="cpu")
    else:
        with cpu_block_lanes(block_dim):
            wp.launch_tiled(dynamics.implicit_factor_solve.block, dim=G.shape[0], inputs=inputs, device="cpu",
                            block_dim=block_dim)
    return factor.numpy(), velocity.numpy()[..., 0]


@pytest.mark.parametrize("name", ["humanoid", "quadruped"])
def test_block_factor_is_the_thread_factor_bit_for_bit_and_solves_the_step(name):
    character = load_character(name)
    model, structure, G, rhs, qd = tree_problem(character, 3, np.random.default_rng(7))
    factor, velocity = factor_solve(model, G, rhs, qd, None)
    for block_dim in (1, 5, 32):  # 5: lanes that do not divide the ancestor pairs evenly
        block_factor, block_velocity = factor_solve(model, G, rhs, qd, block_dim)
        assert np.array_equal(block_factor[:, structure], factor[:, structure])
        assert np.array_equal(block_velocity, velocity)
    expected = qd + H * np.linalg.solve(G.astype(np.float64), rhs.astype(np.float64)[..., None])[..., 0]
    np.testing.assert_allclose(velocity, expected, rtol=1e-4, atol=1e-5 * np.abs(expected).max())


def test_dof_paths_list_each_dofs_ancestors_parent_first():
    model = Model.from_character(load_character("humanoid"), 1, "cpu")
    parent, path, depth = model.dof_parent.numpy(), model.dof_path.numpy(), model.dof_depth.numpy()
    for k in range(len(parent)):
        chain, j = [], parent[k]
        while j >= 0:
            chain.append(j)
            j = parent[j]
        assert depth[k] == len(chain) and list(path[k, :depth[k]]) == chain and np.all(path[k, depth[k]:] == -1)


def servo_rows(model, inputs, rows, block_dim):
    """servo_limits.servo_rows (block_dim None) or its .block on copies of `inputs` and `rows`: the rows'
    state after the first pass and the count of servos it left out of G."""
    from warp_regail.kernels import servo_limits

    copy = lambda values: [wp.clone(v) if isinstance(v, wp.array) else v for v in values]
    inputs, rows = copy(inputs), copy(rows)
    if block_dim is None:
        wp.launch(servo_limits.servo_rows, dim=inputs[0].shape[0], inputs=inputs + rows, device="cpu")
    else:
        with cpu_block_lanes(block_dim):
            wp.launch_tiled(servo_limits.servo_rows.block, dim=inputs[0].shape[0], inputs=inputs + rows, device="cpu",
                            block_dim=block_dim)
    return [r.numpy() for r in rows]


def test_block_servo_rows_are_the_thread_ones_bit_for_bit_also_where_servos_return_to_g():
    """Random drives past the servo band and a Coriolis derivative large enough to take some DOFs below their
    armature once their servos are out of G: the first pass's rows, warm starts and flags are the same bits with 1,
    5 and 32 lanes as with a thread per env, and in some envs servos went back to G while others kept them all."""
    character = load_character("humanoid")
    envs, rng = 6, np.random.default_rng(3)
    model, structure, G, _, qd = tree_problem(character, envs, rng)
    nv, dofs = character.nv, character.num_dofs
    mass = np.einsum("eij,ekj->eik", G, G) / nv * structure + np.eye(nv)  # symmetric, dominant, on the tree's entries
    coriolis = np.where(structure, rng.normal(size=(envs, nv, nv)), 0.0) * np.linspace(0.0, 400.0, envs)[:, None, None]
    limit = model.dof_torque_limit.numpy()
    torque = rng.choice([-2.0, 2.0], (envs, dofs)) * limit  # past the band: every servo gets a row
    array = lambda values, dtype=float: wp.array(np.asarray(values, np.float32 if dtype is float else np.int32), dtype=dtype,
                                                 device="cpu")
    inputs = [array(qd), array(qd), 0, 1, array(torque), array(rng.uniform(10.0, 60.0, (envs, dofs))), model.dof_torque_limit,
              model.dof_armature, model.dof_parent, model.dof_path, model.dof_depth, array(mass), array(coriolis),
              array(np.full((envs, nv), 0.01)), 0.5 * H, H, wp.zeros((envs, nv, nv), dtype=float, device="cpu"),
              wp.zeros(envs, dtype=int, device="cpu")]
    rows = [wp.zeros((envs, 2 * dofs), dtype=int, device="cpu")] + [wp.zeros((envs, 2 * dofs), dtype=float, device="cpu")
                                                                      for _ in range(3)]
    rows += [wp.zeros(envs, dtype=int, device="cpu"), wp.zeros(envs, dtype=int, device="cpu")]
    expected = servo_rows(model, inputs, rows, None)
    for block_dim in (1, 5, 32):
        for got, want in zip(servo_rows(model, inputs, rows, block_dim), expected):
            assert np.array_equal(got, want)
    kept = expected[0][:, dofs:].sum(axis=1)
    assert kept[0] == dofs and kept.min() < dofs  # without a Coriolis term all stay out of G; with a large one some go back

import numpy as np
import pytest

from conftest import CHARACTERS, FEATURES, random_state
from oracle import MujocoOracle, quat_distance
from warp_regail import load_character
from warp_regail.assets.kinematics import evaluate as numpy_kinematics
from warp_regail.sim.kinematics import evaluate


def assert_kinematics_match_mujoco(ours, character, q, qd, tolerance):
    oracle = MujocoOracle(character.path)
    for i in range(len(q)):
        oracle.set_state(q[i], qd[i])
        pos, quat = oracle.link_poses()
        linear, angular = oracle.link_velocities()
        assert np.abs(ours["link_pos"][i] - pos).max() <= tolerance
        assert quat_distance(ours["link_quat"][i], quat).max() <= max(tolerance, 1e-7)
        assert np.abs(ours["link_linear_velocity"][i] - linear).max() <= tolerance * max(1.0, np.abs(linear).max())
        assert np.abs(ours["link_angular_velocity"][i] - angular).max() <= tolerance * max(1.0, np.abs(angular).max())


@pytest.mark.parametrize("name", CHARACTERS + [FEATURES])
def test_forward_kinematics_matches_mujoco(name, device):
    character = load_character(name)
    q, qd = random_state(character, np.random.default_rng(0), 16)
    assert_kinematics_match_mujoco(evaluate(character, q, qd, device=device), character, q, qd, 1e-5)


def test_link_velocities_are_derivatives_of_forward_kinematics(device):
    """Finite differences of FK along qd agree with the velocity kernel (independent of MuJoCo)."""
    character = load_character(CHARACTERS[2])
    q, qd = random_state(character, np.random.default_rng(1), 4)
    h = 1e-3
    # Step q along qd, MuJoCo-style: body-frame angular velocity for the root quaternion.
    import mujoco
    model = MujocoOracle(character.path).model
    q_plus, q_minus = q.copy(), q.copy()
    for i in range(len(q)):
        mujoco.mj_integratePos(model, q_plus[i], qd[i], h)
        mujoco.mj_integratePos(model, q_minus[i], qd[i], -h)
    ours = evaluate(character, q, qd, device=device)
    plus, minus = evaluate(character, q_plus, device=device), evaluate(character, q_minus, device=device)
    finite = (plus["link_pos"] - minus["link_pos"]) / (2 * h)
    assert np.abs(finite - ours["link_linear_velocity"]).max() < 2e-2


@pytest.mark.parametrize("name", CHARACTERS + [FEATURES])
def test_numpy_kinematics_of_assets_match_mujoco(name):
    """assets.kinematics (numpy, float64; clip checks and USD export use it) against MuJoCo, as the kernels are."""
    character = load_character(name)
    q, qd = random_state(character, np.random.default_rng(2), 16)
    assert_kinematics_match_mujoco(numpy_kinematics(character, q, qd), character, q, qd, 1e-9)

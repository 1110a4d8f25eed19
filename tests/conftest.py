import os

import numpy as np
import pytest
import warp as wp

wp.config.log_level = wp.LOG_WARNING
wp.init()

HERE = os.path.dirname(__file__)
DATA = os.path.join(HERE, "data")
DEEPMIMIC = os.path.join(DATA, "deepmimic")


def shared_data(name):
    """A third-party test file vendored under tests/data/deepmimic (DeepMimic's walk and character, MIT)."""
    path = os.path.join(DEEPMIMIC, name)
    assert os.path.exists(path), f"{path}: vendored test data is missing"
    return path


DEVICES = ["cpu"] + (["cuda"] if wp.is_cuda_available() else [])
CHARACTERS = ["humanoid", "quadruped", os.path.join(DATA, "thirdparty_humanoid.xml")]
FEATURES = os.path.join(DATA, "byoc_features.xml")  # one file with each feature of the bring-your-own-character subset


@pytest.fixture(params=DEVICES)
def device(request):
    return request.param


def random_state(character, rng, count):
    """Random non-zero states: angles inside the limits, random root pose and velocities."""
    from warp_regail.tools.validate import random_states

    return random_states(character, rng, count)


def kinematic_state(character, q, qd, device):
    """Model and State of len(q) envs at (q, qd), with poses and velocities evaluated."""
    from warp_regail.sim.kinematics import forward_kinematics, link_velocities
    from warp_regail.sim.model import Model, State

    model = Model.from_character(character, len(q), device)
    state = State.zeros(model)
    state.q.assign(np.asarray(q, dtype=np.float32))
    state.qd.assign(np.asarray(qd, dtype=np.float32))
    forward_kinematics(model, state)
    link_velocities(model, state)
    return model, state

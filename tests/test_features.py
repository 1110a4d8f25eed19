"""Φ, goal deviations and rewards against float64 references built from MuJoCo's state."""

import numpy as np
import pytest

from conftest import CHARACTERS, kinematic_state, random_state
from oracle import MujocoOracle
from warp_regail import load_character
from warp_regail.task.features import Features, ObservationConfig
from warp_regail.sim.model import Model

NUM = 8


def features_for(character, q, qd, goals, device, config=None, up=(0, 0, 1), speed_error_scale=0.0):
    model, state = kinematic_state(character, q, qd, device)
    features = Features(model, config, up=up, speed_error_scale=speed_error_scale)
    for name, values in goals.items():
        getattr(features.goals, name).assign(values.astype(np.float32))
    features.compute(state)
    return features


def random_goals(rng, n):
    angle = rng.uniform(-np.pi, np.pi, n)
    facing = rng.uniform(-np.pi, np.pi, n)
    gaze = rng.normal(size=(n, 3))
    return {
        "velocity": np.stack([np.cos(angle), np.sin(angle), 0 * angle], 1) * rng.uniform(0.2, 2.0, (n, 1)),
        "facing": np.stack([np.cos(facing), np.sin(facing), 0 * facing], 1),
        "gaze": gaze / np.linalg.norm(gaze, axis=1, keepdims=True),
        "hand": rng.uniform(-0.5, 0.5, (n, 3)),
    }


def rotate_about_up(q, qd, goals, angle, shift):
    """The same situation turned by `angle` about world z and moved by `shift`."""
    c, s = np.cos(angle), np.sin(angle)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    turn = np.array([np.cos(angle / 2), 0, 0, np.sin(angle / 2)])
    q2, qd2 = q.copy(), qd.copy()
    q2[:, 0:3] = q[:, 0:3] @ rz.T + shift
    w1, x1, y1, z1 = turn
    w2, x2, y2, z2 = q[:, 3:7].T
    q2[:, 3:7] = np.stack([w1 * w2 - z1 * z2, w1 * x2 - z1 * y2, w1 * y2 + z1 * x2, w1 * z2 + z1 * w2], 1)
    qd2[:, 0:3] = qd[:, 0:3] @ rz.T  # world linear velocity turns; body-frame angular velocity does not
    goals2 = {k: (v @ rz.T if k != "hand" else v.copy()) for k, v in goals.items()}
    return q2, qd2, goals2


@pytest.mark.parametrize("name", CHARACTERS)
@pytest.mark.parametrize("pose_frame", ["parent", "root"])
def test_invariance_rotation_about_up_and_translation(name, pose_frame, device):
    character = load_character(name)
    rng = np.random.default_rng(3)
    q, qd = random_state(character, rng, NUM)
    goals = random_goals(rng, NUM)
    config = ObservationConfig(pose_frame=pose_frame)
    base = features_for(character, q, qd, goals, device, config)
    q2, qd2, goals2 = rotate_about_up(q, qd, goals, 2.1, np.array([3.0, -7.0, 0.4]))
    turned = features_for(character, q2, qd2, goals2, device, config)
    for consumer in ("policy", "discriminator"):
        a, b = base.torch(consumer).cpu().numpy(), turned.torch(consumer).cpu().numpy()
        # Heights above the ground (the root-frame baseline's root height, the terrain ray) move with a vertical shift.
        absolute = {f"{character.links[0].name}.position.z", "ray.distance"}
        columns = [i for i, n in enumerate(base.columns[consumer]) if n not in absolute]
        a, b = a[:, columns], b[:, columns]
        assert np.abs(a - b).max() <= 1e-5 * max(1.0, np.abs(a).max())


@pytest.mark.parametrize("name", CHARACTERS)
def test_invariance_tilted_gravity_changes_only_up_projections(name, device):
    character = load_character(name)
    rng = np.random.default_rng(4)
    q, qd = random_state(character, rng, NUM)
    goals = random_goals(rng, NUM)
    slope = np.radians(15.0)
    flat = features_for(character, q, qd, goals, device)
    tilted = features_for(character, q, qd, goals, device, up=(np.sin(slope), 0.0, np.cos(slope)))
    names = flat.columns["bank"][: flat.pose.shape[1]]
    a, b = flat.pose.numpy(), tilted.pose.numpy()
    root = character.links[0].name
    relative = [i for i, n in enumerate(names) if not n.endswith(".up") and not n.startswith(root + ".")]
    projections = [i for i, n in enumerate(names) if n.endswith(".up")]
    assert np.abs(a[:, relative] - b[:, relative]).max() <= 1e-5
    assert np.abs(a[:, projections] - b[:, projections]).max() > 1e-2


@pytest.mark.parametrize("name", CHARACTERS)
def test_relative_velocity_and_pose_match_mujoco_reference(name, device):
    """Φ from our kernels vs a float64 reference from MuJoCo's body frames and COM velocities."""
    character = load_character(name)
    oracle = MujocoOracle(character.path)
    q, qd = random_state(character, np.random.default_rng(5), NUM)
    features = features_for(character, q, qd, random_goals(np.random.default_rng(6), NUM), device)
    pose = features.pose.numpy().reshape(NUM, character.num_links, 12)
    import mujoco

    velocity = np.zeros(6)
    for i in range(NUM):
        oracle.set_state(q[i], qd[i])
        rotation = oracle.data.xmat[1:].reshape(-1, 3, 3)
        com_velocity = []
        for body in range(1, oracle.model.nbody):
            mujoco.mj_objectVelocity(oracle.model, oracle.data, mujoco.mjtObj.mjOBJ_BODY, body, velocity, 0)
            com_velocity.append(velocity[3:].copy())
        com_velocity = np.array(com_velocity)
        for link in range(1, character.num_links):
            parent = character.links[link].parent
            relative = rotation[parent].T @ rotation[link]
            relative_velocity = com_velocity[link] - com_velocity[parent]
            expected = np.concatenate([relative[:, 0], relative[:, 2], rotation[parent].T @ relative_velocity,
                                       [rotation[link][2, 0], rotation[link][2, 2], relative_velocity[2]]])
            assert np.abs(pose[i, link] - expected).max() <= 1e-5 * max(1.0, np.abs(expected).max())


def heading(rotation):
    forward = rotation[:, 0].copy()
    forward[2] = 0.0
    forward /= np.linalg.norm(forward)
    return np.stack([forward, np.cross([0, 0, 1.0], forward), [0, 0, 1.0]], 1)


def speed_reward(velocity, target, speed_error_scale):
    """r_v in numpy: eq. 2 clamped (scale 0), or ASE's heading reward exp(−k (error² + 0.1 sideways²))."""
    if np.dot(target, target) <= 1e-6:
        return 1.0 - min(np.linalg.norm(velocity), 1.0)
    if speed_error_scale == 0.0:
        return np.clip(np.dot(velocity, target) / np.dot(target, target), 0.0, 1.0)
    direction = target / np.linalg.norm(target)
    along = np.dot(velocity, direction)
    sideways = velocity - along * direction
    error = np.linalg.norm(target) - along
    return np.exp(-speed_error_scale * (error ** 2 + 0.1 * np.dot(sideways, sideways))) if along > 0 else 0.0


@pytest.mark.parametrize("name", CHARACTERS)
@pytest.mark.parametrize("speed_error_scale", [0.0, 2.0])
def test_goal_deviation_and_rewards_match_numpy_reference(name, speed_error_scale, device):
    character = load_character(name)
    oracle = MujocoOracle(character.path)
    rng = np.random.default_rng(7)
    q, qd = random_state(character, rng, NUM)
    goals = random_goals(rng, NUM)
    goals["velocity"][0] = 0.0  # eq. 2 at a zero velocity goal
    features = features_for(character, q, qd, goals, device, speed_error_scale=speed_error_scale)
    previous_hand = rng.normal(size=(NUM, 3)).astype(np.float32)
    previous_target = rng.normal(size=(NUM, 3)).astype(np.float32)
    features.previous_hand.assign(previous_hand)
    features.previous_target.assign(previous_target)
    features.first_step.zero_()
    features.compute_rewards()
    deviation, rewards = features.deviation.numpy(), features.rewards.numpy()
    hand = character.hands[0] if character.hands else -1
    for i in range(NUM):
        oracle.set_state(q[i], qd[i])
        xpos, xmat = oracle.data.xpos[1:], oracle.data.xmat[1:].reshape(-1, 3, 3)
        frame = heading(xmat[0])
        velocity = (frame.T @ qd[i, 0:3])[:2]
        target = (frame.T @ goals["velocity"][i])[:2]
        facing = (frame.T @ goals["facing"][i])[:2]
        facing /= np.linalg.norm(facing)
        neck = xmat[character.neck]
        head_direction = neck.T @ xmat[character.head] @ character.gaze_axis
        gaze = neck.T @ goals["gaze"][i]
        hand_local = frame.T @ (xpos[hand] - xpos[0]) if hand >= 0 else np.zeros(3)
        expected = np.concatenate([velocity - target, [1.0, 0.0] - facing, head_direction - gaze, hand_local - goals["hand"][i]])
        assert np.abs(deviation[i] - expected).max() <= 1e-5 * max(1.0, np.abs(expected).max())
        r_v = speed_reward(velocity, target, speed_error_scale)
        progress = np.linalg.norm(previous_hand[i] - previous_target[i]) - np.linalg.norm(hand_local - previous_target[i])
        r_h = np.clip(progress / 0.05, 0.0, 1.0)  # 5 cm per control step earns the full reward
        expected_rewards = [r_v, 0.5 + 0.5 * facing[0], 0.5 + 0.5 * np.dot(head_direction, gaze), r_h]
        assert np.abs(rewards[i] - expected_rewards).max() <= 1e-4


def test_exp_speed_reward_costs_overshoot_where_eq_2_does_not(device):
    """Walking 1.2 m/s straight ahead: for a 0.5 m/s goal ahead eq. 2 pays the full 1 and the exp form
    less; at the goal speed both pay 1; for a goal behind both pay 0."""
    character = load_character("humanoid")
    q, qd = character.rest_q()[None].repeat(3, 0), np.zeros((3, character.nv))
    qd[:, 0] = 1.2  # the rest pose faces +x
    goals = {"velocity": np.array([[0.5, 0, 0], [1.2, 0, 0], [-1.0, 0, 0]])}
    paper, exp = (features_for(character, q, qd, goals, device, speed_error_scale=k) for k in (0.0, 2.0))
    for features in (paper, exp):
        features.compute_rewards()
    r_paper, r_exp = paper.rewards.numpy()[:, 0], exp.rewards.numpy()[:, 0]
    assert r_paper[0] == pytest.approx(1.0) and r_exp[0] < 0.6
    assert r_paper[1] == pytest.approx(1.0, abs=1e-5) and r_exp[1] == pytest.approx(1.0, abs=1e-5)
    assert r_paper[2] == 0.0 and r_exp[2] == 0.0


def test_termination_fires_exactly_at_seventy_percent_of_standing_height(device):
    character = load_character(CHARACTERS[2])
    q, qd = random_state(character, np.random.default_rng(8), 4)
    features = features_for(character, q, qd, random_goals(np.random.default_rng(9), 4), device)
    threshold = 0.7 * features.height_max
    features.height.assign(np.array([threshold * 1.001, threshold * 0.999, 2 * threshold, 0.0], dtype=np.float32))
    features.compute_rewards()
    assert features.fallen.numpy().tolist() == [0, 1, 0, 1]


def test_expert_pipeline_has_zero_goal_deviation(device):
    character = load_character(CHARACTERS[2])
    q, qd = random_state(character, np.random.default_rng(10), 4)
    model, state = kinematic_state(character, q, qd, device)
    features = Features(model)
    features.compute(state, expert=True)
    names = features.columns["discriminator"]
    observed = features.torch("discriminator").cpu().numpy()
    deviation = [i for i, n in enumerate(names) if n.startswith("deviation.")]
    assert deviation and np.all(observed[:, deviation] == 0.0)
    assert np.abs(observed).max() > 0.1


def test_removed_links_and_goals_leave_the_discriminator_only():
    character = load_character(CHARACTERS[2])
    config = ObservationConfig(discriminator_removed_links=("right_upper_arm", "right_lower_arm", "right_hand"),
                               discriminator_removed_goals=("hand",))
    features = Features(Model.from_character(character, 1, "cpu"), config)
    disc, policy = features.columns["discriminator"], features.columns["policy"]
    assert not any(n.startswith(("right_upper_arm.", "right_lower_arm.", "deviation.hand")) for n in disc)
    assert any(n.startswith("right_upper_arm.") for n in policy) and "deviation.hand.x" in policy
    with pytest.raises(ValueError, match="no link"):
        Features(Model.from_character(character, 1, "cpu"), ObservationConfig(discriminator_removed_links=("tail",)))


LEGS = ("right_thigh", "right_shin", "right_foot", "left_thigh", "left_shin", "left_foot")


def leg_velocity_distance(character, forward, backward, config):
    """Mean distance from each backward frame to the nearest forward frame, in leg-velocity features
    standardised per column as the discriminator's normaliser does."""
    from warp_regail.task.features import expert_observations

    f = expert_observations(character, *forward, config, "cpu").cpu().numpy()
    b = expert_observations(character, *backward, config, "cpu").cpu().numpy()
    names = Features(Model.from_character(character, 1, "cpu"), config).columns["discriminator"]
    legs = [i for i, n in enumerate(names) if n.split(".")[0] in LEGS and ".velocity." in n and not n.endswith(".up")]
    mean, std = f[:, legs].mean(0), f[:, legs].std(0) + 1e-3
    f, b = (f[:, legs] - mean) / std, (b[:, legs] - mean) / std
    return float(np.linalg.norm(b[:, None] - f[None], axis=2).min(1).mean())


def test_relative_velocity_makes_backward_walking_resemble_forward_walking():
    """§4.2: the clip played backward (root turned 180°) is much closer to the forward clip in
    relative leg velocities than in root-frame (AMP-style) leg velocities."""
    from warp_regail.assets.motion import bundled_clip_path, load_clip

    character = load_character("humanoid")
    clip = load_clip(bundled_clip_path(character), character)
    q, qd = clip.q(), clip.qd()
    # Time reversal negates every velocity; turning the whole motion about up changes none of these features.
    backward = (q[::-1].copy(), -qd[::-1].copy())
    relative = leg_velocity_distance(character, (q, qd), backward, ObservationConfig())
    root_frame = leg_velocity_distance(character, (q, qd), backward, ObservationConfig(pose_frame="root"))
    print(f"backward-vs-forward leg-velocity distance: relative {relative:.2f}, root frame {root_frame:.2f}")
    assert relative < 0.5 * root_frame


@pytest.mark.parametrize("name", ["humanoid", "quadruped"])
def test_simulated_character_at_a_clip_frame_gives_that_frames_expert_features(name, device):
    from warp_regail.task.features import expert_observations
    from warp_regail.assets.motion import bundled_clip_path, load_clip
    from warp_regail.sim.simulator import Simulator

    character = load_character(name)
    clip = load_clip(bundled_clip_path(character), character)
    frames = [0, 7, 15, 22]
    expert = expert_observations(character, clip.q(), clip.qd(), ObservationConfig(), device).cpu().numpy()[frames]
    sim = Simulator(character, len(frames), device)
    sim.set_state(clip.q()[frames], clip.qd()[frames])
    features = Features(sim.model)
    features.compute(sim.state, expert=True)
    simulated = features.torch("discriminator").cpu().numpy()
    assert np.abs(simulated - expert).max() <= 1e-5

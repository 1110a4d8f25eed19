"""Task rewards (paper eq. 2-5) from the goal quantities written by features.goal_deviation.

Every term lies in [0, 1] (AMP/MimicKit's convention for task rewards): with r_D >= 0 too, every
step alive earns something, so falling (which ends the episode) can never be the best policy. The
forms are the paper's, clamped or mapped affinely onto [0, 1]; configs/humanoid_walk.yaml says why."""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .features import GOAL_FACING, GOAL_GAZE, GOAL_HAND, GOAL_VELOCITY

REWARD_TERMS = 4  # speed/direction r_v, facing r_d, gaze, hand r_h
REACH_STEP = 0.05  # m per control step (1.5 m/s at 30 Hz): progress this fast or faster earns the full r_h
STANDSTILL_SPEED = 1.0  # m/s: with a zero velocity goal, r_v falls linearly from 1 at rest to 0 here
SPEED_REWARDS = ("paper", "exp")  # r_v: eq. 2 clamped to [0, 1], or ASE's heading reward (penalises overshoot)
TANGENT_ERROR_WEIGHT = 0.1  # ASE HumanoidHeading tangent_err_w: sideways drift counts a tenth of the speed error


@wp.func
def goal_vec3(values: wp.array2d(dtype=float), env: int, start: int):
    return wp.vec3(values[env, start], values[env, start + 1], values[env, start + 2])


@wp.kernel
def task_rewards(
    goal_state: wp.array2d(dtype=float),
    goal_local: wp.array2d(dtype=float),
    height: wp.array(dtype=float),
    height_max: float,
    fall_fraction: float,
    # state carried from the previous control step (eq. 4 rewards progress towards the last target seen)
    previous_hand: wp.array(dtype=wp.vec3),
    previous_target: wp.array(dtype=wp.vec3),
    first_step: wp.array(dtype=int),
    speed_error_scale: float,  # 0: eq. 2 clamped; > 0: exp(−k (speed error² + 0.1 · sideways²)), 0 when moving away
    # outputs
    rewards: wp.array2d(dtype=float),
    fallen: wp.array(dtype=int),
):
    env = wp.tid()
    velocity = wp.vec2(goal_state[env, GOAL_VELOCITY], goal_state[env, GOAL_VELOCITY + 1])
    target = wp.vec2(goal_local[env, GOAL_VELOCITY], goal_local[env, GOAL_VELOCITY + 1])
    target_speed_sq = wp.dot(target, target)
    if target_speed_sq > 1.0e-6 and speed_error_scale > 0.0:
        target_speed = wp.sqrt(target_speed_sq)
        direction = target / target_speed
        along = wp.dot(velocity, direction)
        sideways = velocity - along * direction
        error = target_speed - along
        r_v = wp.where(along > 0.0, wp.exp(-speed_error_scale * (error * error + TANGENT_ERROR_WEIGHT * wp.dot(sideways, sideways))), 0.0)
    elif target_speed_sq > 1.0e-6:
        r_v = wp.clamp(wp.dot(velocity, target) / target_speed_sq, 0.0, 1.0)  # eq. 2, clamped below at 0: unbounded below otherwise
    else:
        r_v = 1.0 - wp.min(wp.length(velocity) / STANDSTILL_SPEED, 1.0)
    # eq. 3: the root's own facing is (1, 0) in its heading frame, so d_r·d_g is the goal's first coordinate
    # The cosine mapped onto [0, 1], so that facing away still ranks below facing sideways.
    r_d = 0.5 + 0.5 * (goal_state[env, GOAL_FACING] * goal_local[env, GOAL_FACING] + goal_state[env, GOAL_FACING + 1] * goal_local[env, GOAL_FACING + 1])
    r_gaze = 0.5 + 0.5 * wp.dot(goal_vec3(goal_state, env, GOAL_GAZE), goal_vec3(goal_local, env, GOAL_GAZE))
    hand = goal_vec3(goal_state, env, GOAL_HAND)
    r_h = float(0.0)
    if first_step[env] == 0:
        progress = wp.length(previous_hand[env] - previous_target[env]) - wp.length(hand - previous_target[env])  # eq. 4
        r_h = wp.clamp(progress / REACH_STEP, 0.0, 1.0)  # moving away earns 0, not a penalty
    previous_hand[env] = hand
    previous_target[env] = goal_vec3(goal_local, env, GOAL_HAND)
    first_step[env] = 0
    rewards[env, 0] = r_v
    rewards[env, 1] = r_d
    rewards[env, 2] = r_gaze
    rewards[env, 3] = r_h
    fallen[env] = wp.where(height[env] < fall_fraction * height_max, 1, 0)  # eq. 5

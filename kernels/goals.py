"""Goal schedules: each env draws new goals when its timer runs out (paper §3.3), and an env that was
just reset takes its first goals from the state it starts in (Δg = 0 at t = 0)."""

import warp as wp

wp.set_module_options({"enable_backward": False})  # forward simulation only: no adjoint code to compile

from .features import heading_frame

TWO_PI = 6.283185307179586


@wp.func
def yaw_vector(angle: float):
    return wp.vec3(wp.cos(angle), wp.sin(angle), 0.0)


@wp.func
def heading_angle(root: wp.transform, up: wp.vec3):
    frame = heading_frame(wp.transform_get_rotation(root), up)
    return wp.atan2(frame[1, 0], frame[0, 0])


@wp.kernel
def sample_goals(
    seed: int,
    dt: float,
    force: int,
    speed_range: wp.vec2,
    turn: float,
    facing_offsets: wp.array(dtype=float),
    gaze_cone: float,
    reach_low: wp.vec3,
    reach_high: wp.vec3,
    resample_range: wp.vec2,
    link_transform: wp.array2d(dtype=wp.transform),
    up: wp.vec3,
    # state and outputs
    timer: wp.array(dtype=float),
    draws: wp.array(dtype=int),
    velocity: wp.array(dtype=wp.vec3),
    facing: wp.array(dtype=wp.vec3),
    gaze: wp.array(dtype=wp.vec3),
    hand: wp.array(dtype=wp.vec3),
):
    env = wp.tid()
    remaining = timer[env] - dt
    if force == 0 and remaining > 0.0:
        timer[env] = remaining
        return
    # One random stream per (env, draw): reproducible for a seed whatever the launch order.
    rng = wp.rand_init(seed + draws[env] * 7919, env)
    draws[env] = draws[env] + 1
    # The direction of motion within ±turn of where the character faces now (turn = π: any direction).
    direction = heading_angle(link_transform[env, 0], up) + wp.randf(rng, -turn, turn)
    speed = wp.randf(rng, speed_range[0], speed_range[1])
    velocity[env] = yaw_vector(direction) * speed
    count = facing_offsets.shape[0]
    choice = wp.min(int(wp.randf(rng) * float(count)), count - 1)
    facing_angle = direction + facing_offsets[choice]
    facing[env] = yaw_vector(facing_angle)
    # Uniform inside a cone about the facing direction: cos of the angle uniform in [cos cone, 1].
    cos_angle = wp.randf(rng, wp.cos(gaze_cone), 1.0)
    sin_angle = wp.sqrt(wp.max(1.0 - cos_angle * cos_angle, 0.0))
    azimuth = wp.randf(rng) * TWO_PI
    axis = yaw_vector(facing_angle)
    side = wp.vec3(-axis[1], axis[0], 0.0)
    gaze[env] = axis * cos_angle + (side * wp.cos(azimuth) + wp.vec3(0.0, 0.0, wp.sin(azimuth))) * sin_angle
    hand[env] = wp.vec3(wp.randf(rng, reach_low[0], reach_high[0]), wp.randf(rng, reach_low[1], reach_high[1]),
                        wp.randf(rng, reach_low[2], reach_high[2]))
    timer[env] = wp.randf(rng, resample_range[0], resample_range[1])


@wp.kernel
def goals_from_state(
    reset: wp.array(dtype=int),
    seed: int,
    resample_range: wp.vec2,
    link_transform: wp.array2d(dtype=wp.transform),
    link_linear_velocity: wp.array2d(dtype=wp.vec3),
    head: int,
    gaze_axis: wp.vec3,
    hand_link: int,
    up: wp.vec3,
    # state and outputs
    timer: wp.array(dtype=float),
    draws: wp.array(dtype=int),
    velocity: wp.array(dtype=wp.vec3),
    facing: wp.array(dtype=wp.vec3),
    gaze: wp.array(dtype=wp.vec3),
    hand: wp.array(dtype=wp.vec3),
):
    """For the envs flagged in `reset`: goals equal to what the state does (the reference frame it
    starts from follows every goal, so the first goals must agree with it), and a fresh timer."""
    env = wp.tid()
    if reset[env] == 0:
        return
    root = link_transform[env, 0]
    frame = heading_frame(wp.transform_get_rotation(root), up)
    root_velocity = link_linear_velocity[env, 0]
    velocity[env] = root_velocity - up * wp.dot(root_velocity, up)
    facing[env] = wp.vec3(frame[0, 0], frame[1, 0], frame[2, 0])
    gaze[env] = wp.quat_rotate(wp.transform_get_rotation(link_transform[env, head]), gaze_axis)
    if hand_link >= 0:
        hand[env] = wp.transpose(frame) * (wp.transform_get_translation(link_transform[env, hand_link]) - wp.transform_get_translation(root))
    rng = wp.rand_init(seed + draws[env] * 7919, env)
    draws[env] = draws[env] + 1
    timer[env] = wp.randf(rng, resample_range[0], resample_range[1])

character: quadruped
seed: 0
device: cpu
env:
  num_envs: 32
  control_hz: 30.0
  episode_seconds: 10.0
  fixed_gains: false
  terrain:
    kind: flat
    amplitude_m: 1.0
    base_frequency: 0.1
    octaves: 3
    persistence: 0.5
    size_m: 64.0
    cell_m: 0.1
    seed: 0
  physics_hz: 120.0
  pgs: auto
  env_minor: false
task:
  name: walk
  goals:
    speed:
    - 0.459
    - 1.402
    turn_deg: 72.6
    curriculum_samples: 20000000.0
    final_speed:
    - 0.3
    - 1.8
    final_turn_deg: 180.0
    facing_offsets_deg:
    - 0.0
    gaze_cone_deg: 45.0
    reach_low:
    - 0.15
    - -0.45
    - -0.25
    reach_high:
    - 0.55
    - 0.05
    - 0.45
    resample_seconds:
    - 2.0
    - 5.0
  observation:
    velocity: relative
    pose_frame: parent
    up_projections: true
    discriminator_goal_deviation: true
    discriminator_removed_links: []
    discriminator_removed_goals: []
    goals:
    - velocity
    terrain_ray: true
  w_gail: 1.0
  w_task: 0.5
  fall_fraction: 0.7
  fall_penalty: 0.0
  speed_reward: exp
  speed_error_scale: 2.0
networks:
  policy_hidden:
  - 512
  - 512
  - 512
  critic_hidden:
  - 256
  - 256
  discriminator_hidden:
  - 256
  - 256
  activation: relu
  std_type: fixed
  action_std: 0.05
  mean_init_scale: 0.01
  logit_init_scale: 1.0
normalizer:
  clip: 5.0
  min_std: 0.0001
  max_samples: 100000000.0
ppo:
  learning_rate: 0.0003
  critic_learning_rate: 0.0003
  gamma: 0.99
  lam: 0.95
  clip: 0.2
  epochs: 5
  num_minibatches: 4
  value_clip: false
  entropy_coef: 0.0
  bounds_coef: 10.0
  max_grad_norm: 1.0
  normalize_advantage: true
  advantage_clip: 4.0
  desired_kl: 0.01
  max_kl: 0.03
  learning_rate_range:
  - 1.0e-06
  - 0.01
gail:
  learning_rate: 5.0e-05
  steps_per_iteration: 8
  minibatch_size: 512
  grad_penalty: 10.0
  logit_reg: 0.01
  weight_decay: 0.0001
  replay_capacity: 50000
  replay_samples_per_iteration: 1000
  normalize_with_expert: true
  max_accuracy: 1.0
  penalty_points: interpolated
train:
  rollout_steps: 64
  max_samples: 2400000
  checkpoint_every: 50
  init: pretrained/quadruped_walk
clip: ''
stages: []

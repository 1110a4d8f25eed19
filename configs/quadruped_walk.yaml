# Quadruped walk: speed and direction goals (paper §5.1). Every value names its source:
#   ReGAIL = the paper (Boursin et al., MIG 2024, section given); IGE = IsaacGymEnvs HumanoidAMPPPO;
#   ASE, MimicKit (amp_humanoid), ML-Agents (GAIL, Crawler/Walker examples): their public repositories;
#   [inferred] = our choice where no source fixes the value (the reason follows).
character: quadruped                # ReGAIL §3: the quadruped of characters/quadruped.xml
clip: ""                            # [inferred] "" = characters/quadruped_walk.json; train.py --clip FILE for another (DeepMimic, BVH, AMP, ours)
seed: 0                             # [inferred] any fixed seed; a run is reproducible from it on the CPU
device: cpu                         # torch on the CPU where there is no GPU; train.py --device

env:
  num_envs: 4096                    # IGE/ASE/MimicKit large run; a few dozen for a CPU run; train.py --envs
  control_hz: 30                    # IGE controlFrequencyInv 2 at 60 Hz, MimicKit control_freq 30 (§1.1, §1.3)
  physics_hz: 120                   # IGE HumanoidAMP sim dt 1/60 with 2 substeps; stress at 120 Hz, 32 envs × 300 steps,
                                    # Perlin ground and cubes: 0 non-finite (README "Physics rate"); 240 Hz costs twice the time
  pgs: auto                         # [inferred] the PGS kernel: block (32 lanes per env) on CUDA, thread on CPU; or thread, block
  env_minor: false                  # [inferred] per-env arrays env-major; true: env index fastest (one cache line per warp's load on CUDA)
  lanes: 0                          # [inferred] CUDA: 0, the pipeline's graph; L, the fused control step with L threads per env
  episode_seconds: 10               # IGE 300 steps at 30 Hz, MimicKit episode_length 10 s (§1.1, §1.3)
  fixed_gains: false                # ReGAIL §3.1: the policy sets the PD gains; true = fixed-gain ablation (§6.1)
  terrain:
    kind: flat                      # ReGAIL §6: flat walk; "perlin" for rough terrain (other fields: terrain.py defaults)

task:
  name: walk                        # ReGAIL §5.1
  goals:
    speed: [0.5, 1.3]               # [inferred] around the clip's 1.0 m/s first (issue 14): goals it can follow by imitation
    turn_deg: 45.0                  # [inferred] new directions within ±45° of the heading first: turns, not U-turns
    curriculum_samples: 40000000    # [measured] then widen linearly over 40M of the 50M samples (ReGAIL §6 trains 50M): the GPU run that walked ...
    final_speed: [0.3, 1.8]         # [inferred] ... to slow and fast walks (standing is not in the walk clip) ...
    final_turn_deg: 180.0           # ReGAIL §5.1: ... and any direction, backward included
    facing_offsets_deg: [0.0]       # ReGAIL §5.2: the walk task faces where it goes; add 90, -90, 180 for facing
    gaze_cone_deg: 45.0             # [inferred] tasks.py default; ReGAIL §5.3 gives no cone (unused without gaze)
    reach_low: [0.15, -0.45, -0.25] # [inferred] tasks.py default, heading frame from the root (m); ReGAIL §5.4 gives none
    reach_high: [0.55, 0.05, 0.45]  # [inferred] as reach_low
    resample_seconds: [2.0, 5.0]    # ReGAIL §3.3 "goals that change every few seconds"; MimicKit steering 4-7 s (§1.3)
  observation:
    velocity: relative              # ReGAIL §4.2 (ablation: absolute)
    pose_frame: parent              # ReGAIL §4.1 (AMP-style baseline: root)
    up_projections: true            # ReGAIL §4.3
    discriminator_goal_deviation: true  # ReGAIL §5: Δg in the discriminator (ablation: false, §6.1)
    discriminator_removed_links: [] # ReGAIL §5.4: the reach task removes the arm links
    discriminator_removed_goals: [] # ReGAIL §5.4: ... and the hand's Δg
    goals: [velocity]               # ReGAIL §5.1: speed and direction only
    terrain_ray: true               # ReGAIL §6: one ray ahead of the feet, to the policy
  w_gail: 1.0                       # ML-Agents GAIL strength 1.0 (§2.2); = ASE disc_reward_w 0.5 × disc_reward_scale 2 (§1.1, §1.2)
  w_task: 0.5                       # ASE task_reward_w 0.5, MimicKit 0.5 for tasks (§1.2, §1.3); ReGAIL Fig. 8 uses both rewards
  fall_fraction: 0.7                # ReGAIL eq. 5: fall when h < 0.7 h_max
  fall_penalty: 0.0                 # AMP/MimicKit: termination is the penalty, as every reward is >= 0 (r_D, r_v, r_d, r_h in [0, 1];
                                    # kernels/rewards.py): eq. 2 clamped at 0, since unclamped r_v averaged −0.88 and made falling optimal (issue 14)
  speed_reward: paper               # ReGAIL eq. 2 (clamped to [0, 1]); "exp": ASE HumanoidHeading's, which costs overshoot
  speed_error_scale: 0.25           # ASE vel_err_scale (used by "exp" only)

networks:
  policy_hidden: [512, 512, 512]    # ReGAIL §6: "3 hidden layers of 512 neurons"
  critic_hidden: [1024, 512]        # IGE/MimicKit fc_2layers_1024units (§1.1, §1.3)
  discriminator_hidden: [1024, 512] # IGE/MimicKit (§1.1, §1.3); ML-Agents GAIL 2 × 128 (§2.1)
  activation: relu                  # IGE/MimicKit (§1.1); ML-Agents uses Swish ("silu")
  std_type: fixed                   # IGE fixed_sigma, MimicKit actor_std_type FIXED (§1.1, §1.3)
  action_std: 0.1                   # MimicKit Go2 action_std in normalised action units (§1.3, §5.1)
  mean_init_scale: 0.01             # MimicKit actor_init_output_scale (§1.3)
  logit_init_scale: 1.0             # IGE DISC_LOGIT_INIT_SCALE (§1.1)

normalizer:
  clip: 5.0                         # rl_games RunningMeanStd and ML-Agents clamp to ±5 (§1.1, §2.1); MimicKit 10
  min_std: 1.0e-4                   # MimicKit normalizer min_std (§1.3)
  max_samples: 1.0e8                # MimicKit normalizer_samples (§1.3)

ppo:
  learning_rate: 5.0e-5             # IGE (Adam, constant) (§1.1); ASE 2e-5
  critic_learning_rate: 1.0e-4      # MimicKit critic 1e-4 (SGD with momentum there) (§1.3, §5.1)
  gamma: 0.99                       # IGE, MimicKit, ML-Agents GAIL (§1.1, §1.3, §2.2)
  lam: 0.95                         # IGE tau, MimicKit, ML-Agents (§1.1, §1.3, §2.2)
  clip: 0.2                         # IGE e_clip, MimicKit, ML-Agents (§1.1, §1.3, §2.2)
  epochs: 5                         # MimicKit actor 5; IGE/ASE 6 (§1.3, §5.1)
  num_minibatches: 4                # IGE/ASE's minibatch 16384, here of 4096 × 16 samples
  value_clip: false                 # IGE clip_value False (§1.1)
  entropy_coef: 0.0                 # IGE, MimicKit action_entropy_weight 0 (§1.1, §1.3)
  bounds_coef: 10.0                 # IGE bounds_loss_coef, MimicKit action_bound_weight (§1.1, §1.3)
  max_grad_norm: 1.0                # IGE grad_norm 1.0 (there never applied)
  normalize_advantage: true         # IGE normalize_advantage, MimicKit (§1.1, §1.3)
  advantage_clip: 4.0               # MimicKit norm_adv_clip (§1.3)
  desired_kl: 0.01                  # rsl_rl adaptive schedule desired_kl 0.01 (issue 14: KL 4.2 without control)
  max_kl: 0.03                      # SB3 target_kl stop at 1.5 × its target; here 3 × desired_kl since the rate adapts too
  learning_rate_range: [1.0e-6, 1.0e-2]  # rsl_rl clamps to [1e-5, 1e-2]; issue 14 measured KL 0.017 at 1e-5 on the CPU

gail:
  learning_rate: 5.0e-5             # IGE's effective discriminator rate, one Adam at 5e-5 (§1.1, §5.1)
  steps_per_iteration: 8            # [measured] 8 × 4096 samples per 65,536 of the agent's (MimicKit 16 × 2 per 131,072)
  minibatch_size: 4096              # IGE amp_minibatch_size (§1.1)
  grad_penalty: 10.0                # ML-Agents GAIL's WGAN-GP weight 10 (§2.2); IGE/MimicKit 5 at expert points (§1.1, §1.3)
  penalty_points: interpolated      # ML-Agents (§2.2): WGAN-GP between agent and expert; IGE/MimicKit "expert" left r_D ≈ 0.02 once Δg ≠ 0 (docs/training.md)
  logit_reg: 0.01                   # MimicKit, ASE disc_logit_reg (§1.2, §1.3); IGE 0.05
  weight_decay: 1.0e-4              # IGE disc_weight_decay, MimicKit (§1.1, §1.3)
  replay_capacity: 200000           # ASE amp_replay_buffer_size, MimicKit disc_buffer_size (§1.2, §1.3); IGE 1e6
  replay_samples_per_iteration: 1000  # MimicKit disc_replay_samples (§1.3)
  normalize_with_expert: true       # IGE and MimicKit fit disc-obs stats to agent and demo samples (§1.1, §1.3)
  max_accuracy: 1.0                 # [measured] a step on every minibatch, as AMP and ML-Agents: 0.9 froze it in the first GPU run (0–6 % of steps)

train:
  rollout_steps: 16                 # [measured] twice the policy updates per sample of ASE/MimicKit's 32 (§1.2, §1.3): 763 to 50M, it walks
  max_samples: 50000000             # ReGAIL §6: 50 million steps
  checkpoint_every: 100             # MimicKit logs and saves every 100 iterations (§1.4)

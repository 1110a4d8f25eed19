# pretrained/humanoid_walk's run in one command: humanoid_walk_cpu.yaml on 32 envs, in the stages it was
# trained in (docs/training.md "Goal following", "Speed control"); about 6 h 10 min of iterations on one CPU core:
#   OMP_NUM_THREADS=1 python train.py train --config configs/humanoid_walk_shipped.yaml --run-dir runs/humanoid_walk
base: humanoid_walk_cpu.yaml
task:
  name: walk_shipped                # train.py train --task walk_shipped finds this file
env:
  num_envs: 32                      # [measured] the shipped run's envs (one core: ~620 samples/s)
train:
  max_samples: 14200832             # [measured] where pretrained/humanoid_walk was shipped (6934 iterations of 2048)
  checkpoint_every: 50              # [inferred] a checkpoint every ~3 min on one core
stages:
  - samples: 5193728                # [measured] the σ 0.3 walk is learned but ignores goals past ±45°: every direction now
    overrides: [task.goals.turn_deg=180, task.goals.final_turn_deg=180]  # ReGAIL §5.1: any direction, backward included
  - samples: 6252544                # [measured] AMP's penalty left r_D 0.02 once Δg ≠ 0 was common (docs/training.md)
    overrides: [gail.penalty_points=interpolated, gail.grad_penalty=10, gail.max_accuracy=1.0]  # ML-Agents GAIL, trained every step
  - samples: 7337984                # [measured] the mean action follows goals as the sampled one did only at σ 0.1
    overrides: [networks.action_std=0.1]  # ML-Agents' σ falls as it learns; ours is fixed, so lowered here
  - samples: 8204288                # [measured] eq. 2 overshoots slow goals and does not stand: r_v costs overshoot now
    overrides: [task.speed_reward=exp, task.speed_error_scale=2.0]  # ASE's heading reward; k = 2 measured best of 0.25, 2, 4
  - samples: 12601344               # [measured] k = 2 falls in U-turns at speed (3 of 32): goals change more often
    overrides: ["task.goals.resample_seconds=[1.0, 2.0]"]  # [measured] more turns per sample; [1, 3] was close behind

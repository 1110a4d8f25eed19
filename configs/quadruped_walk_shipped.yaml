# pretrained/quadruped_walk's run in one command: quadruped_walk.yaml with humanoid_walk_cpu.yaml's CPU
# values on 32 envs, in the stages it was trained in (docs/training.md "The quadruped"); about 1 h 56 min of
# iterations on one CPU core:
#   OMP_NUM_THREADS=1 python train.py train --config configs/quadruped_walk_shipped.yaml --run-dir runs/quadruped_walk
base: quadruped_walk.yaml
task:
  name: walk_shipped                # train.py train --task walk_shipped --character quadruped finds this file
  goals:
    curriculum_samples: 20000000    # [measured] the shipped run's widening (quadruped_walk.yaml's GPU run: 40M of 50M)
env:
  num_envs: 32                      # [measured] the shipped run's envs (one core)
train:
  rollout_steps: 64                 # as humanoid_walk_cpu.yaml: longer horizons when envs are few
  max_samples: 4091904              # [measured] where pretrained/quadruped_walk was shipped (1998 iterations of 2048)
  checkpoint_every: 50              # [inferred] a checkpoint every few minutes on one core
ppo:
  learning_rate: 3.0e-4             # as humanoid_walk_cpu.yaml: ML-Agents' 3e-4 for small batches
  critic_learning_rate: 3.0e-4
  num_minibatches: 4
networks:
  action_std: 0.3                   # [measured] σ 0.3 first, as the humanoid (docs/training.md); 0.1 in the last stage
  discriminator_hidden: [256, 256]  # as humanoid_walk_cpu.yaml: smaller nets for the CPU
  critic_hidden: [256, 256]
gail:
  minibatch_size: 512               # as humanoid_walk_cpu.yaml: a CPU batch
  steps_per_iteration: 8
  replay_capacity: 50000
  penalty_points: expert            # [measured] the shipped run's start (its first stage changes it), as humanoid_walk_cpu.yaml
  grad_penalty: 5.0
  max_accuracy: 0.9
stages:
  - samples: 1011712                # [measured] it stands (mean action ratio 0.02): a graded discriminator
    overrides: [gail.penalty_points=interpolated, gail.grad_penalty=10, gail.max_accuracy=1.0]  # ML-Agents GAIL, trained every step
  - samples: 2975744                # [measured] it moves only by the action noise at σ 0.3 (mean action 0.06)
    overrides: [networks.action_std=0.1]  # then the mean action walks

# The short CPU run that `python train.py train` makes with no flags: humanoid_walk.yaml scaled down
# for a run of minutes on 2 cores ([inferred]: a few dozen envs, long rollouts, smaller nets).
base: humanoid_walk.yaml
device: cpu
env:
  num_envs: 16                      # [inferred] 16 fits 2 cores
train:
  rollout_steps: 64                 # [inferred] longer horizons when envs are few
  max_samples: 65536                # 64 iterations of 1024 samples; README gives the measured wall time
  checkpoint_every: 10
ppo:
  learning_rate: 3.0e-4             # ML-Agents' 3e-4 for small batches
  critic_learning_rate: 3.0e-4
  num_minibatches: 4
networks:
  discriminator_hidden: [256, 256]  # [inferred] smaller nets for the CPU
  critic_hidden: [256, 256]
gail:
  minibatch_size: 512               # [inferred] a CPU batch
  steps_per_iteration: 8
  replay_capacity: 50000
  penalty_points: expert            # [measured] the CPU runs' start (docs/training.md), kept so that they run as they did:
  grad_penalty: 5.0                 # humanoid_walk.yaml's GPU recipe starts with ML-Agents' penalty, every step trained
  max_accuracy: 0.9
task:
  goals:
    curriculum_samples: 20000000    # [measured] the CPU runs' widening (humanoid_walk.yaml's GPU run: 40M of 50M)

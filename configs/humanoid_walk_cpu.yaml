# The short CPU run that `python train.py train` makes with no flags: humanoid_walk.yaml scaled down
# for 2 cores and about 10 minutes ([inferred]: a few dozen envs, long rollouts, smaller nets).
base: humanoid_walk.yaml
device: cpu
env:
  num_envs: 16                      # [inferred] 16 fits 2 cores
train:
  rollout_steps: 64                 # [inferred] longer horizons when envs are few
  max_samples: 65536                # about 7 minutes on 2 cores (64 iterations of 1024 samples, ~175 samples/s)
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

# SAC on BasketThrow-v0, RL Zoo format (see ppo.yml). log_interval counts episodes (= throws).
BasketThrow-v0:
  n_envs: 2
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  env_wrapper:
    - baselines.rl.wrappers.LibraryBox:
        margin: 0.1
        min_half_width: 0.002
  learning_rate: !!float 3e-4
  buffer_size: 200000
  learning_starts: 2000
  batch_size: 256
  tau: 0.005
  gamma: 0.0
  train_freq: 2
  gradient_steps: 1
  ent_coef: 'auto_0.01'
  target_entropy: -338.0
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=[256, 256])"

# PPO on BasketThrow-v0, tuned: the best of 6 trials (Optuna's TPE sampler through Ray Tune, seed 0) at 10000 env throws each,
# final mean error 40.685 cm on the evaluation baskets;
# searched {'learning_rate': ('log', 5e-05, 0.002), 'log_std_init': ('uniform', -3.0, -0.5)}, found {'learning_rate': 0.0002386109712430461, 'log_std_init': -1.3852647173333597}; the trials' other options: {}.
# Made by: python scripts/study.py --tune ppo --trials 6 --budget ppo=10000 --out results/search --num-cpus 1
BasketThrow-v0:
  n_envs: 2
  n_timesteps: 300000.0
  policy: MlpPolicy
  env_wrapper:
  - baselines.rl.library_box.LibraryBox:
      margin: 0.1
      min_half_width: 0.002
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0002386109712430461
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: dict(log_std_init=-1.3852647173333597, ortho_init=True, net_arch=dict(pi=[256, 256], vf=[64, 64]))

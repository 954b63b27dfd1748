# PPO on BasketThrow-v0, RL Zoo format:
#   python -m rl_zoo3.train --algo ppo --env BasketThrow-v0 --gym-packages throw_env \
#       --conf-file baselines/hyperparams/ppo.yml --env-kwargs render_mode:None
# (SB3's make_vec_env defaults to render_mode="rgb_array", which would render every throw.)
# Both shipped agents were trained with these values: the default one,
# baselines/agents/ppo_basket_throw (16 interior knots selected from the examples, 156 action
# dims), by
#   python scripts/train_rl.py --algo ppo --timesteps 300000 --seed 0 --interior-knots 16 \
#       --out results/agents/ppo_k16_s0 --no-progress
# and baselines/agents/ppo_basket_throw_338 (the env's default knots, 338 action dims) by the
# same command without --interior-knots (--out results/agents/ppo_narrow_s0).
# One episode = one throw, so gamma / gae_lambda do not matter (the advantage is the
# reward minus the value of the basket). The LibraryBox wrapper narrows the action box to
# the region the 45 examples span (prior knowledge from the examples); remove the
# env_wrapper entry (or pass --no-narrow to scripts/train_rl.py) for the raw action box.
BasketThrow-v0:
  n_envs: 2
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  env_wrapper:
    - baselines.rl.wrappers.LibraryBox:
        margin: 0.1
        min_half_width: 0.002
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, ortho_init=True, net_arch=dict(pi=[256, 256], vf=[64, 64]))"

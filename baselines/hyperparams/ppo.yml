# PPO on BasketThrow-v0, RL Zoo format:
#   python -m rl_zoo3.train --algo ppo --env BasketThrow-v0 --gym-packages throw_env \
#       --conf-file baselines/hyperparams/ppo.yml --env-kwargs render_mode:None
# (SB3's make_vec_env defaults to render_mode="rgb_array", which would render every throw.)
# The shipped agents baselines/agents/ppo_basket_throw (16 interior knots selected from the
# examples, 156 action dims) and ppo_basket_throw_338 (the env's default knots, 338 action
# dims) were trained with these values by the study (scripts/study.py, methods "ppo" and
# "ppo338": 5 seeds of 300000 throws each); each is its method's median seed's final model,
# as its record's "selected_by" says. One seed's run is
#   python scripts/train_rl.py --algo ppo --timesteps 300000 --seed <seed> --interior-knots 16 \
#       --out results/agents/ppo_k16_s<seed> --no-progress
# (without --interior-knots for the 338-dim one).
# One episode = one throw, so gamma / gae_lambda do not matter (the advantage is the
# reward minus the value of the basket). The LibraryBox wrapper maps the agent's actions into
# the region of the action box the 45 examples span (prior knowledge from the examples);
# remove the env_wrapper entry (or pass --no-library-box to scripts/train_rl.py) for the
# env's whole action box.
BasketThrow-v0:
  n_envs: 2
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  env_wrapper:
    - baselines.rl.library_box.LibraryBox:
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

# Residual PPO on the paper's LWR (baselines.rl.residual): the env's action is LWR's action
# for the basket (Eq. 6, 45 joint-space examples) plus scale * a on the corrected entries
# (here T only: a is 1-D), a in [-1, 1]. With a = 0 the throw is LWR's exactly.
# RL Zoo format:
#   python -m rl_zoo3.train --algo ppo --env BasketThrow-v0 --gym-packages throw_env \
#       --conf-file baselines/hyperparams/ppo_residual.yml --env-kwargs render_mode:None
# The shipped agent baselines/agents/ppo_residual_basket_throw was trained with these values by
# the study (scripts/study.py, method "residual": 5 seeds of 100000 throws); it is the median
# seed's final model, as its record's "selected_by" says. One seed's run is
#   python scripts/train_rl.py --algo ppo --residual --timesteps 100000 --seed <seed> \
#       --eval-freq 5000 --out results/agents/ppo_residual_s<seed> --no-progress
# One episode = one throw: gamma / gae_lambda do not matter. 128 steps x 8 envs = 1024
# throws per rollout (about 98 updates in 100k throws); pi [64, 64] for a 2-D -> 1-D map.
# scale 0.05 (T's action units, +-32.5 ms) is 14x the mean T correction LWR needs
# (scripts/probe_residual.py); the exploration std starts at e^-2 = 0.135 of the scale.
BasketThrow-v0:
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  env_wrapper:
    - baselines.rl.residual.ResidualLWR:
        scale: 0.05
        entries: duration
        grid: 0.5
        method: 'LWR (paper, Eq. 6)'
        velocities: true
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

# A variant of ppo_residual.yml (residual PPO on the paper's LWR), made by
#   python scripts/train_rl.py --algo ppo --hyperparams baselines/hyperparams/ppo_residual_annealed.yml \
#       --timesteps 100000 --seed 0 --eval-freq 5000 --out results/agents/ppo_residual_b_s0 --no-progress
# Its three changes come from measurements of LWR (scripts/probe_residual.py), not of the
# agent's test baskets: the scale 0.1 covers the largest T correction LWR needs (0.0725
# action units on 1500 random baskets; 0.05 leaves a few baskets out of reach); the initial
# exploration std e^-3.35 = 0.035 of the scale is the mean correction it needs (0.0035);
# the learning rate decays linearly to 0 (RL Zoo's lin_), against the jitter of Adam's steps
# on the policy's mean once it is close. See the README ("Residual RL on the paper's LWR").
BasketThrow-v0:
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  env_wrapper:
    - baselines.rl.residual.ResidualLWR:
        scale: 0.1
        entries: duration
        grid: 0.5
        method: 'LWR (paper, Eq. 6)'
        velocities: true
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  learning_rate: lin_3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-3.35, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

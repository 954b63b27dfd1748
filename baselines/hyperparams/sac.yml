# SAC on BasketThrow-v0, RL Zoo format (see ppo.yml). log_interval counts episodes (= throws).
BasketThrow-v0:
  n_envs: 2
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  env_wrapper:
    - baselines.rl.library_box.LibraryBox:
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
  target_entropy: 'auto'  # SB3's -(action dims): -338 on the default knots, -156 on 16
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=[256, 256])"
# SAC with hindsight relabeling on the goal-conditioned env (throw_env.goal_env), on the
# 16-interior-knot action (156 dims) in the LibraryBox:
#   python scripts/train_rl.py --env-id BasketThrowGoal-v0 --algo sac --timesteps 50000 \
#       --seed 0 --interior-knots 16 --eval-freq 2500 --out results/her/sac_k16_s0 --no-progress
# One throw is a one-step episode: every HER strategy (future, final, episode) relabels a
# throw with its own achieved goal (where its ball came down through the basket's height),
# in 4 of every 5 sampled transitions (n_sampled_goal 4); copy_info_dict passes the infos
# to compute_reward, whose "unstable" flag scores -max_error whatever the goal.
BasketThrowGoal-v0:
  n_envs: 2
  n_timesteps: !!float 5e4
  policy: 'MultiInputPolicy'
  env_wrapper:
    - baselines.rl.library_box.LibraryBox:
        margin: 0.1
        min_half_width: 0.002
  replay_buffer_class: 'baselines.rl.replay.RewardInfoHerReplayBuffer'  # SB3's HerReplayBuffer, copying only info["unstable"]
  replay_buffer_kwargs: "dict(goal_selection_strategy='future', n_sampled_goal=4, copy_info_dict=True)"
  learning_rate: !!float 3e-4
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 256
  tau: 0.005
  gamma: 0.0
  train_freq: 2
  gradient_steps: 1
  ent_coef: 'auto_0.01'
  target_entropy: 'auto'
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=[256, 256])"

# TD3 on BasketThrow-v0, RL Zoo format (see ppo.yml). SB3's TD3 explores only with
# action_noise: noise_type / noise_std set a Gaussian one. log_interval counts throws.
BasketThrow-v0:
  n_envs: 2
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  env_wrapper:
    - baselines.rl.library_box.LibraryBox:
        margin: 0.1
        min_half_width: 0.002
  noise_type: 'normal'
  noise_std: 0.1
  learning_rate: !!float 1e-3
  buffer_size: 200000
  learning_starts: 2000
  batch_size: 256
  gamma: 0.0
  train_freq: 2
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[256, 256])"
# TD3 with hindsight relabeling on the goal-conditioned env (see sac.yml's entry):
#   python scripts/train_rl.py --env-id BasketThrowGoal-v0 --algo td3 --timesteps 50000 \
#       --seed 0 --interior-knots 16 --eval-freq 2500 --out results/her/td3_k16_s0 --no-progress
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
  noise_type: 'normal'
  noise_std: 0.1
  learning_rate: !!float 1e-3
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.0
  train_freq: 2
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[256, 256])"

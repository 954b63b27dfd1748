"""Stable-Baselines3 agents on ``BasketThrow-v0``'s action space (the same spline
coefficients, T and s_r that the synthesizers output), in one-way layers:

1. :mod:`~baselines.rl.defaults`: ids and defaults (imports nothing of the project);
   :mod:`~baselines.rl.hyperparams`: the algorithm table ``ALGOS`` and RL-Zoo-format YAML
   files;
2. the action transforms (:mod:`~baselines.rl.transforms`: one adapter each for a single
   env, a Gymnasium vector env and an SB3 VecEnv): the examples' box
   (:mod:`~baselines.rl.library_box`) and the residual on the paper's LWR
   (:mod:`~baselines.rl.residual_spec`, :mod:`~baselines.rl.residual`);
3. the agent files: :mod:`~baselines.rl.agent` (``ThrowAgent``, ``load``) and
   :mod:`~baselines.rl.agent_save` (``save_agent``, ``export_agent``); an agent is its
   policy weights (:mod:`~baselines.rl.weights`, a safe format) plus a JSON record
   (:mod:`~baselines.rl.record`), and SB3 zips load only when trusted;
   :mod:`~baselines.rl.curves` (learning curves);
4. the training run: :mod:`~baselines.rl.config` (its settings, ``TrainConfig``),
   :mod:`~baselines.rl.vecenv` and :mod:`~baselines.rl.sb3_vec` (the VecEnvs),
   :mod:`~baselines.rl.runlog` (the run's record and files), :mod:`~baselines.rl.callbacks`,
   :mod:`~baselines.rl.setup_cache` and :mod:`~baselines.rl.train` (``train``).
"""

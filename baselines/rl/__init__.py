"""Stable-Baselines3 agents on ``BasketThrow-v0``'s action space (the same spline
coefficients, T and s_r that the synthesizers output).

- :mod:`baselines.rl.wrappers`: ``LibraryBox`` (the examples' sub-box of the action space),
  ``FixedBaskets``, ``make_env`` (the training VecEnv: the native vector env with the box
  applied to the action batch, :mod:`baselines.rl.vecenv`);
- :mod:`baselines.rl.hyperparams`: the algorithm table ``ALGOS`` and RL-Zoo-format YAML files;
- :mod:`baselines.rl.train`: ``train`` with evaluation on fixed baskets, checkpoints and
  resuming (:mod:`baselines.rl.config`: its settings, :mod:`baselines.rl.setup_cache`:
  what they derive from the examples, on disk; :mod:`baselines.rl.callbacks`;
  :mod:`baselines.rl.runlog`: the run's record, with the SHA-256 of its checkpoints);
- :mod:`baselines.rl.agent`: ``ThrowAgent``, ``load``, ``save_agent``, ``export_agent``: an
  agent is its policy weights (:mod:`baselines.rl.weights`, a safe format: tensors only)
  plus a JSON record (:mod:`baselines.rl.record`) holding its codec, box and network; SB3
  zips load only when trusted (loading one runs code from the file);
- :mod:`baselines.rl.curves`: learning curves.
"""

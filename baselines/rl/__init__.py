"""Stable-Baselines3 agents on ``BasketThrow-v0``'s action space (the same spline
coefficients, T and s_r that the synthesizers output).

- :mod:`baselines.rl.wrappers`: ``LibraryBox`` (the examples' sub-box of the action space),
  ``FixedBaskets``, ``make_env``;
- :mod:`baselines.rl.hyperparams`: the algorithm table ``ALGOS`` and RL-Zoo-format YAML files;
- :mod:`baselines.rl.train`: ``train`` with evaluation on fixed baskets, checkpoints and
  resuming (:mod:`baselines.rl.config`: its settings; :mod:`baselines.rl.callbacks`);
- :mod:`baselines.rl.agent`: ``ThrowAgent``, ``load``, ``export_agent``: an agent is its
  SB3 zip plus a JSON record holding its codec and box;
- :mod:`baselines.rl.curves`: learning curves.
"""

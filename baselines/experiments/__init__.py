"""The experiments: the paper's tables, the comparison with RL agents, their reports and
figures.

- :mod:`baselines.synthesizers`: the compared synthesizers, by name (below the experiments);
- :mod:`~baselines.experiments.judge`: the paper's ideal ballistic judge of commanded
  movements, and the same movements judged in physics;
- :mod:`~baselines.experiments.tables`: Tables I and II, the error budget, the robot line
  and the floor layout;
- :mod:`~baselines.experiments.compare`: synthesizers and RL agents on the same baskets,
  env and judge;
- :mod:`~baselines.experiments.reports`: markdown, CSV and JSON writers of both;
- :mod:`~baselines.experiments.plots`: every figure (needs the ``plots`` extra).
"""

"""The experiments: the paper's tables, the comparison with RL agents, learning from
throws, their reports and figures.

- :mod:`baselines.synthesizers`: the compared synthesizers, by name (below the experiments);
- :mod:`~baselines.experiments.throw_errors`: errors of synthesized throws by the paper's
  ideal ballistic judge, and the same movements' errors in physics;
- :mod:`~baselines.experiments.tables`: Tables I and II, the error budget, the robot line
  and the floor layout;
- :mod:`~baselines.experiments.compare`: synthesizers and RL agents on the same baskets,
  env and judge; :mod:`~baselines.experiments.compare_learned`: learning runs in it;
- :mod:`~baselines.experiments.budget`: every method's error against the throws it used;
- :mod:`~baselines.experiments.learning` (with ``learning_active``, ``learning_run``,
  ``learning_plot``): a synthesizer that learns from its own throws;
- :mod:`~baselines.experiments.residual_probe`: LWR's misses and the T corrections that
  cancel them (why residual RL corrects T);
- :mod:`~baselines.experiments.formats`: rows as markdown and CSV text;
- :mod:`~baselines.experiments.reports`: markdown, CSV and JSON writers of the tables and
  the comparison;
- :mod:`~baselines.experiments.plots`: every figure (needs the ``plots`` extra).
"""

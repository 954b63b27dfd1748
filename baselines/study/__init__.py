"""Multi-seed studies: methods x seeds at a stated throw budget, each (method, seed) one
Ray Tune trial, reported with rliable.

- :mod:`~baselines.study.registry`: the method registry (name -> what one trial runs and
  how its learning curve is read back from its run folder); no Ray needed.
- :mod:`~baselines.study.tidy`: the study's tidy CSV (one row per evaluation of a trial).
- :mod:`~baselines.study.report`: IQM and 95 % stratified-bootstrap confidence intervals,
  performance profiles, learning curves with CI bands, throws to reach an error (rliable).
- :mod:`~baselines.study.run`: the study on Ray Tune (locally or on a cluster), resuming.
- :mod:`~baselines.study.search`: hyperparameter search (Optuna through Ray Tune).

Ray, rliable and Optuna are the optional ``study`` extra: importing this package imports
none of them; :mod:`~baselines.study.run`, :mod:`~baselines.study.search` and
:mod:`~baselines.study.report` do.
"""

"""The baselines and experiments around the paper's method: the synthesizers compared
(:mod:`baselines.synthesizers`), the RL agents (:mod:`baselines.rl`), the experiments
(:mod:`baselines.experiments`), the multi-seed studies (:mod:`baselines.study`), the result
files (:mod:`baselines.outputs`) and the ``basket-throw`` command line
(:mod:`baselines.cli`)."""

import importlib


def __getattr__(name: str) -> str:
    """``__version__``: ``synthesis.__version__`` (the one source), imported when asked."""
    if name == "__version__":
        return importlib.import_module("synthesis").__version__
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

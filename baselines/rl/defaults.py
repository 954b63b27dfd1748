"""The RL layer's ids and defaults; this module imports nothing of the project.

Every other module of :mod:`baselines.rl` (and the experiments above it) takes these names
from here: the env ids, the training VecEnv kinds, the example grid and the margins of the
action box the examples span, and the names under which a YAML file's ``env_wrapper`` lists
the action transforms.
"""

from __future__ import annotations

__all__ = [
    "AGENT_ENV_IDS",
    "DEFAULT_GRID",
    "DEFAULT_MARGIN",
    "DEFAULT_MIN_HALF_WIDTH",
    "ENV_ID",
    "GOAL_ENV_ID",
    "LIBRARY_BOX",
    "RESIDUAL_LWR",
    "VECTOR_ENV_IDS",
    "VEC_ENVS",
    "WRAPPER_ALIASES",
]

ENV_ID = "BasketThrow-v0"
GOAL_ENV_ID = "BasketThrowGoal-v0"
"""The goal-conditioned variant (:mod:`throw_env.goal_env`, Dict observations, for HER)."""
AGENT_ENV_IDS = (ENV_ID, GOAL_ENV_ID)
"""The registered envs an agent trains and acts on: the only ``env_id`` a record may name."""
VECTOR_ENV_IDS = (ENV_ID,)
"""The envs with a native vector env (``vec_env="vector"``); the others train on SB3's."""
VEC_ENVS = ("vector", "subproc", "dummy")
"""The kinds of training VecEnv (:func:`baselines.rl.vecenv.make_env`): the native vector
env (default), SB3's ``SubprocVecEnv`` (one process per sub-env) and ``DummyVecEnv`` (one
throw at a time)."""

DEFAULT_GRID = 0.5
"""Grid spacing (m) of the joint-space example library (45 examples) that the action box,
the residual's base LWR and the comparison's synthesizers are fitted on."""
DEFAULT_MARGIN = 0.1
"""Relative margin of :func:`~baselines.rl.library_box.library_box`: the box is widened by
this fraction of the examples' range on each side."""
DEFAULT_MIN_HALF_WIDTH = 0.002
"""Absolute margin of :func:`~baselines.rl.library_box.library_box` in the env's normalized
action units (0.1 % of a joint's range): coefficients that are equal in every example can
still move a little."""

LIBRARY_BOX = "baselines.rl.library_box.LibraryBox"
"""The dotted name under which a YAML file's ``env_wrapper`` lists the action box."""
RESIDUAL_LWR = "baselines.rl.residual.ResidualLWR"
"""The dotted name under which ``env_wrapper`` lists the residual on the paper's LWR."""
WRAPPER_ALIASES = {"baselines.rl.wrappers.LibraryBox": LIBRARY_BOX}
"""Earlier dotted names (YAML files and run records written before the move) -> today's."""

"""Fixtures of the baselines tests: one tiny trained agent shared by the session."""

import pytest


@pytest.fixture(scope="session")
def tiny_ppo_run(tmp_path_factory):
    """The folder of :func:`tests.baselines.helpers.train_tiny_ppo`'s 128-throw PPO run
    (seed 0, default action space), trained once per session: read it, or copy it before
    changing anything in it."""
    pytest.importorskip("stable_baselines3")
    from .helpers import train_tiny_ppo

    out = tmp_path_factory.mktemp("tiny_ppo") / "run"
    train_tiny_ppo(out)
    return out

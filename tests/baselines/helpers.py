"""Helpers shared by the baselines tests (imported, not a conftest: pytest does not import it)."""

from pathlib import Path

TINY_PPO = {"n_steps": 64, "batch_size": 64, "n_epochs": 1}


def train_tiny_ppo(out: Path, **kwargs):
    """A 128-throw PPO run in one process (seconds): enough to save, load and act."""
    from baselines.rl.train import TrainConfig, train

    return train(
        TrainConfig(
            "ppo",
            128,
            seed=0,
            out=out,
            n_envs=1,
            eval_freq=64,
            n_eval_baskets=2,
            checkpoint_freq=128,
            progress_bar=False,
            overrides=TINY_PPO,
            **kwargs,
        )
    )


class RecordedProgress:
    """A :class:`baselines.experiments.progress.Progress` that keeps what it is told."""

    def __init__(self):
        self.phases: list[str] = []
        self.details: list[str] = []
        self.counts: list[int] = []

    def phase(self, text: str) -> None:
        self.phases.append(text)

    def detail(self, text: str) -> None:
        self.details.append(text)

    def throws(self, n: int) -> None:
        self.counts.append(n)

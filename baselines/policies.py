"""Any synthesizer as a one-step policy for ``BasketThrow-v0``, with SB3's interface.

A synthesizer (``LWRSynthesizer``, ``CoefficientInterpolator``, ``NearestExample``, ...)
maps a basket to a movement; :class:`SynthesisPolicy` maps an observation (the basket) to
the env's action that encodes that movement (``env.unwrapped.codec.encode_batch``), so that
``env.step(policy.predict(obs)[0])`` executes exactly the synthesized throw.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["SynthesisPolicy"]


class SynthesisPolicy:
    """A fitted synthesizer as a policy: ``predict(obs, deterministic=True) -> (action, None)``.

    Args:
        synthesizer: a fitted synthesizer (``synthesize_batch(goals (Q, 2))`` returning a
            :class:`synthesis.lwr.SynthesisBatch`) on the env's knots
            (``LWRSynthesizer(knots=env.unwrapped.knots)``).
        env: a ``BasketThrow-v0`` env (only its codec, ``env.unwrapped.codec``, is used).
        clip: clip movements that leave the action box instead of raising ``ValueError``
            (the count is kept in :attr:`n_clipped`).

    Observations are basket positions (x, z) (m), shape (2,) or (B, 2); actions are
    float32 of shape (7N+2,) or (B, 7N+2). Deterministic: ``deterministic`` is accepted for
    SB3 compatibility and ignored.
    """

    def __init__(self, synthesizer: Any, env: Any, clip: bool = True) -> None:
        if not hasattr(synthesizer, "synthesize_batch"):
            raise TypeError(
                f"synthesizer must have synthesize_batch(goals), got {type(synthesizer).__name__}"
            )
        knots = getattr(synthesizer, "knots", None)
        if knots is None:
            raise ValueError("fit the synthesizer (on the env's knots) before wrapping it")
        u = env.unwrapped
        self.codec = u.codec
        if np.shape(knots) != self.codec.knots.shape or not np.allclose(
            knots, self.codec.knots, atol=1e-12, rtol=0.0
        ):
            raise ValueError(
                "the synthesizer's knots differ from the env's: fit it with "
                "knots=env.unwrapped.codec.knots"
            )
        self.synthesizer = synthesizer
        self.clip = bool(clip)
        self.observation_space = u.observation_space
        self.action_space = u.action_space
        self.n_clipped = 0

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """The action(s) that encode the synthesized movement(s) for the basket(s) (m)."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        goals = obs[None] if single else obs
        if goals.ndim != 2 or goals.shape[1] != self.observation_space.shape[0]:
            raise ValueError(f"observation must have shape (2,) or (B, 2), got {obs.shape}")
        batch = self.synthesizer.synthesize_batch(goals)
        actions, clipped = self.codec.encode_batch(batch, clip=self.clip)
        self.n_clipped += int(clipped.sum())
        return (actions[0] if single else actions), None

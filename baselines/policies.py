"""Any synthesizer as a one-step policy for ``BasketThrow-v0``, with SB3's interface.

A synthesizer (``LWRSynthesizer``, ``CoefficientInterpolator``, ``NearestExample``, ...)
maps a basket to a movement; :class:`SynthesisPolicy` maps an observation (the basket) to
the env's action that encodes that movement (``env.unwrapped.encode``), so that
``env.step(policy.predict(obs)[0])`` executes exactly the synthesized throw.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["SynthesisPolicy", "decode_actions", "encode_batch"]


def _codec_bounds(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """Physical bounds (7N+2,) of the env's action entries (rad, rad, ..., s, -)."""
    u = env.unwrapped
    lo = np.concatenate(
        [np.repeat(u.joint_lower, u.n_basis), [u.duration_range[0], u.release_phase_range[0]]]
    )
    hi = np.concatenate(
        [np.repeat(u.joint_upper, u.n_basis), [u.duration_range[1], u.release_phase_range[1]]]
    )
    return lo, hi


def encode_batch(env: Any, batch: Any, clip: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Actions (Q, 7N+2) float32 of a :class:`synthesis.lwr.SynthesisBatch` on ``env``'s codec.

    Every movement inside the action box goes through ``env.unwrapped.encode`` (exact).
    A movement outside it (a coefficient beyond a joint limit, T or s_r outside their
    ranges) raises ``ValueError`` unless ``clip``, in which case its action is clipped to
    [-1, 1]. Returns the actions and a (Q,) bool array marking the clipped ones.
    """
    from synthesis.bspline import SplineMovement

    u = env.unwrapped
    lo, hi = _codec_bounds(env)
    n = len(batch)
    actions = np.zeros((n, *u.action_space.shape), dtype=np.float32)
    clipped = np.zeros(n, dtype=bool)
    for i in range(n):
        movement = SplineMovement(
            batch.knots,
            batch.coefficients[i],
            float(batch.durations[i]),
            float(batch.release_phases[i]),
        )
        try:
            actions[i] = u.encode(movement)
        except ValueError:
            if not clip:
                raise
            x = np.concatenate(
                [movement.coefficients.T.ravel(), [movement.duration, movement.release_phase]]
            )
            if not np.allclose(movement.knots, u.knots, rtol=0.0, atol=1e-12):
                raise
            actions[i] = np.clip(2.0 * (x - lo) / (hi - lo) - 1.0, -1.0, 1.0)
            clipped[i] = True
    return actions, clipped


def decode_actions(env: Any, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coefficients (Q, N, 7) (rad), durations (Q,) (s), release phases (Q,) of actions
    (Q, 7N+2), each decoded by ``env.unwrapped.decode`` (what ``env.step`` executes)."""
    u = env.unwrapped
    a = np.asarray(actions)
    if a.ndim != 2 or a.shape[1:] != u.action_space.shape:
        raise ValueError(f"actions must have shape (Q, {u.action_space.shape[0]}), got {a.shape}")
    movements = [u.decode(row) for row in a]
    return (
        np.stack([m.coefficients for m in movements]),
        np.array([m.duration for m in movements]),
        np.array([m.release_phase for m in movements]),
    )


class SynthesisPolicy:
    """A fitted synthesizer as a policy: ``predict(obs, deterministic=True) -> (action, None)``.

    Args:
        synthesizer: a fitted synthesizer (``synthesize_batch(goals (Q, 2))`` returning a
            :class:`synthesis.lwr.SynthesisBatch`) on the env's knots
            (``LWRSynthesizer(knots=env.unwrapped.knots)``).
        env: a ``BasketThrow-v0`` env (only its codec is used).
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
        if np.shape(knots) != u.knots.shape or not np.allclose(
            knots, u.knots, atol=1e-12, rtol=0.0
        ):
            raise ValueError(
                "the synthesizer's knots differ from the env's: fit it with "
                "knots=env.unwrapped.knots"
            )
        self.synthesizer = synthesizer
        self.env = env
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
        actions, clipped = encode_batch(self.env, batch, clip=self.clip)
        self.n_clipped += int(clipped.sum())
        return (actions[0] if single else actions), None

"""What a residual on T can do for the paper's LWR: :func:`timing_probe`.

LWR's throws at Q baskets are executed in physics (what ``env.step`` runs); the signed miss
along the throwing direction and its derivative with respect to T's action entry (a finite
difference) give the T correction that cancels each miss to first order (the "oracle"
residual). Executing LWR's actions with that correction measures how far one entry can
take LWR; its size is what the residual's scale has to cover.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from baselines.experiments.learning import physics_executor
from baselines.rl.residual import ResidualMap
from baselines.rl.residual_spec import ResidualSpec
from throw_env.codec import SplineActionCodec
from throw_env.task import goal_xyz, judge

__all__ = ["DEFAULT_STEP", "timing_probe"]

DEFAULT_STEP = 0.002
"""Finite-difference step on T's action entry (action units: 1.3 ms)."""


def _misses(codec: SplineActionCodec, actions: np.ndarray, goals: np.ndarray, n_threads: int):
    """(signed miss (Q, 3) (m): crossing point minus rim centre, error (Q,) (m)) in physics."""
    batch = codec.decode_batch(actions)
    world = goal_xyz(goals, "paper")
    r = physics_executor(n_threads)(goals, batch)
    ideal = judge(r.release_position, r.release_velocity, world, r.unstable, max_error=np.inf)
    return ideal.crossing_point - world, r.error_m


def timing_probe(
    goals: np.ndarray,
    spec: ResidualSpec | None = None,
    codec: SplineActionCodec | None = None,
    step: float = DEFAULT_STEP,
    n_threads: int = 2,
) -> dict[str, Any]:
    """LWR's misses at ``goals`` (Q, 2) (m) and the T corrections that cancel them.

    Args:
        goals: baskets in the paper's layout (m).
        spec: the base synthesizer and the scale the corrections are compared with
            (default: :class:`ResidualSpec`'s: the paper's LWR on 45 examples); its
            ``entries`` are not used.
        codec: the env's action codec (default: ``BasketThrow-v0``'s).
        step: finite-difference step on T's action entry (action units).
        n_threads: physics threads.

    Returns:
        ``lwr_mean_cm``, ``lwr_max_cm`` (its error), ``lateral_max_m`` (largest miss across
        the throwing plane), ``dx_da_t_m`` (min, max of d miss / d T entry, m per action
        unit), ``correction_mean``, ``correction_max`` (|T correction| in action units),
        ``scale`` and ``share_within_scale`` (the share of corrections within it),
        ``corrected_mean_cm``, ``corrected_max_cm`` (error with the correction, in physics).
    """
    if not (np.isfinite(step) and step > 0):
        raise ValueError(f"step must be a positive number (action units), got {step}")
    if codec is None:
        import gymnasium as gym

        import throw_env  # noqa: F401  (registers BasketThrow-v0)

        env = gym.make("BasketThrow-v0")
        codec = env.unwrapped.codec
        env.close()
    spec = ResidualSpec() if spec is None else spec
    duration = ResidualSpec(1.0, "duration", spec.grid, spec.method, spec.velocities, spec.design)
    residual = ResidualMap.for_codec(duration, codec)
    goals = np.asarray(goals, dtype=float)
    base = residual.base(goals)
    miss, error = _misses(codec, base, goals, n_threads)
    moved, _ = _misses(
        codec, residual.to_env(base, np.full((len(goals), 1), step)), goals, n_threads
    )
    slope = (moved[:, 0] - miss[:, 0]) / step
    correction = -miss[:, 0] / slope
    _, corrected = _misses(codec, residual.to_env(base, correction[:, None]), goals, n_threads)
    return {
        "n_goals": len(goals),
        "lwr_mean_cm": float(error.mean() * 100),
        "lwr_max_cm": float(error.max() * 100),
        "lateral_max_m": float(np.abs(miss[:, 1]).max()),
        "dx_da_t_m": [float(slope.min()), float(slope.max())],
        "correction_mean": float(np.abs(correction).mean()),
        "correction_max": float(np.abs(correction).max()),
        "scale": spec.scale,
        "share_within_scale": float(np.mean(np.abs(correction) <= spec.scale)),
        "corrected_mean_cm": float(corrected.mean() * 100),
        "corrected_max_cm": float(corrected.max() * 100),
    }

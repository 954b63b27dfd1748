"""The residual on the paper's synthesizer as an action map, and its base stored fitted.

:class:`ResidualMap` is the transform (:class:`~baselines.rl.transforms.ActionTransform`)
of a :class:`~baselines.rl.residual_spec.ResidualSpec`: the base synthesizer fitted on its
examples, and the map (basket, residual) -> env action. a = 0 gives the base's throw
exactly (the float32 base action is added 0.0 in float64 and cast back). The env wrapper
:class:`baselines.rl.residual.ResidualLWR` applies it in training (that module re-exports
it); a loaded agent acts through it here, a module light to import (numpy, scipy and the
synthesizers; no SB3, torch, MuJoCo or numba).

A residual agent's files hold its base fitted (:class:`FittedBase`): the LWR's examples'
goals, normal equations (banded Gram matrices and right-hand sides) and timing in
``<name>_base.npz`` beside its weights (:data:`BASE_SUFFIX`), named with its SHA-256 in
the record (``"residual_base"``). Loading installs them into the synthesizer as its ``fit``
does, so no example library is built (designing the 45 example throws on MuJoCo, or
reading them from the cache, and fitting them on the knots). An agent without that file
(a training run's record) refits the base from the library, as before.

:class:`FittedBase` synthesizes the paper's LWR (locally constant, Eq. 8's radii) in numpy
with the operations of the compiled kernel (:func:`synthesis._compiled.lwr_batch`), in the
same order, so its actions are the compiled engine's bit for bit without numba's start
(importing numba and loading or compiling its kernels: 1.5 s with numba's cache, 15 s
without, on the first predict); numpy's own engine (``synthesize_batch(engine="numpy")``)
differs from it in the last bits (1e-14). ``tests/baselines/test_agent_load.py`` checks the
equality on thousands of baskets.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from baselines.rl.residual_spec import ResidualSpec
from baselines.synthesizers import method_named
from synthesis.bspline import DEGREE, basis_count
from synthesis.goals import check_goals
from synthesis.lwr import LWRSynthesizer, SynthesisBatch
from synthesis.npz_io import Member, UntrustedFileError, read_arrays, read_regular_file
from synthesis.timing import check_synthesized_timing
from throw_env.codec import SplineActionCodec
from throw_env.demos import DESIGN_VERSION

__all__ = [
    "BASE_SUFFIX",
    "MAX_BASE_BYTES",
    "MAX_BASE_EXAMPLES",
    "FittedBase",
    "ResidualMap",
    "lwr_constant",
]

BASE_SUFFIX = "_base.npz"
"""A residual agent's base file is ``<name>_base.npz`` beside ``<name>.pt``."""
MAX_BASE_BYTES = 16 * 2**20
"""Largest base file read (16 MiB; the shipped agent's: 0.2 MB)."""
MAX_BASE_EXAMPLES = 10_000
"""Most examples a base file may hold."""
_MEMBERS = {
    "knots": Member("f", 1),
    "goals": Member("f", 2),
    "band": Member("f", 3),
    "rhs": Member("f", 3),
    "durations": Member("f", 1),
    "release_phases": Member("f", 1),
}
_CHUNK = 4096
"""Goals solved together by :func:`lwr_constant` (its arrays: ~20 kB per goal)."""


def lwr_constant(
    goals: np.ndarray,
    example_goals: np.ndarray,
    radii: np.ndarray,
    grams: np.ndarray,
    rhs: np.ndarray,
    n: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Locally constant LWR (Eq. 6 with Eq. 8's radii) at goals (Q, m), in numpy, with the
    operations of ``synthesis._compiled.lwr_batch`` (and its ``solve_lanes``) in their
    order, element by element: its solutions bit for bit.

    Args:
        goals: (Q, m) goals (m).
        example_goals: (K, m) the examples' goals (m), in the order of ``grams`` and ``rhs``.
        radii: (K,) their kernel radii (m).
        grams: (K, N*W) the examples' banded Gram matrices by columns (entry ``j W + d``
            is ``G[j + d, j]``); rhs: (K, N*D) their right-hand sides.
        n: N, the number of basis functions.

    Returns:
        (solutions (Q, N*D), no example carries weight (Q,), the system was positive
        definite (Q,)).
    """
    parts = [
        _lwr_chunk(goals[s : s + _CHUNK], example_goals, radii, grams, rhs, n)
        for s in range(0, len(goals), _CHUNK)
    ]
    return tuple(np.concatenate(p) for p in zip(*parts, strict=True))  # type: ignore[return-value]


def _lwr_chunk(goals, example_goals, radii, grams, rhs, n):
    q_n, width = len(goals), grams.shape[1] // n
    n_rhs = rhs.shape[1] // n
    order = np.argsort(example_goals[:, 0], kind="stable")  # the kernel's visiting order
    first = example_goals[order, 0]
    reach = radii.max()  # examples farther along the first coordinate are not visited
    lo = np.searchsorted(first, goals[:, 0] - reach)
    hi = np.searchsorted(first, goals[:, 0] + reach, side="right")
    band = np.zeros((q_n, grams.shape[1]))
    big = np.zeros((q_n, rhs.shape[1]))
    count = np.zeros(q_n, np.int64)
    for position, i in enumerate(order):  # Eqs. 7-9, each goal's examples in this order
        squared = np.zeros(q_n)
        for c in range(goals.shape[1]):
            diff = goals[:, c] - example_goals[i, c]
            squared = squared + diff * diff
        d = np.sqrt(squared) / radii[i]
        hit = (d < 1.0) & (lo <= position) & (position < hi)
        if not hit.any():
            continue
        t = 1.0 - d[hit] * d[hit] * d[hit]
        w = t * t * t
        band[hit] += w[:, None] * grams[i]
        big[hit] += w[:, None] * rhs[i]
        count[hit] += 1
    empty = count == 0
    band[np.ix_(empty, np.arange(0, grams.shape[1], width))] = 1.0  # an identity system
    band, big = band.T.copy(), big.T.copy()  # (N*W, Q), (N*D, Q): one goal per lane
    ok = np.ones(q_n, bool)
    inverse = np.empty((n, q_n))
    u = width - 1
    for j in range(n):  # banded Cholesky, forward substitution fused
        col = j * width
        pivot = band[col].copy()
        bad = ~(pivot > 0.0)
        ok &= ~bad
        pivot[bad] = 1.0
        pivot = np.sqrt(pivot)
        band[col] = pivot
        inverse[j] = 1.0 / pivot
        last = min(u, n - 1 - j)
        for d in range(1, last + 1):
            band[col + d] *= inverse[j]
        for c in range(1, last + 1):
            target = (j + c) * width - c
            for a in range(c, last + 1):
                band[target + a] -= band[col + a] * band[col + c]
        rows = slice(j * n_rhs, (j + 1) * n_rhs)
        big[rows] *= inverse[j]
        for d in range(1, last + 1):
            big[(j + d) * n_rhs : (j + d + 1) * n_rhs] -= band[col + d] * big[rows]
    for j in range(n - 1, -1, -1):  # back substitution
        col = j * width
        rows = slice(j * n_rhs, (j + 1) * n_rhs)
        for d in range(1, min(u, n - 1 - j) + 1):
            big[rows] -= band[col + d] * big[(j + d) * n_rhs : (j + d + 1) * n_rhs]
        big[rows] *= inverse[j]
    return big.T.copy(), empty, ok


class FittedBase:
    """A fitted base synthesizer as a policy over baskets: ``predict(baskets) -> (env
    actions, None)``, as :class:`~baselines.policies.SynthesisPolicy` gives them (movements
    clipped into the action box), without an env.

    Args:
        synthesizer: the fitted synthesizer, on ``codec``'s knots.
        codec: the env's action codec.

    Attributes:
        synthesizer, codec: as given.
        exact: whether :func:`lwr_constant` solves it (a locally constant LWR with Eq. 8's
            radii); else its own ``synthesize_batch`` does.
    """

    def __init__(self, synthesizer: Any, codec: SplineActionCodec) -> None:
        knots = getattr(synthesizer, "knots", None)
        if knots is None or not np.array_equal(knots, codec.knots):
            raise ValueError("the base synthesizer is not fitted on the codec's knots")
        self.synthesizer = synthesizer
        self.codec = codec
        self.exact = (
            isinstance(synthesizer, LWRSynthesizer)
            and synthesizer.local == "constant"
            and synthesizer.radius_rule == "nearest"
        )

    @classmethod
    def fit(cls, spec: ResidualSpec, codec: SplineActionCodec) -> FittedBase:
        """The base of ``spec`` fitted on its example library (built, or read from its
        cache: ``throw_env.demos.make_library``)."""
        from throw_env.demos import make_library

        library = make_library(spec.grid, space="joint")
        return cls(method_named(spec.method).fitted(spec.velocities, codec.knots, library), codec)

    # ------------------------------------------------------------------ files
    def write(self, path: str | Path) -> str:
        """Write the fitted LWR's state to ``path`` (an ``.npz`` of float64 arrays, written
        atomically); return the file's SHA-256.

        Raises:
            ValueError: for a base that is not an LWR synthesizer.
        """
        import io

        from baselines.outputs import write_bytes

        s = self.synthesizer
        if not isinstance(s, LWRSynthesizer):
            raise ValueError(f"only an LWR base is stored fitted, not {type(s).__name__}")
        k, n = len(s.goals), basis_count(s.knots)
        state = {
            "knots": s.knots,
            "goals": s.goals,
            "band": s._grams.reshape(k, DEGREE + 1, n),
            "rhs": s._rhs.reshape(k, n, s.n_dof),
            "durations": s._durations,
            "release_phases": s._release_phases,
        }
        buffer = io.BytesIO()
        np.savez(
            buffer, allow_pickle=False, **{k: np.asarray(v, np.float64) for k, v in state.items()}
        )
        write_bytes(path, buffer.getvalue())
        return hashlib.sha256(buffer.getvalue()).hexdigest()

    @classmethod
    def read(
        cls,
        path: str | Path,
        spec: ResidualSpec,
        codec: SplineActionCodec,
        sha256: str | None = None,
    ) -> FittedBase:
        """The base of ``spec`` on ``codec`` from the file :meth:`write` wrote, read as
        untrusted bytes (:mod:`synthesis.npz_io`: sizes, dtypes and shapes from the
        headers before anything is allocated, nothing unpickled) and installed into the
        synthesizer ``spec.method`` makes as its ``fit`` installs its examples.

        Raises:
            ValueError: naming the file, for anything but float64 arrays of the method's
                LWR within :data:`MAX_BASE_BYTES` on the codec's knots (at most
                :data:`MAX_BASE_EXAMPLES` examples, finite, of the codec's size), a SHA-256
                other than ``sha256``, or examples the synthesizer refuses (two goals the
                same, a degenerate span).
        """
        path = Path(path)
        try:
            raw = read_regular_file(path, MAX_BASE_BYTES)
            if sha256 is not None and hashlib.sha256(raw).hexdigest() != sha256:
                raise UntrustedFileError("it is not the one its record names (SHA-256)")
            arrays = read_arrays(raw, _MEMBERS, MAX_BASE_BYTES)
        except UntrustedFileError as exc:
            raise ValueError(f"{path}: not a residual base file: {exc}") from None
        except (OSError, MemoryError):
            raise
        except Exception as exc:  # anything else the bytes provoke (zipfile, zlib)
            raise ValueError(
                f"{path}: not a residual base file ({type(exc).__name__}: {exc})"
            ) from None
        synthesizer = method_named(spec.method).make(spec.velocities, codec.knots)
        if not isinstance(synthesizer, LWRSynthesizer):
            raise ValueError(f"{path}: the residual's base {spec.method!r} is not stored fitted")
        try:
            _check_state(arrays, codec)
            synthesizer._install(  # what fit() installs, from the stored arrays
                arrays["goals"],
                arrays["band"],
                arrays["rhs"],
                arrays["durations"],
                arrays["release_phases"],
            )
        except (KeyError, ValueError) as exc:
            raise ValueError(f"{path}: not a residual base file: {exc}") from None
        return cls(synthesizer, codec)

    # ------------------------------------------------------------------ acting
    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """The env's actions (D,) or (B, D) float32 encoding the synthesized movements for
        baskets (2,) or (B, 2) (m) (movements leaving the action box clipped into it).

        Raises:
            ValueError: for baskets of another shape, non-finite, outside the examples'
                hull, or where the synthesis fails (as ``synthesize_batch``).
        """
        goals, single = check_goals(
            np.asarray(observation, dtype=np.float64), self.synthesizer.goal_dim
        )
        batch = self._synthesize(goals) if self.exact else self.synthesizer.synthesize_batch(goals)
        actions, _ = self.codec.encode_batch(batch, clip=True)
        return (actions[0] if single else actions), None

    def _synthesize(self, goals: np.ndarray) -> SynthesisBatch:
        """``synthesize_batch(goals)`` of the locally constant LWR, by :func:`lwr_constant`."""
        s = self.synthesizer
        local = s.domain.to_local(goals)
        s.domain.require_inside(goals, local)
        n = basis_count(s.knots)
        coef, empty, ok = lwr_constant(
            np.ascontiguousarray(goals), s.goals, s.radii, s._gram_columns, s._rhs, n
        )
        if np.any(empty):
            raise ValueError("no example carries weight at some goal (kernel support is empty)")
        if not np.all(ok):
            from synthesis._banded import not_positive_definite

            raise not_positive_definite(int(np.count_nonzero(~ok)), len(goals))
        durations, phases = s.timing.predict_local(local)
        check_synthesized_timing(durations, phases, goals)
        return SynthesisBatch(s.knots, coef.reshape(len(goals), n, s.n_dof), durations, phases)


def _check_state(arrays: dict[str, np.ndarray], codec: SplineActionCodec) -> None:
    """Raise ValueError unless ``arrays`` are a fitted LWR's on ``codec``'s knots."""
    missing = sorted(set(_MEMBERS) - set(arrays))
    if missing:
        raise ValueError(f"it lacks {missing}")
    if any(a.dtype != np.float64 for a in arrays.values()):
        raise ValueError("its arrays must be float64")
    if not np.array_equal(arrays["knots"], codec.knots):
        raise ValueError("its knots are not the agent's codec's")
    k = len(arrays["goals"])
    n, d = basis_count(codec.knots), len(codec.joint_lower)
    shapes = {
        "goals": (k, 2),
        "band": (k, DEGREE + 1, n),
        "rhs": (k, n, d),
        "durations": (k,),
        "release_phases": (k,),
    }
    wrong = {key: arrays[key].shape for key, shape in shapes.items() if arrays[key].shape != shape}
    if wrong or not 2 <= k <= MAX_BASE_EXAMPLES:
        raise ValueError(
            f"shapes {wrong or {'goals': arrays['goals'].shape}}; expected {shapes} with "
            f"2 <= K <= {MAX_BASE_EXAMPLES}"
        )
    if not all(np.isfinite(a).all() for a in arrays.values()):
        raise ValueError("it holds NaN or infinity")


class ResidualMap:
    """The fitted base synthesizer and the map (basket, residual) -> env action.

    Args:
        spec: the residual's settings.
        env: a ``BasketThrow-v0`` env (only its codec and spaces are used).

    Raises:
        ValueError: if this package's example design is not the one ``spec`` names.

    Attributes:
        spec, codec, indices: the settings, the env's codec, the corrected entries.
        base_policy: the fitted synthesizer as a policy of baskets
            (:class:`~baselines.policies.SynthesisPolicy`, or :class:`FittedBase` for
            :meth:`for_agent`).
        action_space, env_action_shape: ``Box(-1, 1, (d,), float32)`` and ``(D,)``.
    """

    def __init__(self, spec: ResidualSpec, env: gym.Env) -> None:
        from baselines.policies import SynthesisPolicy
        from throw_env.demos import make_library

        codec = env.unwrapped.codec
        _check_spec(spec)
        library = make_library(spec.grid, space="joint")
        synth = method_named(spec.method).fitted(spec.velocities, codec.knots, library)
        self._setup(spec, codec, SynthesisPolicy(synth, env))

    def _setup(self, spec: ResidualSpec, codec: SplineActionCodec, base_policy: Any) -> None:
        self.spec = spec
        self.codec: SplineActionCodec = codec
        self.base_policy = base_policy
        self.indices = spec.indices(codec)
        self.env_action_shape = (codec.size,)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (len(self.indices),), np.float32)

    @classmethod
    def for_codec(cls, spec: ResidualSpec, codec: SplineActionCodec) -> ResidualMap:
        """The map on the env of ``codec`` (a probe ``BasketThrow-v0`` made and closed)."""
        import throw_env  # noqa: F401  (registers BasketThrow-v0)
        from baselines.rl.defaults import ENV_ID

        env = gym.make(
            ENV_ID,
            knots=np.array(codec.knots),
            duration_range=codec.duration_range,
            release_phase_range=codec.release_phase_range,
        )
        try:
            if env.unwrapped.codec != codec:
                raise ValueError(f"no BasketThrow-v0 has the codec {codec}")
            return cls(spec, env)
        finally:
            env.close()

    @classmethod
    def for_agent(
        cls, spec: ResidualSpec, codec: SplineActionCodec, base: FittedBase | None = None
    ) -> ResidualMap:
        """The map of a loaded agent: on ``codec``, its base ``base`` (read from the
        agent's base file), or fitted from the example library if None; no env is made."""
        _check_spec(spec)
        self = cls.__new__(cls)
        self._setup(spec, codec, FittedBase.fit(spec, codec) if base is None else base)
        return self

    def base(self, observations: np.ndarray) -> np.ndarray:
        """The base synthesizer's actions (B, D) float32 for baskets (B, 2) (m)."""
        return self.base_policy.predict(np.atleast_2d(observations))[0]

    def to_env(self, base: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """Env actions (B, D) float32: ``base`` (B, D) plus ``scale`` times the residual
        (B, d), clipped to [-1, 1] (both)."""
        a = np.clip(np.asarray(residual, dtype=np.float64).reshape(len(base), -1), -1.0, 1.0)
        if a.shape[1] != len(self.indices):
            raise ValueError(f"the residual has {a.shape[1]} entries, expected {len(self.indices)}")
        out = np.asarray(base, dtype=np.float64).copy()
        out[:, self.indices] += self.spec.scale * a
        return np.clip(out, -1.0, 1.0).astype(np.float32)

    def __call__(self, observations: np.ndarray | None, actions: np.ndarray) -> np.ndarray:
        """Env actions (B, D) float32: the base synthesizer's for the baskets
        ``observations`` (B, 2) (m) plus the residuals ``actions`` (B, d)."""
        if observations is None:
            raise RuntimeError("call reset() before step(): the residual needs the basket")
        return self.to_env(self.base(observations), actions)


def _check_spec(spec: Any) -> None:
    if not isinstance(spec, ResidualSpec):
        raise TypeError(f"spec must be a ResidualSpec, got {type(spec).__name__}")
    if spec.design != DESIGN_VERSION:
        raise ValueError(
            f"the residual was learned on LWR of the example design {spec.design!r}; this "
            f"package designs {DESIGN_VERSION!r}: the base throws would differ"
        )

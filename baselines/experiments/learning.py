"""A synthesizer that learns from its own throws, by hindsight relabeling.

Every executed throw is an exact example for the basket it actually reached. In the
paper's layout a throw whose ball, flying from its *physics* release state, comes down
through height z at (x', y') reaches the basket (x', z) exactly when y' = 0; the arm
throws in the plane y = 0, so y' is zero to rounding (below 1e-16 m). The loop:

1. start from the designed examples of a grid (locally linear LWR on the env's knots, the
   ``"knn"`` kernel radius rule, which leaves no holes on scattered examples);
2. each round, synthesize ``round_size`` throws at baskets drawn at random over the area
   (or, with ``active``, where the expected error is largest: :mod:`.learning_active`)
   and execute them in physics (:func:`throw_env.batch.evaluate_movements`);
3. relabel every throw (:func:`.relabeling.relabel`) with the crossing at its *aimed
   basket's height* and add it, as it was executed (its spline coefficients on the env's
   knots, T and s_r), to the synthesizer (:meth:`synthesis.lwr.LWRSynthesizer.extend`:
   exact, no resampling, only the new examples' normal equations are computed);
4. judge the synthesizer on a fixed held-out set of baskets in physics (the learning curve;
   those throws are measurements and are never learned from).

Why the aimed height only: a throw also passes exactly through every other height of its
descending branch, but at those goals its movement belongs to another family of throws (a
steeper or flatter entry than the synthesizer's own throws there); neighbouring examples
from different families make the local linear model fit a gradient that is not there
(``relabel_offsets`` adds such crossings; what they did to the held-out error:
``docs/design_notes.md``, "Learning from throws").

On a robot (``LearningSettings.robot``, e.g. ``"realistic"``) the loop is the one a real
robot can run: it starts from the designed examples *coached* on that robot instance
(:func:`throw_env.demos.coaching.coach_library`); it relabels each throw with its *measured*
landing, the crossing at the aimed height plus the robot's perception noise, since a robot
never knows its release state; and a throw that leaves the throwing plane (a robot's
systematic lateral error) is kept as the example of its in-plane landing, as a 2-D goal
cannot say more. The held-out baskets are thrown at as the robot perceives them and judged
at the true ones. Every random effect is seeded by the settings' seed and the round, so a
resumed run is the uninterrupted one.

With ``learn_by="aim"`` the throws do not become examples: the start synthesizer is kept
and its systematic miss is learned from the measured landings as a smooth aim offset
(:mod:`.aim_model`), which averages a robot's spread over many throws where a relabeled
example would carry all of it.

A run's folder (:mod:`.learning_run`) is saved atomically after every round, and a rerun
continues it exactly.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from baselines.experiments.aim_model import AimedSynthesizer, AimModel
from baselines.experiments.relabeling import PLANE_TOLERANCE, Relabeled, relabel
from synthesis.examples import SplineExamples
from synthesis.kernel import knn_radii
from synthesis.library import MovementLibrary
from synthesis.lwr import LWRSynthesizer, SynthesisBatch
from synthesis.timing import TimingModel
from throw_env.robot import PRESETS, RobotInstance, get_robot
from throw_env.task import PAPER_AREA, SUCCESS_RADIUS, Area

__all__ = [
    "LEARN_BY",
    "LearningSettings",
    "RoundResult",
    "ThrowLog",
    "evaluate",
    "fitted_synthesizer",
    "kernel_radius",
    "learned_synthesizer",
    "make_synthesizer",
    "measured",
    "perceived",
    "physics_executor",
    "round_baskets",
    "synthesizer_settings",
    "throw_round",
]

LEARN_BY = ("relabel", "aim")
"""What a run's throws teach (:class:`LearningSettings`' ``learn_by``)."""


@dataclass(frozen=True)
class LearningSettings:
    """Everything that decides a learning run's throws (SI units).

    Attributes:
        start_grid: spacing (m) of the designed start examples (1.0: 15, 0.5: 45).
        seed: seed of the held-out baskets (``PAPER_AREA.sample(default_rng(seed), n)``)
            and of the learning baskets (``default_rng([seed, 1, round])``).
        round_size: throws per round; the synthesizer is extended after each round.
        n_held_out: held-out baskets of the learning curve.
        active: choose each round's baskets where the expected error is largest
            (:func:`.learning_active.active_baskets`) instead of at random.
        n_candidates: active learning: random candidate baskets per round.
        kernel_scale: the LWR's kernel factor (h(q) = scale * distance to the k-th
            nearest example).
        radius_neighbours: k of the ``"knn"`` kernel radius rule.
        relabel_offsets: heights (m) relative to the aimed basket's at which each throw
            is relabeled (``(0.0,)``: the aimed height only, the recommended choice).
        timing_smoothing: the timing model's smoothing
            (:class:`synthesis.timing.TimingModel`); a robot's measured examples are noisy,
            and an unsmoothed fit of their T and s_r swings between neighbours.
        robot: who throws (a :data:`throw_env.robot.PRESETS` name; see the module).
        robot_seed: which instance of that robot.
        learn_by: what the throws teach: ``"relabel"`` extends the synthesizer with every
            relabeled throw (the method above); ``"aim"`` keeps the start synthesizer and
            learns its systematic miss as a smooth aim offset
            (:class:`.aim_model.AimModel`), which averages a robot's spread over the
            throws instead of giving it to each example. ``"aim"`` throws at random
            baskets (``active`` needs examples that grow).
        aim_bandwidth: ``"aim"``: the aim model's kernel bandwidth (m).
    """

    start_grid: float = 1.0
    seed: int = 0
    round_size: int = 50
    n_held_out: int = 500
    active: bool = False
    n_candidates: int = 4000
    kernel_scale: float = 1.1
    radius_neighbours: int = 6
    relabel_offsets: tuple[float, ...] = field(default=(0.0,))
    timing_smoothing: float = 1e-6
    robot: str = "ideal"
    robot_seed: int = 0
    learn_by: str = "relabel"
    aim_bandwidth: float = 0.8

    def __post_init__(self) -> None:
        object.__setattr__(self, "relabel_offsets", tuple(float(v) for v in self.relabel_offsets))
        if self.round_size < 1 or self.n_held_out < 1 or self.n_candidates < self.round_size:
            raise ValueError("round_size, n_held_out >= 1 and n_candidates >= round_size needed")
        if not self.kernel_scale > 1:
            raise ValueError("kernel_scale must exceed 1 (else the k-th neighbour has no weight)")
        if not self.relabel_offsets:
            raise ValueError("relabel_offsets needs at least one height")
        if self.robot not in PRESETS:
            raise ValueError(f"unknown robot {self.robot!r}; presets: {', '.join(PRESETS)}")
        if self.learn_by not in LEARN_BY:
            raise ValueError(f"learn_by must be one of {LEARN_BY}, got {self.learn_by!r}")
        if self.learn_by == "aim" and (self.active or self.relabel_offsets != (0.0,)):
            raise ValueError(
                "learn_by='aim' throws at random baskets and measures each landing at its "
                "aimed height: active and relabel_offsets other than (0.0,) need relabeling"
            )
        if not (np.isfinite(self.aim_bandwidth) and self.aim_bandwidth > 0):
            raise ValueError(f"aim_bandwidth must be positive (m), got {self.aim_bandwidth}")

    @property
    def on_robot(self) -> bool:
        """Whether a robot other than the ideal one throws."""
        return not get_robot(self.robot).is_ideal

    def robot_instance(self) -> RobotInstance | None:
        """The robot instance that throws (None: the ideal robot)."""
        return get_robot(self.robot).executing_instance(int(self.robot_seed))

    def to_dict(self) -> dict[str, Any]:
        """JSON-serializable form."""
        out = asdict(self)
        out["relabel_offsets"] = list(self.relabel_offsets)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LearningSettings:
        """The inverse of :meth:`to_dict`."""
        return cls(**{**data, "relabel_offsets": tuple(data.get("relabel_offsets", (0.0,)))})


def synthesizer_settings(settings: LearningSettings, knots: np.ndarray) -> dict[str, Any]:
    """The synthesizer's settings as JSON-serializable keyword arguments, knots included
    (:func:`make_synthesizer` rebuilds it)."""
    timing = TimingModel(smoothing=settings.timing_smoothing)
    return {
        "class": "synthesis.lwr.LWRSynthesizer",
        "local": "linear",
        "velocities": True,
        "kernel_scale": settings.kernel_scale,
        "radius_rule": "knn",
        "radius_neighbours": settings.radius_neighbours,
        "velocity_weight": 1e-2,
        "spline_rate": 500.0,
        "timing": {
            "density": timing.density,
            "smoothing": timing.smoothing,
            "knot_spacing": timing.knot_spacing,
        },
        "knots": [float(k) for k in knots],
    }


def make_synthesizer(settings: dict[str, Any]) -> LWRSynthesizer:
    """An unfitted :class:`LWRSynthesizer` from :func:`synthesizer_settings`' dictionary.

    Raises:
        ValueError: if the settings name another class.
    """
    kwargs = dict(settings)
    if kwargs.pop("class", None) != "synthesis.lwr.LWRSynthesizer":
        raise ValueError("the settings are not those of a synthesis.lwr.LWRSynthesizer")
    timing = TimingModel(**kwargs.pop("timing"))
    knots = np.asarray(kwargs.pop("knots"), dtype=float)
    return LWRSynthesizer(knots=knots, timing=timing, **kwargs)


def round_baskets(settings: LearningSettings, round_index: int, area: Area) -> np.ndarray:
    """The random baskets (round_size, 2) (m) of round ``round_index`` (0-based)."""
    rng = np.random.default_rng([settings.seed, 1, round_index])
    return area.sample(rng, settings.round_size)


@dataclass
class ThrowLog:
    """Every executed learning throw, in order (n throws, H relabel heights, SI units).

    Attributes:
        round: (n,) round index of each throw.
        aimed: (n, 2) the basket the synthesizer was asked for (m): the round's basket, or
            with an aim model (``learn_by="aim"``) that basket's aim.
        error_m: (n,) physics error at the round's basket (m).
        reached: (n, H, 2) the basket reached, relabeled at each height of
            ``relabel_offsets`` (m).
        valid: (n, H) whether that relabeled goal is an exact example
            (:class:`.relabeling.Relabeled`).
        coefficients: (n, N, D) the executed spline (rad), on the env's knots.
        durations, release_phases: (n,) T (s) and s_r of each throw.
        kernel_radius_m: (n,) the synthesizer's kernel radius at the aimed basket when the
            throw was made (m).
    """

    round: np.ndarray
    aimed: np.ndarray
    error_m: np.ndarray
    reached: np.ndarray
    valid: np.ndarray
    coefficients: np.ndarray
    durations: np.ndarray
    release_phases: np.ndarray
    kernel_radius_m: np.ndarray

    @classmethod
    def empty(cls, n_heights: int, n_basis: int, n_dof: int) -> ThrowLog:
        """A log of no throws."""
        return cls(
            np.zeros(0, np.int64),
            np.zeros((0, 2)),
            np.zeros(0),
            np.zeros((0, n_heights, 2)),
            np.zeros((0, n_heights), bool),
            np.zeros((0, n_basis, n_dof)),
            np.zeros(0),
            np.zeros(0),
            np.zeros(0),
        )

    def __len__(self) -> int:
        return len(self.round)

    def arrays(self) -> dict[str, np.ndarray]:
        """The fields by name."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__}

    def appended(self, other: ThrowLog) -> ThrowLog:
        """This log followed by ``other``."""
        mine, theirs = self.arrays(), other.arrays()
        return ThrowLog(**{k: np.concatenate([mine[k], theirs[k]]) for k in mine})

    def head(self, n: int) -> ThrowLog:
        """The first ``n`` throws."""
        return ThrowLog(**{k: v[:n] for k, v in self.arrays().items()})

    def aim_model(self, bandwidth: float) -> AimModel:
        """The :class:`.aim_model.AimModel` (``bandwidth`` m) of the valid throws: how far
        beyond its aim each landed, measured at its aimed height."""
        valid = self.valid[:, 0]
        offsets = self.reached[valid, 0, 0] - self.aimed[valid, 0]
        return AimModel(self.aimed[valid], offsets, bandwidth)

    def examples(self, knots: np.ndarray, dof_names: tuple[str, ...]) -> SplineExamples:
        """The valid (throw, height) pairs as spline examples for the baskets reached,
        throw by throw."""
        throw, height = np.nonzero(self.valid)
        return SplineExamples(
            knots,
            self.reached[throw, height],
            self.coefficients[throw],
            self.durations[throw],
            self.release_phases[throw],
            dof_names,
            {"made_by": "hindsight relabeling of executed throws"},
        )


Executor = Callable[..., Any]
"""``execute(goals, batch)`` runs movements at baskets (Q, 2) in physics and returns a
:class:`throw_env.batch.BatchResult`; on a robot it is called with ``seed=`` (an int) too."""


def physics_executor(n_threads: int = 2, robot: str = "ideal", robot_seed: int = 0) -> Executor:
    """:func:`throw_env.batch.evaluate_movements` on ``n_threads`` threads, by instance
    ``robot_seed`` of ``robot`` (its random effects seeded by ``seed``)."""

    def run(goals: np.ndarray, batch: SynthesisBatch, seed: int = 0) -> Any:
        from throw_env.batch import evaluate_movements

        return evaluate_movements(
            goals,
            batch.coefficients,
            batch.durations,
            batch.release_phases,
            batch.knots,
            n_threads=n_threads,
            robot=robot,
            robot_seed=robot_seed,
            seed=seed,
        )

    return run


def _draw_seed(settings: LearningSettings, *key: int) -> int:
    """A seed of the run's random effects for ``key`` (a purpose and a round)."""
    return int(np.random.default_rng([settings.seed, 3, *key]).integers(2**63))


def _robot_throws(
    execute: Executor,
    settings: LearningSettings,
    goals: np.ndarray,
    batch: SynthesisBatch,
    *key: int,
) -> Any:
    """``execute`` on the run's robot: the ideal robot's call, or one seeded by ``key``."""
    if not settings.on_robot:
        return execute(goals, batch)
    return execute(goals, batch, seed=_draw_seed(settings, *key))


def measured(instance: RobotInstance, points: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Points (Q, 2) (m), e.g. landings, as robot ``instance`` measures them (its perception
    noise drawn from ``rng``)."""
    return instance.observe(points, rng)  # one draw per coordinate, row by row


def perceived(
    instance: RobotInstance | None, baskets: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Baskets (Q, 2) (m) as robot ``instance`` perceives them (None: exactly), kept in the
    paper's area as the env keeps them."""
    if instance is None:
        return baskets
    return np.clip(measured(instance, baskets, rng), PAPER_AREA.low, PAPER_AREA.high)


@dataclass(frozen=True)
class RoundResult:
    """A round's new throws and the time it took (s)."""

    throws: ThrowLog
    synthesis_s: float
    physics_s: float


def throw_round(
    synthesizer: LWRSynthesizer,
    baskets: np.ndarray,
    round_index: int,
    settings: LearningSettings,
    execute: Executor,
    aim: AimModel | None = None,
) -> RoundResult:
    """Synthesize and execute throws at ``baskets`` (Q, 2) (m), each synthesized at its
    ``aim`` (None: at the basket), and relabel each at every height of
    ``settings.relabel_offsets`` above its aim."""
    t0 = time.perf_counter()
    aims = baskets if aim is None else aim.aims_for(baskets)
    radius = kernel_radius(synthesizer, aims)
    batch = synthesizer.synthesize_batch(aims)
    t1 = time.perf_counter()
    result = _robot_throws(execute, settings, baskets, batch, 0, round_index)
    t2 = time.perf_counter()
    instance = settings.robot_instance()
    hind = [
        relabel(
            result.release_position,
            result.release_velocity,
            aims,
            result.unstable,
            height_offset=offset,
            plane_tolerance=PLANE_TOLERANCE if instance is None else np.inf,
        )
        for offset in settings.relabel_offsets
    ]
    if instance is not None:  # the robot measures each landing with its perception noise
        rng = np.random.default_rng(_draw_seed(settings, 1, round_index))
        # not kept in the area: a landing outside it is an example there (clipping would pile
        # examples onto one edge point, where the local linear fit has no slope)
        hind = [Relabeled(measured(instance, h.goals, rng), h.valid, h.off_plane_m) for h in hind]
    log = ThrowLog(
        np.full(len(baskets), round_index, np.int64),
        np.asarray(aims, dtype=float),
        np.asarray(result.error_m, dtype=float),
        np.stack([h.goals for h in hind], axis=1),
        np.stack([h.valid for h in hind], axis=1),
        batch.coefficients,
        batch.durations,
        batch.release_phases,
        radius,
    )
    return RoundResult(log, t1 - t0, t2 - t1)


def kernel_radius(synthesizer: LWRSynthesizer, goals: np.ndarray) -> np.ndarray:
    """The ``"knn"`` kernel radius (Q,) (m) of a fitted synthesizer at goals (Q, 2) (m)."""
    tree = cKDTree(synthesizer.goals)
    return knn_radii(tree, goals, synthesizer.kernel_scale, synthesizer.radius_neighbours)


def evaluate(
    synthesizer: LWRSynthesizer,
    baskets: np.ndarray,
    execute: Executor,
    settings: LearningSettings | None = None,
    round_index: int = 0,
) -> dict[str, float]:
    """The held-out physics errors of ``synthesizer`` at baskets (Q, 2) (m): mean, median
    and max (cm), success rate (fraction, error < :data:`SUCCESS_RADIUS`); on the robot of
    ``settings``, thrown at the baskets as it perceives them after round ``round_index``."""
    settings = settings or LearningSettings()
    instance = settings.robot_instance()
    rng = np.random.default_rng(_draw_seed(settings, 2, round_index))
    batch = synthesizer.synthesize_batch(perceived(instance, baskets, rng))
    result = _robot_throws(execute, settings, baskets, batch, 3, round_index)
    e = np.asarray(result.error_m) * 100.0
    return {
        "mean_cm": float(e.mean()),
        "median_cm": float(np.median(e)),
        "max_cm": float(e.max()),
        "success_rate": float(np.mean(np.asarray(result.error_m) < SUCCESS_RADIUS)),
    }


def learned_synthesizer(
    settings: LearningSettings,
    synthesizer_settings: dict[str, Any],
    library: MovementLibrary,
    log: ThrowLog,
) -> LWRSynthesizer | AimedSynthesizer:
    """The run's synthesizer after the throws of ``log``: the one of
    ``synthesizer_settings`` fitted on the start ``library``, extended by the relabeled
    throws (``learn_by="relabel"``) or aimed by their :class:`.aim_model.AimModel`
    (``"aim"``)."""
    if settings.learn_by == "aim":
        start = fitted_synthesizer(synthesizer_settings, library, None)
        return AimedSynthesizer(start, log.aim_model(settings.aim_bandwidth))
    knots = np.asarray(synthesizer_settings["knots"], dtype=float)
    return fitted_synthesizer(synthesizer_settings, library, log.examples(knots, library.dof_names))


def fitted_synthesizer(
    settings: dict[str, Any], library: MovementLibrary, examples: SplineExamples | None
) -> LWRSynthesizer:
    """The synthesizer of ``settings`` fitted on the start ``library`` and extended by the
    relabeled ``examples`` (if any)."""
    synthesizer = make_synthesizer(settings).fit(library)
    if examples is not None and examples.n_examples:
        synthesizer.extend(examples)
    return synthesizer

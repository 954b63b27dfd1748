"""A training run's settings, in one place: :class:`TrainConfig` (the fields are
:func:`~baselines.rl.train.train`'s argument, the flags of ``scripts/train_rl.py``
(:func:`add_arguments`) and, for ``n_timesteps`` and ``n_envs``, the YAML file's keys);
:func:`resolve_config` derives from it and the YAML file what the run acts through
(:class:`TrainSetup`). Also the fixed evaluation baskets (:func:`eval_baskets`), the
smaller action spaces (:func:`coarse_knots`) and the run's length in whole rollouts
(:func:`rollout_throws`, :func:`target_timesteps`).

Importing it is light (the project's defaults: no numpy, SB3, torch, scipy or MuJoCo),
so ``basket-throw train --help``, which builds its flags from :class:`TrainConfig`, starts
at once; what a run needs is imported where it is used."""

from __future__ import annotations

import argparse
import math
import typing
from dataclasses import KW_ONLY, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from baselines.rl.defaults import (
    AGENT_ENV_IDS,
    DEFAULT_GRID,
    DEFAULT_MARGIN,
    DEFAULT_MIN_HALF_WIDTH,
    ENV_ID,
    LIBRARY_BOX,
    RESIDUAL_LWR,
    VEC_ENVS,
)
from baselines.rl.hyperparams import (
    ALGO_NAMES,
    algo_class,
    check_algo,
    env_wrappers,
    load_hyperparams,
)

if TYPE_CHECKING:
    import numpy as np
    from stable_baselines3.common.base_class import BaseAlgorithm

    from baselines.rl.residual_spec import ResidualSpec
    from throw_env.codec import ActionBox, SplineActionCodec

__all__ = [
    "EVAL_SEED",
    "N_EVAL_BASKETS",
    "TrainConfig",
    "TrainSetup",
    "add_arguments",
    "coarse_knots",
    "config_from_arguments",
    "eval_baskets",
    "resolve_config",
    "rollout_throws",
    "target_timesteps",
    "transform_settings",
]
N_EVAL_BASKETS = 200
"""Number of fixed evaluation baskets during training."""
EVAL_SEED = 12345
"""Seed of the fixed evaluation baskets (not the comparison's goals)."""


def eval_baskets(n: int = N_EVAL_BASKETS, seed: int = EVAL_SEED) -> np.ndarray:
    """(n, 2) baskets (x, z) (m) drawn uniformly over the paper's area from ``seed``."""
    import numpy as np

    from throw_env.task import PAPER_AREA

    return PAPER_AREA.sample(np.random.default_rng(seed), int(n))


def coarse_knots(n_interior: int, grid: float = DEFAULT_GRID) -> np.ndarray:
    """A knot vector with at most ``n_interior`` interior knots for a smaller action space:
    the common knots of the ``grid`` (m) joint-space examples, selected with that cap
    (Section III-A); the action then has 7 (n_interior + 6) + 2 entries.

    Read from the on-disk cache when it holds the selection
    (:mod:`baselines.rl.setup_cache`; equal to a fresh one bit for bit)."""
    from baselines.rl.setup_cache import cached_arrays

    if int(n_interior) < 0:
        raise ValueError(f"n_interior must be a non-negative integer, got {n_interior}")

    def select() -> dict[str, np.ndarray]:
        from synthesis.knots import select_common_knots
        from throw_env.demos import make_library

        library = make_library(grid, space="joint")
        return {"knots": select_common_knots(library, max_knots=int(n_interior))}

    arguments = {"n_interior": int(n_interior), "grid": float(grid)}
    return cached_arrays("coarse_knots", arguments, select)["knots"]


# ---------------------------------------------------------------------- config
def _cli(help: str, *, flag: str | None = None, cli: bool = True, **more: Any) -> dict[str, Any]:
    """A :class:`TrainConfig` field's metadata: its meaning (``help``, also the
    command-line help), its flag (default ``--<name>``; ``cli=False``: none) and more
    argparse options (``choices``; for a bool, ``negative``: (the flag that sets it False,
    its help), and earlier names of both flags, ``aliases`` and ``negative_aliases``)."""
    return {"help": help, "flag": flag, "cli": cli, **more}


@dataclass(frozen=True)
class TrainConfig:
    """A training run's settings. Each field's meaning is its ``help``
    (``dataclasses.fields(TrainConfig)[i].metadata["help"]``, printed by
    ``scripts/train_rl.py --help``); None means "from the YAML file" where the help says so.

    Raises:
        ValueError: for an unknown algorithm, env or VecEnv kind, or a count that is not a
            positive integer.
    """

    algo: str = field(default="ppo", metadata=_cli("the algorithm", choices=ALGO_NAMES))
    total_timesteps: int | None = field(
        default=None,
        metadata=_cli("env throws in all (default: the YAML's n_timesteps)", flag="--timesteps"),
    )
    seed: int = field(
        default=0,
        metadata=_cli(
            "seed of the agent and of the training envs (env i gets seed + i; a resumed run "
            "seed + i + throws done); same seed, same run"
        ),
    )
    out: Path = field(default=Path("results/train_rl"), metadata=_cli("the run's output folder"))
    _: KW_ONLY
    n_envs: int | None = field(
        default=None, metadata=_cli("parallel envs (default: the YAML's n_envs)")
    )
    library_box: bool | None = field(
        default=None,
        metadata=_cli(
            "act in the LibraryBox, the action box's region the examples span (default: whether "
            "the YAML's env_wrapper lists it)",
            negative=("--no-library-box", "act on the env's whole action box"),
            aliases=("--narrow",),
            negative_aliases=("--no-narrow",),
        ),
    )
    hyperparams: Path | None = field(
        default=None,
        metadata=_cli(
            "another RL-Zoo-format YAML file (default: baselines/hyperparams/<algo>.yml)"
        ),
    )
    eval_freq: int = field(
        default=10_000, metadata=_cli("throws between evaluations on the fixed baskets")
    )
    n_eval_baskets: int = field(
        default=N_EVAL_BASKETS, metadata=_cli("number of fixed evaluation baskets")
    )
    checkpoint_freq: int = field(
        default=20_000,
        metadata=_cli(
            "throws between checkpoints (saved at the first rollout boundary after each)"
        ),
    )
    resume: bool = field(
        default=False,
        metadata=_cli(
            "continue from the newest checkpoint this run wrote under --out (its folder is "
            "trusted as this run's)"
        ),
    )
    progress_bar: bool = field(
        default=True,
        metadata=_cli("show SB3's progress bar", negative=("--no-progress", "no progress bar")),
    )
    vec_env: str | None = field(
        default=None,
        metadata=_cli(
            "the training VecEnv: the native vector env (default: n_envs throws per step; "
            "DummyVecEnv for an env without one), SB3's SubprocVecEnv or DummyVecEnv (the same "
            "seed trains the same agent)",
            choices=VEC_ENVS,
        ),
    )
    env_threads: int | None = field(
        default=None,
        metadata=_cli(
            "threads the vector env simulates on (default: every core, at most one per sub-env "
            "(with numba; one per 4 without); fewer can be faster when other work keeps the "
            "cores busy)"
        ),
    )
    overrides: dict[str, Any] = field(
        default_factory=dict,
        metadata=_cli("algorithm keyword arguments replacing the YAML file's", cli=False),
    )
    verbose: int = field(default=0, metadata=_cli("SB3 verbosity"))
    command: str | None = field(
        default=None, metadata=_cli("the command line to record", cli=False)
    )
    knots: np.ndarray | None = field(
        default=None,
        metadata=_cli(
            "the env's knot vector, i.e. the agent's action space (default: the env's, 338 "
            "action entries; coarse_knots(n) for fewer)",
            cli=False,
        ),
    )
    torch_threads: int = field(
        default=1,
        metadata=_cli(
            "torch threads of the learner process, set before learning and left so (default 1: "
            "the envs get the cores; runs are bitwise reproducible only at a fixed count)"
        ),
    )
    env_id: str = field(
        default=ENV_ID,
        metadata=_cli(
            "the env: BasketThrowGoal-v0 is the goal-conditioned one, SAC / TD3 with "
            "HerReplayBuffer (its entries in the YAML files)",
            choices=AGENT_ENV_IDS,
        ),
    )
    robot: str = field(
        default="ideal",
        metadata=_cli(
            "who throws, in training and in its evaluations: a throw_env.robot.PRESETS name "
            "(docs/robot.md)"
        ),
    )
    robot_seed: int = field(default=0, metadata=_cli("which instance of --robot"))
    domain_randomization: bool = field(
        default=False,
        metadata=_cli(
            "draw a new instance of --robot for every episode (its systematic effects), in "
            "training and in its evaluations, instead of instance --robot-seed"
        ),
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "algo", check_algo(self.algo))
        if self.env_id not in AGENT_ENV_IDS:
            raise ValueError(f"env_id must be one of {AGENT_ENV_IDS}, got {self.env_id!r}")
        if self.vec_env is not None and self.vec_env not in VEC_ENVS:
            raise ValueError(f"vec_env must be one of {VEC_ENVS}, got {self.vec_env!r}")
        for name in ("eval_freq", "checkpoint_freq", "n_eval_baskets", "torch_threads"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        for name in ("total_timesteps", "n_envs"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _positive(name, getattr(self, name)))
        object.__setattr__(self, "out", Path(self.out))
        if self.hyperparams is not None:
            object.__setattr__(self, "hyperparams", Path(self.hyperparams))
        object.__setattr__(self, "overrides", dict(self.overrides))
        from throw_env.robot import PRESETS

        if self.robot not in PRESETS:
            raise ValueError(f"robot must be one of {tuple(PRESETS)}, got {self.robot!r}")
        if self.domain_randomization and (self.robot == "ideal" or self.robot_seed != 0):
            raise ValueError(
                "domain_randomization draws instances of a robot other than the ideal one, "
                f"with no robot_seed: got robot={self.robot!r}, robot_seed={self.robot_seed}"
            )


def _positive(name: str, value: Any) -> int:
    v = int(value)
    if v < 1:
        raise ValueError(f"{name} must be a positive integer, got {value}")
    return v


def _flag_type(annotation: Any) -> type:
    """The value type of a flag's field annotation (``int | None`` -> ``int``): the fields
    with a flag are annotated with builtins, ``Path`` and ``None`` only, read here by name
    (no ``typing.get_type_hints``, which would import numpy for ``knots``, and no eval)."""
    if not isinstance(annotation, str):
        members = typing.get_args(annotation) or (annotation,)
        return next(t for t in members if t is not type(None))
    names = [name.strip() for name in annotation.split("|")]
    unknown = [name for name in names if name not in _FLAG_TYPES]
    if unknown:
        raise TypeError(f"a flag's annotation may name only {sorted(_FLAG_TYPES)}: {annotation}")
    return next(_FLAG_TYPES[name] for name in names if name != "None")


_FLAG_TYPES = {"Path": Path, "None": None, "int": int, "float": float, "str": str, "bool": bool}
"""The names the annotations of :class:`TrainConfig`'s fields with a flag use."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add a flag to ``parser`` for each :class:`TrainConfig` field with a command-line
    flag (``--n-envs`` for ``n_envs``, ...; a bool field: its flag and its ``negative``
    one), each defaulting to None: an absent flag leaves the field's default
    (:func:`config_from_arguments`)."""
    for f in fields(TrainConfig):
        meta = f.metadata
        if not meta.get("cli", False):
            continue
        flag = meta["flag"] or "--" + f.name.replace("_", "-")
        kind = _flag_type(f.type)
        if kind is bool:
            group = parser.add_mutually_exclusive_group()
            if f.default is not True:
                group.add_argument(
                    flag,
                    *meta.get("aliases", ()),
                    dest=f.name,
                    action="store_const",
                    const=True,
                    help=meta["help"],
                )
            if "negative" in meta:
                negative, help_text = meta["negative"]
                group.add_argument(
                    negative,
                    *meta.get("negative_aliases", ()),
                    dest=f.name,
                    action="store_const",
                    const=False,
                    help=help_text,
                )
            continue
        shown = "" if f.default is None else f" (default {f.default})"
        parser.add_argument(
            flag,
            dest=f.name,
            type=kind,
            choices=meta.get("choices"),
            default=None,
            help=meta["help"] + shown,
        )


def config_from_arguments(args: argparse.Namespace, **more: Any) -> TrainConfig:
    """The :class:`TrainConfig` of parsed :func:`add_arguments` flags (absent ones: the
    field's default) and ``more`` fields."""
    given = {f.name: getattr(args, f.name, None) for f in fields(TrainConfig)}
    return TrainConfig(**{k: v for k, v in given.items() if v is not None}, **more)


@dataclass(frozen=True)
class TrainSetup:
    """What a :class:`TrainConfig` and its YAML file derive: what the run trains.

    Attributes:
        config: the settings.
        hyperparams: the YAML file's entry (:func:`load_hyperparams`).
        total_timesteps, n_envs: the config's, else the YAML's ``n_timesteps``, ``n_envs``.
        env_kwargs: keyword arguments of the env (its knots, if not the default).
        codec: the action codec of that env.
        box: the sub-box the agent acts in (``LibraryBox``), or None.
        box_made_by: the :func:`library_box` arguments the box was made with, or None.
        residual: the agent acts as a correction of LWR's action
            (:mod:`baselines.rl.residual`, the YAML's ``env_wrapper``), or None.
    """

    config: TrainConfig
    hyperparams: dict[str, Any]
    total_timesteps: int
    n_envs: int
    env_kwargs: dict[str, Any]
    codec: SplineActionCodec
    box: ActionBox | None
    box_made_by: dict[str, Any] | None
    residual: ResidualSpec | None

    @property
    def off_policy(self) -> bool:
        """Whether the algorithm keeps a replay buffer (SAC, TD3)."""
        from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

        return issubclass(algo_class(self.config.algo), OffPolicyAlgorithm)


_BOX_KWARGS = {
    "grid": DEFAULT_GRID,
    "margin": DEFAULT_MARGIN,
    "min_half_width": DEFAULT_MIN_HALF_WIDTH,
}
"""The :func:`library_box` arguments a YAML's ``LibraryBox`` entry may set, and their defaults."""


def transform_settings(hp: dict[str, Any]) -> tuple[dict[str, float] | None, ResidualSpec | None]:
    """(the ``LibraryBox`` arguments or None, the residual's spec or None) of the YAML
    entry's ``env_wrapper``.

    Raises:
        ValueError: for unknown arguments or bad values.
    """
    from baselines.rl.residual_spec import ResidualSpec

    listed = env_wrappers(hp)
    box_kwargs = None
    if LIBRARY_BOX in listed:
        unknown = set(listed[LIBRARY_BOX]) - set(_BOX_KWARGS)
        if unknown:
            raise ValueError(f"{LIBRARY_BOX} takes {sorted(_BOX_KWARGS)}; got {unknown}")
        box_kwargs = {k: float(listed[LIBRARY_BOX].get(k, v)) for k, v in _BOX_KWARGS.items()}
    residual = None
    if RESIDUAL_LWR in listed:
        try:
            residual = ResidualSpec.from_dict(listed[RESIDUAL_LWR])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{RESIDUAL_LWR}: {exc}") from None
    return box_kwargs, residual


def resolve_config(config: TrainConfig) -> TrainSetup:
    """The :class:`TrainSetup` of ``config``: reads its YAML file, and builds the example
    library for the ``LibraryBox`` when the agent acts in it.

    Raises:
        ValueError: for a residual agent (:mod:`baselines.rl.residual`) asked to act in
            the ``LibraryBox`` too, or bad YAML settings.
    """
    import gymnasium as gym
    import numpy as np

    import throw_env  # noqa: F401  (registers the envs)
    from baselines.rl.library_box import library_box

    if not isinstance(config, TrainConfig):
        raise TypeError(f"config must be a TrainConfig, got {type(config).__name__}")
    hp = load_hyperparams(config.algo, config.hyperparams, config.env_id)
    box_kwargs, residual = transform_settings(hp)
    in_box = box_kwargs is not None if config.library_box is None else bool(config.library_box)
    if residual is not None and in_box:
        raise ValueError("a residual agent corrects LWR's action: it cannot act in LibraryBox too")
    if in_box and box_kwargs is None:
        box_kwargs = dict(_BOX_KWARGS)
    knots = config.knots
    env_kwargs = {} if knots is None else {"knots": np.asarray(knots, dtype=float)}
    if config.robot != "ideal":
        env_kwargs |= {"robot": config.robot, "robot_seed": int(config.robot_seed)}
    if config.domain_randomization:
        env_kwargs["domain_randomization"] = True
    probe = gym.make(config.env_id, **env_kwargs)
    codec = probe.unwrapped.codec
    probe.close()
    box = library_box(codec, **box_kwargs) if in_box else None
    total = config.total_timesteps
    n_envs = config.n_envs
    return TrainSetup(
        config=config,
        hyperparams=hp,
        total_timesteps=_positive(
            "total_timesteps", total if total is not None else float(hp["n_timesteps"])
        ),
        n_envs=_positive("n_envs", n_envs if n_envs is not None else hp.get("n_envs", 1)),
        env_kwargs=env_kwargs,
        codec=codec,
        box=box,
        box_made_by=None if box is None else {"function": "library_box", **box_kwargs},
        residual=residual,
    )


# --------------------------------------------------------------------- run length
def rollout_throws(model: BaseAlgorithm) -> int:
    """Env throws per rollout of ``model``: ``n_steps * n_envs`` (PPO) or ``train_freq *
    n_envs`` (SAC / TD3). A run's total is a whole number of rollouts."""
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    if isinstance(model, OnPolicyAlgorithm):
        return int(model.n_steps) * int(model.n_envs)
    return int(model.train_freq.frequency) * int(model.n_envs)


def target_timesteps(requested: int, start: int, per_rollout: int) -> int:
    """The throw count a run ends at: ``requested`` rounded up to whole rollouts of
    ``per_rollout`` throws counted from ``start`` (0 for a run's checkpoints, which fall
    on rollout boundaries)."""
    return start + max(0, math.ceil((requested - start) / per_rollout)) * per_rollout

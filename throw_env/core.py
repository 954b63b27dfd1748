"""The core both envs are built on: the world of B basket throws at a time.

:class:`ThrowCore` is what a throw is in ``BasketThrow-v0``: the layout
(:mod:`throw_env.task`), the action codec (:mod:`throw_env.codec`), the executor
(:class:`throw_env.executor.BatchExecutor`), the checks of a requested basket and of a
seed, what is observed of a basket, and the throws' judge and info.
:class:`throw_env.env.BasketThrowEnv` is the core at B = 1 and
:class:`throw_env.vector.BasketThrowVectorEnv` the core at B = N, so a basket, a throw and
an info entry mean the same in both, bit for bit. :class:`ThrowScene` is the single env's
picture: the arm at rest, the basket and the renderer that films the last throw.

The envs reach the executor and the renderer only through this module.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from synthesis.bspline import SplineMovement
from synthesis.lwr import SynthesisBatch
from synthesis.validate import finite_array
from throw_env.arm import JOINT_NAMES
from throw_env.codec import DEFAULT_KNOTS, SplineActionCodec
from throw_env.executor import BatchExecutor, default_threads
from throw_env.render import ThrowRenderer
from throw_env.robot import RobotInstance, RobotModel
from throw_env.task import get_layout, judge

__all__ = [
    "BASKET_TOLERANCE",
    "INFO_KINDS",
    "MAX_WN",
    "RANDOMIZED_INFO_KINDS",
    "ROBOT_INFO_KINDS",
    "ROBOT_SEEDS",
    "ThrowCore",
    "ThrowScene",
    "check_options",
    "check_randomization",
    "check_seed",
    "throw_info",
    "throw_infos",
]

BASKET_TOLERANCE = 1e-6
"""A basket of ``reset(options=...)`` may lie this far outside the area (m, rounding); it is
then moved onto the area's edge."""
MAX_WN = 1e6
"""Largest accepted PD natural frequency (rad/s); far beyond any useful gain at 2 ms steps
(the loop is unstable near 350 rad/s), and well below where the gains overflow."""
INFO_KINDS: dict[str, type] = {
    "error_m": float,
    "is_success": bool,
    "release_position": np.ndarray,
    "release_velocity": np.ndarray,
    "release_time": float,
    "crossing_point": np.ndarray,
    "crossing_reached": bool,
    "tracking_rmse": float,
    "torque_saturated": bool,
    "unstable": bool,
    "basket": np.ndarray,
}
"""A throw's info keys, in order, and the type of each value in a single env's info
(``np.ndarray``: a (3,) float64 array, m or m/s); see ``BasketThrowEnv``'s Episode End. Over
B throws each is an array with B rows (float64, or bool for the flags)."""
ROBOT_INFO_KINDS: dict[str, type] = {
    "observed_basket": np.ndarray,
    "measured_landing": np.ndarray,
}
"""The info keys a robot other than the ideal adds: the basket as the policy observed it
and the landing point (the rim-plane crossing) as the robot measures it (world, m)."""
RANDOMIZED_INFO_KINDS: dict[str, type] = {"robot_seed": int}
"""The info key that domain randomization adds: the ``robot_seed`` of the episode's robot
(``robot_seed=info["robot_seed"]`` makes an env of that fixed robot)."""
ROBOT_SEEDS = 2**31
"""Domain randomization draws each episode's ``robot_seed`` in [0, ROBOT_SEEDS)."""
_DTYPES = {float: np.float64, bool: np.bool_, int: np.int64, np.ndarray: np.float64}
"""The dtype of the info arrays of B throws, by the kind of a single throw's value."""
_RESULT_FIELDS = (
    "release_position",
    "release_velocity",
    "release_time",
    "tracking_rmse",
    "torque_saturated",
    "unstable",
)
"""The executor's results that the info reports."""


def check_seed(seed: Any) -> int | None:
    """``seed`` (a non-negative integer, numpy's included, or None) as an ``int`` or None.

    Raises:
        TypeError: if ``seed`` is not an integer (a bool is not) or None.
        ValueError: if it is negative.
    """
    if isinstance(seed, np.integer):
        seed = int(seed)
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool)):
        raise TypeError(f"seed must be a non-negative integer or None, got {seed!r}")
    if seed is not None and seed < 0:
        raise ValueError(f"seed must be a non-negative integer or None, got {seed}")
    return seed


def check_options(
    options: Any, keys: Sequence[str], accepted: str = "a dict or None"
) -> Mapping[str, Any]:
    """``reset``'s ``options`` (an empty dict for None), checked to hold only ``keys``.

    Raises:
        TypeError: if ``options`` is neither a dict nor None (``accepted`` says what is).
        ValueError: naming the keys that are not among ``keys``.
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(f"options must be {accepted}, got {type(options).__name__}")
    unknown = sorted(str(key) for key in options if key not in keys)
    if unknown:
        raise ValueError(
            f"unknown options {unknown}: reset reads only {' and '.join(map(repr, keys))}"
        )
    return options


def check_randomization(randomize: Any, robot: RobotInstance | None, robot_seed: int) -> bool:
    """``domain_randomization`` as a bool, checked against the robot it draws.

    Raises:
        TypeError: if ``randomize`` is not a bool.
        ValueError: for the ideal robot (nothing to draw) or a ``robot_seed`` other than 0
            (a fixed robot: the two exclude each other).
    """
    if not isinstance(randomize, bool | np.bool_):
        raise TypeError(f"domain_randomization must be a bool, got {randomize!r}")
    if randomize and robot is None:
        raise ValueError(
            "domain_randomization needs a robot with effects to draw, not the ideal one"
        )
    if randomize and robot_seed != 0:
        raise ValueError(
            f"robot_seed={robot_seed} fixes one robot, domain_randomization draws one per "
            "episode: pass one of them"
        )
    return bool(randomize)


def throw_info(values: Mapping[str, np.ndarray], index: int) -> dict[str, Any]:
    """Throw ``index``'s info from the info arrays of B throws (:meth:`ThrowCore.throw`, a
    vector env's ``final_info``), with the types of :data:`INFO_KINDS` (fresh arrays)."""
    return {
        key: values[key][index].copy() if kind is np.ndarray else kind(values[key][index])
        for key, kind in (INFO_KINDS | ROBOT_INFO_KINDS | RANDOMIZED_INFO_KINDS).items()
        if key in values
    }


def throw_infos(final_info: Mapping[str, np.ndarray]) -> list[dict[str, Any]]:
    """The vector env step's ``info["final_info"]`` as one dict per sub-env, with the types
    of ``BasketThrowEnv.step``'s info (Python floats and bools, (3,) float64 arrays)."""
    return [throw_info(final_info, i) for i in range(len(final_info["error_m"]))]


class ThrowCore:
    """The world of B throws per call that both envs are built on (see the module).

    Args (the envs give their defaults):
        layout: ``"paper"`` or ``"floor"`` (:func:`throw_env.task.get_layout`).
        knots: the codec's clamped quintic knot vector (None: :data:`DEFAULT_KNOTS`).
        duration_range: bounds of T (s).
        release_phase_range: bounds of s_r.
        wn: PD natural frequency (rad/s), in (0, :data:`MAX_WN`].
        max_error: the error clip and the score of an unstable throw (m), positive.
        n_throws: B, the throws per call (sets the default number of threads).
        n_threads: threads that simulate (None: ``default_threads(n_throws)``).
        robot: who executes the throws (:func:`throw_env.robot.get_robot`: ``"ideal"``,
            ``"realistic"`` or a :class:`throw_env.robot.RobotModel`).
        robot_seed: which instance of the robot (its systematic effects).
        domain_randomization: draw a new instance of the robot for every episode
            (:meth:`episode_robot`) instead of throwing with instance ``robot_seed``.

    Raises:
        ValueError: for an unknown layout, a bad ``wn``, ``max_error``, knot vector or range;
            domain randomization of the ideal robot or with a ``robot_seed``.
    """

    def __init__(
        self,
        *,
        layout: str,
        knots: np.ndarray | None,
        duration_range: tuple[float, float],
        release_phase_range: tuple[float, float],
        wn: float,
        max_error: float,
        n_throws: int,
        n_threads: int | None = None,
        robot: str | RobotModel = "ideal",
        robot_seed: int = 0,
        domain_randomization: bool = False,
    ) -> None:
        self.task = get_layout(layout)
        """The :class:`throw_env.task.Layout`: goal area and where it lies in the world."""
        if not (math.isfinite(max_error) and max_error > 0):
            raise ValueError(f"max_error must be a positive length (m), got {max_error}")
        if not (math.isfinite(wn) and 0 < wn <= MAX_WN):
            raise ValueError(f"wn must be a frequency in (0, {MAX_WN:g}] (rad/s), got {wn}")
        self.max_error = float(max_error)
        self.executor = BatchExecutor(
            wn=wn,
            n_threads=default_threads(n_throws) if n_threads is None else n_threads,
            robot=robot,
            robot_seed=robot_seed,
        )
        """Executes the throws (:class:`throw_env.executor.BatchExecutor`)."""
        self.robot = self.executor.instance
        """The robot instance (:class:`throw_env.robot.RobotInstance`; None: ideal)."""
        self.domain_randomization = check_randomization(
            domain_randomization, self.robot, robot_seed
        )
        """Whether every episode draws its own robot instance (:meth:`episode_robot`)."""
        model = self.executor.controller.model
        jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        self.codec = SplineActionCodec(
            DEFAULT_KNOTS if knots is None else knots,
            model.jnt_range[jids, 0],
            model.jnt_range[jids, 1],
            duration_range,
            release_phase_range,
        )
        """The action codec (:class:`throw_env.codec.SplineActionCodec`)."""
        area = self.task.area
        self.basket_space = spaces.Box(
            np.array(area.low, np.float32), np.array(area.high, np.float32), (2,), np.float32
        )
        """``Box((2,), float32)``: one basket in the layout's coordinates (m)."""

    @property
    def knots(self) -> np.ndarray:
        """The codec's knot vector (read-only): ``LWRSynthesizer(knots=env.unwrapped.knots)``."""
        return self.codec.knots

    # ---------------------------------------------------------------- baskets
    def check_basket(self, value: Any, *shapes: tuple[int, ...]) -> np.ndarray:
        """A requested basket (m, the layout's coordinates) as float64 inside the area.

        Args:
            value: (2,) real numbers, or any of ``shapes`` (each (..., 2): several baskets).
            shapes: the accepted shapes (none given: (2,)).

        Returns:
            The baskets, those up to :data:`BASKET_TOLERANCE` outside the area moved onto its
            edge (so that every observation lies in :attr:`basket_space`).

        Raises:
            TypeError: if ``value`` is not real numbers.
            ValueError: for another shape, NaN or infinite values, or a basket further out.
        """
        basket = finite_array(value, "options['basket']", *(shapes or ((2,),)))
        area = self.task.area
        outside = ~area.contains(basket, tol=BASKET_TOLERANCE)
        if np.any(outside):
            first = basket.reshape(-1, 2)[np.ravel(outside)][0]
            raise ValueError(
                f"options['basket'] {first.tolist()} lies outside the area "
                f"{list(area.low)} .. {list(area.high)} (m)"
            )
        # Onto the area's edge: the observation (its float32 rounding, which is monotone)
        # then lies in basket_space.
        return np.clip(basket, area.low, area.high)

    def basket_option(self, options: Any) -> np.ndarray | None:
        """The basket (float64 (2,), m) that one env's ``reset`` options ask for, or None
        (draw one): ``options`` is None or a dict whose only key ``"basket"`` holds (a, b)
        or None. Raises as :func:`check_options` and :meth:`check_basket`."""
        basket = check_options(options, ("basket",)).get("basket")
        return None if basket is None else self.check_basket(basket)

    def observe(self, baskets: np.ndarray) -> np.ndarray:
        """The observations (float32, (..., 2)) of baskets (..., 2) (m); a checked, drawn or
        perceived basket's lies in :attr:`basket_space`."""
        return np.asarray(baskets, dtype=np.float64).astype(np.float32)

    def perceive(self, basket: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The basket (2,) (m) as the robot perceives it: with its perception noise drawn
        from ``rng``, kept in the area (the ideal robot: ``basket`` itself, nothing drawn)."""
        if self.robot is None or self.robot.model.perception_noise == 0:
            return basket
        area = self.task.area
        return np.clip(self.robot.observe(basket, rng), area.low, area.high)

    def episode_robot(self, rng: np.random.Generator) -> RobotInstance | None:
        """The robot of a new episode: with domain randomization an instance of the robot
        whose seed (in [0, 2^31)) is drawn from ``rng`` (one draw), else None (the core's
        own robot, nothing drawn)."""
        if not self.domain_randomization:
            return None
        return self.robot.model.instance(int(rng.integers(ROBOT_SEEDS)))

    # ----------------------------------------------------------------- throws
    def throw(
        self,
        movements: SynthesisBatch | Sequence[SplineMovement],
        baskets: np.ndarray,
        rngs: Sequence[np.random.Generator] | None = None,
        observed: np.ndarray | None = None,
        robots: Sequence[RobotInstance | None] | None = None,
    ) -> dict[str, np.ndarray]:
        """Execute B movements (each from rest at its first posture) and judge each at its
        basket.

        Args:
            movements: B joint-space movements (``codec.decode`` / ``codec.decode_batch``).
            baskets: (B, 2) the baskets thrown at (m, the layout's coordinates).
            rngs: B generators of the robot's random effects (the ideal robot draws none).
            observed: (B, 2) the baskets as the policy observed them (default: ``baskets``).
            robots: B episodes' robots (:meth:`episode_robot`; None, or None entries: the
                core's own).

        Returns:
            The info of the B throws: per key of :data:`INFO_KINDS` an array with B rows,
            float64 ((B,), or (B, 3) in m or m/s) or bool (the flags). An unstable
            simulation is reported (``unstable``, error ``max_error``), never raised.

        Raises:
            ValueError: if ``baskets`` is not one (2,) row per movement.
        """
        goals = self.task.goal_xyz(baskets)
        if goals.ndim != 2 or len(goals) != len(movements):
            raise ValueError(
                f"baskets must have shape ({len(movements)}, 2), one per movement, got "
                f"{np.shape(baskets)}"
            )
        if robots is None or not self.domain_randomization:
            robots = [self.robot] * len(movements)
        robots = [self.robot if r is None else r for r in robots]
        run = self.executor.execute(movements, rngs, robots if self.domain_randomization else None)
        executed = {name: getattr(run, name) for name in _RESULT_FIELDS}
        outcome = judge(
            executed["release_position"],
            executed["release_velocity"],
            goals,
            executed["unstable"],
            self.max_error,
        )
        values = {
            **executed,
            "error_m": outcome.error_m,
            "is_success": outcome.is_success,
            "crossing_point": outcome.crossing_point,
            "crossing_reached": outcome.reached,
            "basket": goals,
        }
        kinds = INFO_KINDS
        if self.robot is not None:
            values["observed_basket"] = self.task.goal_xyz(
                baskets if observed is None else observed
            )
            values["measured_landing"] = outcome.crossing_point.copy()
            for i, rng in enumerate(rngs):
                values["measured_landing"][i] = self.robot.observe(outcome.crossing_point[i], rng)
            kinds = INFO_KINDS | ROBOT_INFO_KINDS
        if self.domain_randomization:
            values["robot_seed"] = [r.seed for r in robots]
            kinds = kinds | RANDOMIZED_INFO_KINDS
        return {key: np.array(values[key], dtype=_DTYPES[kind]) for key, kind in kinds.items()}

    def make_scene(self, render_mode: str | None, width: int, height: int) -> ThrowScene:
        """The picture of this core's throws (:class:`ThrowScene`), on its controller."""
        return ThrowScene(self.executor, render_mode, width, height)

    def stop(self) -> None:
        """Stop the executor's threads."""
        self.executor.close()


class ThrowScene:
    """The single env's picture: the arm at rest holding the ball, the basket, and the
    renderer that films the last throw on demand (``step`` renders nothing).

    Args:
        executor: the core's executor (its controller poses the arm and films the throw).
        render_mode: None (no renderer), ``"rgb_array"`` or ``"rgb_array_list"``.
        width, height: image size (pixels).
    """

    def __init__(
        self, executor: BatchExecutor, render_mode: str | None, width: int, height: int
    ) -> None:
        self.controller = executor.controller
        self.model = self.controller.model
        """The MuJoCo model drawn (read-only)."""
        self._data = mujoco.MjData(self.model)
        self._pending: np.ndarray | None = None
        """The basket of a start pose not yet posed (:attr:`data` poses it when read)."""
        basket = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "basket")
        self.basket_mocap = int(self.model.body_mocapid[basket])
        self.home = self.model.key_qpos[0, : len(JOINT_NAMES)].copy()
        """The arm's rest posture (rad)."""
        self.renderer = (
            None
            if render_mode is None
            else ThrowRenderer(
                self.model, self.controller, render_mode, width, height, self.basket_mocap
            )
        )
        self.last_throw: tuple[SplineMovement, np.ndarray] | None = None

    @property
    def data(self) -> mujoco.MjData:
        """The drawn state: the start pose (posed when first read after :meth:`start`)."""
        if self._pending is not None:
            basket, self._pending = self._pending, None
            self.controller.pose(self._data, self.home)
            self._data.mocap_pos[self.basket_mocap] = basket
            mujoco.mj_kinematics(self.model, self._data)
            mujoco.mj_camlight(self.model, self._data)
        return self._data

    def start(self, basket: np.ndarray) -> None:
        """The arm at its rest posture holding the ball and the basket's rim centre at
        ``basket`` (3,) (m); no throw yet. Posed when :attr:`data` is next read (a reset
        that nobody draws poses nothing)."""
        self._pending = np.array(basket, dtype=np.float64)
        self.thrown(None)

    def thrown(self, throw: tuple[SplineMovement, np.ndarray] | None) -> None:
        """Remember the last throw, (movement, basket (3,) m), to film it on demand."""
        self.last_throw = throw
        if self.renderer is not None:
            self.renderer.frames = []

    def frames(self) -> list[np.ndarray]:
        """The frames (H, W, 3) uint8 of the last throw (filmed once, now) or of the start
        pose: all of them at 50 fps (``"rgb_array_list"``) or the last one."""
        if self.renderer is None:
            raise RuntimeError("the scene has no renderer: make the env with a render_mode")
        if not self.renderer.frames:
            if self.last_throw is None:
                self.renderer.frames = [self.renderer.frame(self.data)]
            else:
                self.renderer.film(*self.last_throw)
        return self.renderer.frames

    def close(self) -> None:
        """Release the renderer's OpenGL context."""
        if self.renderer is not None:
            self.renderer.close()

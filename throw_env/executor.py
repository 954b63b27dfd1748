"""Many throws at once: each by the controller's law, the throws shared among threads.

:class:`BatchExecutor` executes B joint-space movements by the law of
:mod:`throw_env.control` (:meth:`~throw_env.control.ThrowController.plan`, then
:meth:`~throw_env.control.ThrowController.run` of each plan: from rest at the movement's
first posture to its release) and stacks the results. The throws are shared among
``n_threads`` threads; the compiled servo loop releases the GIL, so the threads'
simulations run side by side. Each throw is computed alone (each feed-forward point is one
``mj_inverse``), so the results do not depend on the batch's composition or the number of
threads, bit for bit.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from synthesis.bspline import SplineMovement
from synthesis.lwr import SynthesisBatch
from throw_env.control import DEFAULT_WN, ExecutionResult, ThrowController
from throw_env.dynamics import compiled_available
from throw_env.robot import RobotInstance, RobotModel, ThrowNoise, get_robot

__all__ = [
    "BatchExecution",
    "BatchExecutor",
    "available_cores",
    "default_threads",
    "shared_controller",
]

Movements = SynthesisBatch | Sequence[SplineMovement]

PLANS_AHEAD = 64
"""Throws planned together (their feed-forward in one pass) before they are stepped; it
bounds the plans' memory."""


def available_cores() -> int:
    """CPU cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def default_threads(n_throws: int, compiled: bool | None = None) -> int:
    """Threads for calls of ``n_throws`` throws: one per throw up to every available core
    with the compiled loop (``compiled``; None: :func:`throw_env.dynamics.compiled_available`),
    one with its Python form (which holds the GIL); at least one."""
    if int(n_throws) <= 1:
        return 1
    if compiled is None:
        compiled = compiled_available()
    if not compiled:
        return 1
    return max(1, min(available_cores(), int(n_throws)))


@functools.lru_cache(maxsize=16)
def shared_controller(wn: float, robot: RobotModel, robot_seed: int) -> ThrowController:
    """The package scene's :class:`ThrowController` at PD frequency ``wn`` (rad/s) on
    instance ``robot_seed`` of ``robot``, made once per process (loading and checking the
    models costs tens of ms) and shared: nothing writes its models after it is made, and its
    scratch state is per thread."""
    return ThrowController(None, wn, None, robot.executing_instance(robot_seed))


@dataclass(frozen=True)
class BatchExecution:
    """Per-throw results of :meth:`BatchExecutor.execute`, each array of length B (SI units);
    entry i is :class:`throw_env.control.ExecutionResult`'s field of throw i.

    Attributes:
        release_position: (B, 3) ball-centre world position at release (m).
        release_velocity: (B, 3) ball-centre world velocity at release (m/s).
        release_time: (B,) t_r = s_r T (s).
        tracking_rmse: (B,) RMS of q_ref - q up to release (rad).
        max_tracking_error: (B,) largest |q_ref - q| up to release (rad).
        torque_saturated: (B,) whether a commanded torque exceeded its actuator limit.
        unstable: (B,) whether the simulation diverged (its release state is then zeros).
        n_steps: (B,) physics steps simulated (the partial release step counts as one).
    """

    release_position: np.ndarray
    release_velocity: np.ndarray
    release_time: np.ndarray
    tracking_rmse: np.ndarray
    max_tracking_error: np.ndarray
    torque_saturated: np.ndarray
    unstable: np.ndarray
    n_steps: np.ndarray

    @classmethod
    def stack(cls, results: Sequence[ExecutionResult]) -> BatchExecution:
        """The results of B throws, in order, as arrays."""
        return cls(
            release_position=np.array([r.release_position for r in results]).reshape(-1, 3),
            release_velocity=np.array([r.release_velocity for r in results]).reshape(-1, 3),
            release_time=np.array([r.release_time for r in results], dtype=float),
            tracking_rmse=np.array([r.tracking_rmse for r in results], dtype=float),
            max_tracking_error=np.array([r.max_tracking_error for r in results], dtype=float),
            torque_saturated=np.array([r.torque_saturated for r in results], dtype=bool),
            unstable=np.array([r.unstable for r in results], dtype=bool),
            n_steps=np.array([r.n_steps for r in results], dtype=np.int64),
        )

    def __len__(self) -> int:
        return len(self.n_steps)

    def result(self, index: int) -> ExecutionResult:
        """Throw ``index`` as the controller's :class:`ExecutionResult`."""
        return ExecutionResult(
            release_position=self.release_position[index].copy(),
            release_velocity=self.release_velocity[index].copy(),
            release_time=float(self.release_time[index]),
            tracking_rmse=float(self.tracking_rmse[index]),
            max_tracking_error=float(self.max_tracking_error[index]),
            torque_saturated=bool(self.torque_saturated[index]),
            unstable=bool(self.unstable[index]),
            n_steps=int(self.n_steps[index]),
        )


class BatchExecutor:
    """Executes many movements at once with :class:`ThrowController`'s law (see the module).

    An executor runs its own threads; it must not be called from several threads at once
    (make one per thread).

    Args:
        model_path: the scene (default: the package's); loaded by
            :func:`throw_env.dynamics.load_model`.
        wn: PD natural frequency (rad/s).
        n_threads: threads that run the throws; ``None`` for every available core.
        compiled: as :class:`throw_env.control.ThrowController`'s.
        robot: the robot (a :data:`throw_env.robot.PRESETS` name or a
            :class:`throw_env.robot.RobotModel`); ``"ideal"``: commanded = executed.
        robot_seed: which instance of ``robot`` (its systematic effects).
    """

    def __init__(
        self,
        model_path: str | Path | None = None,
        wn: float = DEFAULT_WN,
        n_threads: int | None = 1,
        compiled: bool | None = None,
        robot: str | RobotModel = "ideal",
        robot_seed: int = 0,
    ) -> None:
        model = get_robot(robot)
        controller = ThrowController(model_path, wn, compiled, model.executing_instance(robot_seed))
        self._attach(model, controller, n_threads)

    @classmethod
    def shared(
        cls,
        wn: float = DEFAULT_WN,
        n_threads: int | None = 1,
        robot: str | RobotModel = "ideal",
        robot_seed: int = 0,
    ) -> BatchExecutor:
        """An executor of the package's scene (the arguments as the constructor's) on the
        process's :func:`shared_controller`: no models loaded after the first call with
        the same ``wn``, robot and seed; the same results bit for bit."""
        model = get_robot(robot)
        executor = cls.__new__(cls)
        executor._attach(model, shared_controller(float(wn), model, robot_seed), n_threads)
        return executor

    def _attach(
        self, robot: RobotModel, controller: ThrowController, n_threads: int | None
    ) -> None:
        """Run ``controller`` (of ``robot``'s instance) on ``n_threads`` threads (None:
        every available core)."""
        n_threads = available_cores() if n_threads is None else int(n_threads)
        if n_threads < 1:
            raise ValueError(f"n_threads must be positive, got {n_threads}")
        self.robot = robot
        """The robot model (:class:`throw_env.robot.RobotModel`)."""
        self.instance = controller.robot
        """The robot instance executing the throws (None: the ideal robot)."""
        self.controller = controller
        """The controller whose law runs every throw."""
        self.model: mujoco.MjModel = controller.plant
        """The simulated model (the controller's plant: the arm alone)."""
        self.n_threads = n_threads
        self.timestep = controller.timestep
        self._pool = ThreadPoolExecutor(n_threads, "executor") if n_threads > 1 else None

    @property
    def compiled(self) -> bool:
        """Whether the throws run in the compiled loops."""
        return self.controller.compiled

    def close(self) -> None:
        """Stop the threads."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def execute(
        self,
        movements: Movements,
        rng: np.random.Generator | Sequence[np.random.Generator] | None = None,
        robots: Sequence[RobotInstance] | None = None,
    ) -> BatchExecution:
        """Execute B joint-space movements (7 DoF), each from rest at its first posture.

        Args:
            movements: a :class:`synthesis.lwr.SynthesisBatch` or a sequence of
                :class:`synthesis.bspline.SplineMovement` (any knots).
            rng: the generator of the robot's random effects, drawn throw by throw in
                order, or one generator per throw (required on a robot; the ideal robot
                draws nothing).
            robots: the robot instance of each throw (domain randomization: instances of
                this executor's robot model, e.g. ``executor.robot.instance(seed)``);
                None: :attr:`instance` throws them all.

        Returns:
            A :class:`BatchExecution`; never raises on an unstable simulation.

        Raises:
            TypeError: if a robot's throws get no generators.
            ValueError: if ``robots`` is not one instance of this robot model per movement.
        """
        if isinstance(movements, SynthesisBatch):
            movements = [movements.movement(i) for i in range(len(movements))]
        movements = list(movements)
        for m in movements:
            if not isinstance(m, SplineMovement):
                raise TypeError(f"movements must be SplineMovements, got {type(m).__name__}")
        robots = self._robots(movements, robots)
        noises = self._throw_noises(movements, rng, robots)
        self.controller.prepare(len(movements))
        if self._pool is None or len(movements) < 2:
            return BatchExecution.stack(self._work(movements, noises, robots))
        # every thread takes every n-th of the throws sorted by length: they finish together
        n = min(self.n_threads, len(movements))
        order = sorted(range(len(movements)), key=lambda i: -movements[i].release_time)
        shares = [order[i::n] for i in range(n)]
        parts = self._pool.map(
            lambda share: self._work(
                [movements[i] for i in share],
                [noises[i] for i in share],
                [robots[i] for i in share],
            ),
            shares,
        )
        done: dict[int, ExecutionResult] = {}
        for share, part in zip(shares, parts, strict=True):
            done.update(zip(share, part, strict=True))
        return BatchExecution.stack([done[i] for i in range(len(movements))])

    def _robots(
        self, movements: list[SplineMovement], robots: Sequence[RobotInstance] | None
    ) -> list[RobotInstance | None]:
        """The robot instance of each throw (None on the ideal robot), checked."""
        if robots is None:
            return [self.instance] * len(movements)
        if self.instance is None:
            raise ValueError("the ideal robot has no instances to draw: robots must be None")
        robots = list(robots)
        if len(robots) != len(movements) or not all(
            isinstance(r, RobotInstance) and r.model == self.robot for r in robots
        ):
            raise ValueError(
                f"robots must be {len(movements)} instances of the executor's robot "
                f"{self.robot.name!r}, one per movement"
            )
        return robots

    def _throw_noises(
        self,
        movements: list[SplineMovement],
        rng: np.random.Generator | Sequence[np.random.Generator] | None,
        robots: list[RobotInstance | None],
    ) -> list[ThrowNoise | None]:
        """Each throw's random effects on its robot, in order (None on the ideal robot)."""
        if self.instance is None:
            return [None] * len(movements)
        rngs = [rng] * len(movements) if isinstance(rng, np.random.Generator) else rng
        if (
            rngs is None
            or len(rngs) != len(movements)
            or not all(isinstance(r, np.random.Generator) for r in rngs)
        ):
            raise TypeError(
                f"a robot needs rng: a numpy Generator, or one per movement; got {rng!r}"
            )
        return [
            robot.throw_noise(r, m.release_time, m.duration, self.timestep)
            for m, r, robot in zip(movements, rngs, robots, strict=True)
        ]

    def _work(
        self,
        movements: list[SplineMovement],
        noises: list[ThrowNoise | None],
        robots: list[RobotInstance | None],
    ) -> list[ExecutionResult]:
        """Plan and run ``movements`` (with their random effects ``noises``, each on its
        robot) in turn, :data:`PLANS_AHEAD` at a time."""
        controller, results = self.controller, []
        for first in range(0, len(movements), PLANS_AHEAD):
            chunk = slice(first, first + PLANS_AHEAD)
            plans = controller.plan(movements[chunk], noises[chunk])
            results += map(controller.run, plans, robots[chunk])
        return results

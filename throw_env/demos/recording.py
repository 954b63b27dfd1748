"""The *measured* joint trajectories of example throws executed on a robot.

The paper trains on the *desired* (commanded) joint trajectories of its coached examples,
not on the trajectories its robot measured while executing them, so that a synthesized
movement relates directly to the robot's commands (Section V). :func:`recorded_library` gives
the other choice to compare with: each example executed once on the robot, its joint
sensors read at every servo cycle (the true angles plus the robot's joint position noise),
from the start to the end of the movement. The ball is held to the end of the recording:
after the release the recorded motion carries its mass, which no throw depends on (a
throw's outcome is fixed at its release). Goals, durations and release phases (the
commanded opening) are the examples' own.
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.signal import savgol_filter

from synthesis.bspline import SplineMovement
from synthesis.knots import fit_examples
from synthesis.library import MovementLibrary
from throw_env.executor import BatchExecutor
from throw_env.robot import RobotModel

__all__ = ["LAST_PHASE", "SMOOTHING_ORDER", "SMOOTHING_WINDOW", "recorded_library"]

LAST_PHASE = float(np.nextafter(1.0, 0.0))
"""The release phase a recording is planned with: the servo cycles run to the movement's end
(a release phase must lie inside (0, 1))."""

SMOOTHING_WINDOW = 21
"""Samples (42 ms at 500 Hz) of the Savitzky-Golay filter that smooths a recording, as a
robot's logged joint data are smoothed before use: the sensor noise would otherwise enter
the fit's pinned end velocities and accelerations."""

SMOOTHING_ORDER = 4
"""Polynomial order of that filter."""


def recorded_library(
    library: MovementLibrary,
    knots: np.ndarray,
    robot: str | RobotModel = "ideal",
    *,
    robot_seed: int = 0,
    seed: int = 0,
) -> MovementLibrary:
    """Each example of a joint-space ``library`` (fitted on ``knots``) executed once on
    instance ``robot_seed`` of ``robot``, as its joint sensors measured it.

    Args:
        library: the examples as commanded (e.g. coached), angles in rad.
        knots: the knot vector the examples are fitted on and executed with.
        robot: who executes them (:func:`throw_env.robot.get_robot`).
        robot_seed: which instance of the robot.
        seed: seeds the robot's random effects (the feedback and sensor noise).

    Returns:
        A joint-space library with the same goals (m), durations (s), release phases and
        dof names, whose trajectories (rad) are sampled at every servo cycle (s) from 0 to
        the duration; ``meta["recorded"]`` names the robot and its instance.

    Raises:
        ValueError: if the library is not in joint space, or an execution is unstable.
    """
    if library.space != "joint":
        raise ValueError("recording executes joint-space examples; got a Cartesian library")
    coefficients = fit_examples(library, knots).coefficients
    executor = BatchExecutor(n_threads=1, robot=robot, robot_seed=robot_seed)
    controller, instance = executor.controller, executor.instance
    data = mujoco.MjData(controller.plant)
    rng = np.random.default_rng(seed)
    times, trajectories, velocities = [], [], []
    for i, duration in enumerate(library.durations):
        whole = SplineMovement.from_checked(knots, coefficients[i], float(duration), LAST_PHASE)
        noise = None
        if instance is not None:
            noise = instance.throw_noise(rng, whole.release_time, whole.duration,
                                         controller.timestep)  # fmt: skip
        (plan,) = controller.plan([whole], [noise])
        run = controller.start(controller.plant, data, plan)
        controller.steps(run)
        if controller.unstable(data, np.zeros(3), np.zeros(3)):
            raise ValueError(f"example {i}: the execution on the robot is unstable")
        sensed = run.qs + (plan.noise[0] if plan.noise.shape[1] else 0.0)
        steps = np.append(np.arange(plan.n_steps) * controller.timestep, plan.end_time)
        readings = np.vstack([sensed, data.qpos[: sensed.shape[1]]])
        t, q, qd = _smoothed(steps, readings, float(duration), controller.timestep)
        times.append(t)
        trajectories.append(q)
        velocities.append(qd)
    executor.close()
    model = executor.robot
    return MovementLibrary(
        goals=library.goals,
        trajectories=trajectories,
        durations=library.durations,
        release_phases=library.release_phases,
        space="joint",
        dof_names=library.dof_names,
        meta={
            **library.meta,
            "recorded": {"robot": model.name, "robot_seed": int(robot_seed), "seed": int(seed)},
        },
        times=times,
        velocities=velocities,
    )


def _smoothed(
    times: np.ndarray, readings: np.ndarray, duration: float, timestep: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sensor ``readings`` (n, 7) (rad) at ``times`` (n,) (s) on a uniform grid from 0 to
    ``duration`` s (about ``timestep`` apart), smoothed: times (m,), angles (m, 7) (rad) and
    velocities (m, 7) (rad/s), by a Savitzky-Golay filter (:data:`SMOOTHING_WINDOW`)."""
    grid = np.linspace(0.0, duration, round(duration / timestep) + 1)
    uniform = np.column_stack([np.interp(grid, times, r) for r in readings.T])
    step = grid[1] - grid[0]
    smooth = savgol_filter(uniform, SMOOTHING_WINDOW, SMOOTHING_ORDER, axis=0, mode="interp")
    rate = savgol_filter(uniform, SMOOTHING_WINDOW, SMOOTHING_ORDER, deriv=1, delta=step,
                         axis=0, mode="interp")  # fmt: skip
    return grid, smooth, rate

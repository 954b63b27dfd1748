"""Pictures of a throw: the frames ``BasketThrowEnv.render`` returns.

Rendering costs nothing until it is asked for: ``env.step`` simulates only up to the
release, in every render mode. ``render()`` then films the last throw again on a scratch
state (:meth:`ThrowRenderer.film`): the controller's law runs the same movement (the same
servo steps, in slices of :data:`RENDER_EVERY` steps between the frames), through the
follow-through, holding the last posture until the ball has come down into the basket. The ball is
drawn on its exact parabola after the release (the env has no contacts); once it has
entered the basket it drops straight to the bottom instead of flying through the wall. In
``"rgb_array"`` mode the one frame (the end of the throw) also draws the ball's flight, a
trail of :data:`TRAIL_POINTS` small spheres from the release to where it comes down, so
that a single frame per throw (SB3's ``VecVideoRecorder``, RL Zoo's ``record_video``) shows
the throw.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

from synthesis.bspline import SplineMovement
from throw_env.ballistics import G, rim_crossing
from throw_env.control import ExecutionResult, ThrowController
from throw_env.task import SUCCESS_RADIUS

__all__ = ["BALL_REST_DEPTH", "RENDER_EVERY", "RENDER_MODES", "TRAIL_POINTS", "ThrowRenderer"]

RENDER_MODES = ("rgb_array", "rgb_array_list")
RENDER_EVERY = 10
"""Physics steps between video frames (500 Hz / 10 = 50 frames per second)."""
BALL_REST_DEPTH = 0.11
"""Depth (m) of the ball's centre below the rim when it rests in the basket."""
MAX_FLIGHT_SHOWN = 3.0
"""Longest flight (s) a video follows after the release."""
TRAIL_POINTS = 30
"""Spheres of the flight's trail in an ``"rgb_array"`` frame."""
TRAIL_RADIUS = 0.018
"""Radius (m) of the trail's spheres."""
TRAIL_RGBA = np.array([1.0, 0.55, 0.0, 0.8], dtype=np.float32)
"""Colour of the trail (orange, slightly transparent)."""


class ThrowRenderer:
    """Renders ``BasketThrow-v0``'s throws with MuJoCo's offscreen renderer ("side" camera).

    Args:
        model: the env's model (used for drawing only).
        controller: the env's controller (it executes the throw and poses the ball).
        mode: ``"rgb_array"`` (the last frame) or ``"rgb_array_list"`` (all frames, 50 fps).
        width, height: image size (pixels).
        basket_mocap: the basket body's mocap index.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        controller: ThrowController,
        mode: str,
        width: int,
        height: int,
        basket_mocap: int,
    ) -> None:
        if mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be None or one of {RENDER_MODES}, got {mode!r}")
        self.model, self.controller, self.mode = model, controller, mode
        self.width, self.height = int(width), int(height)
        self.basket_mocap = basket_mocap
        self.frames: list[np.ndarray] = []
        self._renderer: mujoco.Renderer | None = None
        self._scratch: mujoco.MjData | None = None
        self._goal = np.zeros(3)
        self._entry: np.ndarray | None = None
        self._trail: np.ndarray | None = None

    def film(self, movement: SplineMovement, goal: np.ndarray) -> list[np.ndarray]:
        """Simulate ``movement`` at the basket ``goal`` (3,) (m) again on a scratch state and
        return its frames: all of them at 50 fps (``"rgb_array_list"``) or the last one."""
        if self._scratch is None:
            self._scratch = mujoco.MjData(self.model)
        self.frames, self._entry, self._goal = [], None, np.array(goal, dtype=float)
        self._trail = None
        data = self._scratch
        self._simulate(data, movement)
        data.mocap_pos[self.basket_mocap] = self._goal
        if self.mode == "rgb_array":
            self.frames = [self.frame(data, self._trail)]
        return self.frames

    def _simulate(self, data: mujoco.MjData, movement: SplineMovement) -> ExecutionResult:
        """The throw by the controller's law on the scene (the same steps as ``env.step``'s,
        hence the same release, which is returned), then the follow-through to T, holding the
        last posture until the ball is down, a frame every :data:`RENDER_EVERY` steps in
        ``"rgb_array_list"`` mode."""
        ctl, every = self.controller, RENDER_EVERY
        held, free, h = ctl.held_model, ctl.model, ctl.timestep
        (plan,) = ctl.plan([movement])
        run = ctl.start(held, data, plan)
        mujoco.mj_kinematics(held, data)
        ctl.pose_ball(data, data.site_xpos[ctl.site], np.zeros(3))
        for first in range(0, plan.n_full, every):
            self._observe(held, data, first * h)
            ctl.steps(run, first, min(first + every, plan.n_full))
        ctl.steps(run, plan.n_full)  # the partial release step
        result = ctl.finish(run)
        if result.unstable:
            return result
        flight = (movement.release_time, result.release_position, result.release_velocity)
        self._observe(free, data, movement.release_time, flight)
        after = ctl.follow_through(movement, plan, self._flight_hold(movement, *flight[1:]))
        self._trail = self._flight_trail(*flight[1:])
        run = ctl.resume(free, data, after)
        for first in range(0, after.n_full, every):
            if first > 0:  # at the step's start time, as the follow-through's plan counts it
                self._observe(free, data, movement.release_time + h * (first + 1) - h, flight)
            ctl.steps(run, first, min(first + every, after.n_full))
        self._observe(free, data, after.end_time, flight)
        return result

    def _observe(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        t: float,
        flight: tuple[float, np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """In ``"rgb_array_list"`` mode, put the ball where it is at ``t`` (s), in the hand or
        on its exact parabola from ``flight`` = (t_r (s), position (m), velocity (m/s)), and
        keep a frame."""
        if self.mode != "rgb_array_list":
            return
        ctl = self.controller
        mujoco.mj_kinematics(model, data)
        if flight is None:
            ctl.pose_ball(data, data.site_xpos[ctl.site].copy(), np.zeros(3))
        else:
            t_r, pos0, vel0 = flight
            dt = t - t_r
            g = np.array([0.0, 0.0, -G])
            ctl.pose_ball(data, pos0 + vel0 * dt + 0.5 * g * dt**2, vel0 + g * dt)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_camlight(model, data)
        data.mocap_pos[self.basket_mocap] = self._goal
        self._settle_ball(data)
        self.frames.append(self.frame(data))

    def frame(self, data: mujoco.MjData, trail: np.ndarray | None = None) -> np.ndarray:
        """(H, W, 3) uint8 image of ``data``'s state, with the ball's flight ``trail``
        ((K, 3) positions, m) drawn if given."""
        if self._renderer is None:
            try:
                self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            except Exception as exc:  # MuJoCo raises several kinds when no context opens
                raise RuntimeError(
                    f"cannot open an OpenGL context to render ({exc}); on a machine without "
                    f"a display set MUJOCO_GL=egl (or osmesa) before importing mujoco "
                    f"(MUJOCO_GL is {os.environ.get('MUJOCO_GL')!r} here)"
                ) from exc
        if self.mode == "rgb_array":
            self._settle_ball(data)
        self._renderer.update_scene(data, camera="side")
        scene = self._renderer.scene
        for point in () if trail is None else trail[: scene.maxgeom - scene.ngeom]:
            mujoco.mjv_initGeom(
                scene.geoms[scene.ngeom],
                mujoco.mjtGeom.mjGEOM_SPHERE,
                np.array([TRAIL_RADIUS, 0.0, 0.0]),
                point,
                np.eye(3).ravel(),
                TRAIL_RGBA,
            )
            scene.ngeom += 1
        return self._renderer.render().copy()

    def close(self) -> None:
        """Release the OpenGL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _flight_hold(self, movement: SplineMovement, pos: np.ndarray, vel: np.ndarray) -> float:
        """Seconds to keep simulating after T so that the video shows the ball land, from
        the release position ``pos`` (m) and velocity ``vel`` (m/s)."""
        goal = self._goal
        entry = rim_crossing(pos, vel, goal[2])
        inside = np.hypot(*(entry.point[:2] - goal[:2])) < SUCCESS_RADIUS
        self._entry = entry.point.copy() if bool(entry.reached) and inside else None
        crossing = rim_crossing(pos, vel, goal[2] - BALL_REST_DEPTH)
        flight = float(crossing.time) if bool(crossing.reached) else 1.0
        flight = min(flight, MAX_FLIGHT_SHOWN)
        return max(0.0, movement.release_time + flight - movement.duration) + 0.1

    def _flight_trail(self, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """(:data:`TRAIL_POINTS`, 3) positions (m) of the ball's parabola from the release
        position ``pos`` (m) and velocity ``vel`` (m/s) to where it comes down: the basket's
        rim if it enters the basket (:meth:`_flight_hold` found the entry), else the rest
        depth below the rim; at most :data:`MAX_FLIGHT_SHOWN` s."""
        depth = 0.0 if self._entry is not None else BALL_REST_DEPTH
        crossing = rim_crossing(pos, vel, self._goal[2] - depth)
        end = float(crossing.time) if bool(crossing.reached) else 1.0
        t = np.linspace(0.0, min(end, MAX_FLIGHT_SHOWN), TRAIL_POINTS)[:, None]
        return pos + vel * t + 0.5 * np.array([0.0, 0.0, -G]) * t**2

    def _settle_ball(self, data: mujoco.MjData) -> None:
        """Once the drawn ball has entered the basket, let it drop straight down to the
        bottom (the parabola would carry it through the wall)."""
        adr, goal = self.controller.ball_qadr, self._goal
        if adr >= 0:
            ball = data.qpos[adr : adr + 3]
            if self._entry is not None and ball[2] < goal[2]:
                ball[:2] = self._entry[:2]
                ball[2] = max(ball[2], goal[2] - BALL_REST_DEPTH)
        mujoco.mj_kinematics(self.model, data)  # also moves the basket (mocap) into place
        mujoco.mj_comPos(self.model, data)
        mujoco.mj_camlight(self.model, data)

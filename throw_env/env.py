"""``BasketThrowEnv``: one throw per episode of a 7-DoF MuJoCo arm at a basket."""

# ruff: noqa: E501  (the class docstring is the env's manual; its tables are wide)

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from synthesis.bspline import SplineMovement, basis_count, validate_knots
from throw_env.arm import JOINT_NAMES
from throw_env.ballistics import miss_and_crossing, rim_crossing
from throw_env.control import DEFAULT_WN, ThrowController, load_model
from throw_env.demos import FLOOR_AREA, FLOOR_RIM_HEIGHT, PAPER_AREA
from throw_env.knots import DEFAULT_KNOTS

__all__ = [
    "BALL_RADIUS",
    "BASKET_RADIUS",
    "DURATION_RANGE",
    "FLOOR_AREA",
    "FLOOR_RIM_HEIGHT",
    "LAYOUTS",
    "MAX_ERROR",
    "RELEASE_PHASE_RANGE",
    "BasketThrowEnv",
    "goal_xyz",
]

LAYOUTS = ("paper", "floor")
DURATION_RANGE = (0.3, 1.6)
"""Default bounds (s) of the movement duration T encoded by the action."""
RELEASE_PHASE_RANGE = (0.3, 0.8)
"""Default bounds of the release phase s_r encoded by the action."""
MAX_ERROR = 10.0
"""Errors are clipped to this (m); an unstable simulation scores exactly this."""
BASKET_RADIUS = 0.12
"""Inner radius of the basket's rim (m), as in ``assets/scene.xml``."""
BALL_RADIUS = 0.035
"""Radius of the ball (m), as in ``assets/scene.xml``."""
RENDER_EVERY = 10
"""Physics steps between video frames (500 Hz / 10 = 50 frames per second)."""


def goal_xyz(goals: np.ndarray, layout: str = "paper") -> np.ndarray:
    """World position (..., 3) (m) of the basket's rim centre for observations (..., 2).

    ``"paper"``: (x, z) in the throwing plane y = 0. ``"floor"``: (x, y) on the floor,
    rim at :data:`FLOOR_RIM_HEIGHT`.
    """
    g = np.asarray(goals, dtype=float)
    out = np.zeros((*g.shape[:-1], 3))
    if layout == "paper":
        out[..., 0], out[..., 2] = g[..., 0], g[..., 1]
    elif layout == "floor":
        out[..., 0], out[..., 1], out[..., 2] = g[..., 0], g[..., 1], FLOOR_RIM_HEIGHT
    else:
        raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")
    return out


class BasketThrowEnv(gym.Env):
    """A 7-DoF arm throws a ball into a basket; one episode is one whole throw.

    ## Description
    The robot of Ude et al. (Humanoids 2007): a human-sized 7-DoF arm on a fixed torso
    (shoulder at (-0.5, 0, 1.6) m) throws a ball (radius 0.035 m) underarm at a basket
    (rim radius 0.12 m). The action is a whole joint-space movement: a quintic B-spline
    per joint on a fixed knot vector, its duration T and the release phase s_r. ``step``
    executes it in MuJoCo and returns how far the ball lands from the basket's centre.
    This is a one-step contextual bandit (like fancy_gym's black-box episodic envs).

    ## Action Space
    ``Box(-1, 1, (7 N + 2,), float32)`` with N = ``len(knots) - 6`` (N = 48 for the
    default knots: 338 dimensions). Every entry is mapped affinely from [-1, 1] to its
    physical range (``decode``; ``encode`` is the exact inverse up to float32 rounding):

    | Index                 | Meaning                                         | Range (physical)           | Unit |
    |-----------------------|-------------------------------------------------|----------------------------|------|
    | j N .. j N + N - 1    | B-spline coefficients of joint j (joint-major), | [lower_j, upper_j] of the  | rad  |
    |                       | j = 0..6 in ``throw_env.arm.JOINT_NAMES`` order | joint's limits             |      |
    | 7 N                   | duration T                                      | ``duration_range`` (0.3, 1.6) | s |
    | 7 N + 1               | release phase s_r (release at t = s_r T)        | ``release_phase_range`` (0.3, 0.8) | - |

    B-splines lie in the convex hull of their coefficients, so every decoded trajectory
    stays within the joint limits.

    ## Observation Space
    ``Box(low, high, (2,), float32)``: the basket's rim centre (m).

    | Layout    | obs[0]               | obs[1]                    |
    |-----------|----------------------|---------------------------|
    | ``paper`` | x in [1.2, 5.2] m    | z (height) in [0.1, 2.1] m; the basket is at (x, 0, z) |
    | ``floor`` | x in [1.2, 5.2] m    | y in [-1, 1] m; the basket stands on the floor, rim at z = 0.15 m |

    ## Rewards
    ``reward = -error_m``: the horizontal distance (m) between the basket's rim centre and
    the point where the ball's centre comes down through the rim's plane (the paper's
    error). If the ball never comes down through that plane, the error is the 3-D
    distance of the flight's apex to the rim centre. Errors are clipped at ``max_error``
    (10 m); an unstable simulation scores ``-max_error``.

    ## Starting State
    ``reset`` places the basket uniformly at random in the layout's area (from
    ``self.np_random``), or at ``options={"basket": (a, b)}`` (observation coordinates).
    In ``step`` the arm starts at rest at the movement's first posture, holding the ball.

    ## Physics
    Computed-torque + PD tracking at 500 Hz (RK4, 2 ms) within the actuators' torque
    limits, the ball's mass lumped into the hand until release, the release at exactly
    t = s_r T with the hand's (``ball_site``'s) position and velocity, then the drag-free
    flight in closed form (``throw_env.ballistics``). See :mod:`throw_env.control`. The
    simulation stops at the release unless a render mode is set (the follow-through
    cannot change the flight).

    ## Episode End
    Every ``step`` ends the episode: ``terminated=True``, ``truncated=False``. ``info``:

    | Key                | Meaning                                                  |
    |--------------------|----------------------------------------------------------|
    | error_m            | the error above (m), clipped at ``max_error``            |
    | is_success         | error_m < basket radius - ball radius (0.085 m)          |
    | release_position   | (3,) ball centre at release (m)                          |
    | release_velocity   | (3,) ball velocity at release (m/s)                      |
    | release_time       | s_r T (s)                                                |
    | crossing_point     | (3,) where the ball comes down through the rim plane (m) (the apex if never) |
    | crossing_reached   | whether it comes down through the rim plane at all       |
    | tracking_rmse      | RMS joint tracking error up to release (rad)             |
    | torque_saturated   | whether a commanded torque exceeded its limit            |
    | unstable           | the simulation diverged (NaN, MuJoCo warning, > 500 rad/s) |
    | basket             | (3,) the basket's rim centre (m)                         |

    A NaN, infinite, out-of-box or wrongly shaped action raises ``ValueError``.

    ## Arguments
    ``gym.make("BasketThrow-v0", **kwargs)`` (after ``import throw_env``) or
    ``BasketThrowEnv(**kwargs)``:

    | Argument              | Default           | Meaning                                     |
    |-----------------------|-------------------|---------------------------------------------|
    | layout                | ``"paper"``       | ``"paper"`` or ``"floor"`` (``BasketThrowFloor-v0``) |
    | knots                 | ``DEFAULT_KNOTS`` | any clamped quintic knot vector on [0, 1]   |
    | duration_range        | (0.3, 1.6)        | bounds of T (s)                             |
    | release_phase_range   | (0.3, 0.8)        | bounds of s_r                               |
    | wn                    | 150.0             | PD natural frequency (rad/s)                |
    | max_error             | 10.0              | error clip and unstable score (m)           |
    | render_mode           | None              | ``"rgb_array"`` (last frame of the throw) or ``"rgb_array_list"`` (all frames, 50 fps) |
    | width, height         | 640, 480          | rendered image size (pixels)                |

    Movements synthesized on other knots: fit the synthesizer on the env's knots,
    ``LWRSynthesizer(knots=env.unwrapped.knots)``, or make the env on the synthesizer's,
    ``gym.make("BasketThrow-v0", knots=synth.knots)``; ``encode`` refuses a mismatch.

    ## Version History
    * v0: initial version (issue 3 of basket-throw).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["rgb_array", "rgb_array_list"],
        "render_fps": 50,
    }

    def __init__(
        self,
        layout: str = "paper",
        knots: np.ndarray | None = None,
        duration_range: tuple[float, float] = DURATION_RANGE,
        release_phase_range: tuple[float, float] = RELEASE_PHASE_RANGE,
        wn: float = DEFAULT_WN,
        max_error: float = MAX_ERROR,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        if layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of "
                f"{self.metadata['render_modes']}, got {render_mode!r}"
            )
        t_lo, t_hi = (float(v) for v in duration_range)
        s_lo, s_hi = (float(v) for v in release_phase_range)
        if not (0.0 < t_lo < t_hi and math.isfinite(t_hi)):
            raise ValueError(f"duration_range must be 0 < lo < hi (s), got {duration_range}")
        if not (0.0 < s_lo < s_hi < 1.0):
            raise ValueError(
                f"release_phase_range must be 0 < lo < hi < 1, got {release_phase_range}"
            )
        if not (math.isfinite(max_error) and max_error > 0):
            raise ValueError(f"max_error must be a positive length (m), got {max_error}")
        self._kwargs = dict(
            layout=layout,
            knots=None if knots is None else np.array(knots),
            duration_range=duration_range,
            release_phase_range=release_phase_range,
            wn=wn,
            max_error=max_error,
            render_mode=render_mode,
            width=width,
            height=height,
        )
        self.layout = layout
        self.knots = validate_knots(DEFAULT_KNOTS if knots is None else knots).copy()
        self.knots.flags.writeable = False
        self.n_basis = basis_count(self.knots)
        self.duration_range = (t_lo, t_hi)
        self.release_phase_range = (s_lo, s_hi)
        self.max_error = float(max_error)
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)

        self.model = load_model()
        self.data = mujoco.MjData(self.model)
        self.controller = ThrowController(self.model, wn)
        jids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        self.joint_lower = self.model.jnt_range[jids, 0].copy()
        self.joint_upper = self.model.jnt_range[jids, 1].copy()
        self._basket_mocap = int(
            self.model.body_mocapid[
                mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "basket")
            ]
        )
        self._home = self.model.key_qpos[0, : len(JOINT_NAMES)].copy()
        n_dof = len(JOINT_NAMES)
        self._lo = np.concatenate([np.repeat(self.joint_lower, self.n_basis), [t_lo, s_lo]])
        self._hi = np.concatenate([np.repeat(self.joint_upper, self.n_basis), [t_hi, s_hi]])
        self.action_space = spaces.Box(-1.0, 1.0, (n_dof * self.n_basis + 2,), np.float32)
        if layout == "paper":
            low = (PAPER_AREA.x_min, PAPER_AREA.z_min)
            high = (PAPER_AREA.x_max, PAPER_AREA.z_max)
        else:
            low = (FLOOR_AREA.x_min, FLOOR_AREA.z_min)
            high = (FLOOR_AREA.x_max, FLOOR_AREA.z_max)
        self.observation_space = spaces.Box(
            np.array(low, np.float32), np.array(high, np.float32), (2,), np.float32
        )
        self._basket = np.array(low, dtype=np.float64)
        self._renderer: mujoco.Renderer | None = None
        self._frames: list[np.ndarray] = []
        self._entry: np.ndarray | None = None
        self._pose_start()

    # ------------------------------------------------------------------ codec
    def decode(self, action: np.ndarray) -> SplineMovement:
        """The movement (joint space, rad) an action in [-1, 1]^(7N+2) stands for.

        Raises:
            ValueError: on a wrong shape, NaN/inf, or values outside [-1, 1].
        """
        a = self._check_action(action)
        x = self._lo + 0.5 * (a + 1.0) * (self._hi - self._lo)
        n = self.n_basis
        coefficients = x[: 7 * n].reshape(7, n).T
        return SplineMovement(self.knots, coefficients, float(x[7 * n]), float(x[7 * n + 1]))

    def encode(self, movement: SplineMovement) -> np.ndarray:
        """The action (float32, (7N+2,)) of a joint-space movement on this env's knots.

        Raises:
            ValueError: if the knots differ from the env's (fit the synthesizer with
                ``knots=env.unwrapped.knots`` or make the env with ``knots=synth.knots``),
                the movement is not 7-D, or a coefficient, T or s_r lies outside the codec's
                ranges (joint limits, ``duration_range``, ``release_phase_range``).
        """
        if not isinstance(movement, SplineMovement):
            raise TypeError(f"encode expects a SplineMovement, got {type(movement).__name__}")
        if movement.knots.shape != self.knots.shape or not np.allclose(
            movement.knots, self.knots, rtol=0.0, atol=1e-12
        ):
            raise ValueError(
                f"the movement's knot vector ({len(movement.knots)} knots) differs from the "
                f"env's ({len(self.knots)} knots): fit the synthesizer on the env's knots, "
                f"LWRSynthesizer(knots=env.unwrapped.knots), or make the env with "
                f"gym.make(..., knots=synthesizer.knots)"
            )
        if movement.n_dof != 7:
            raise ValueError(
                f"the movement must be in joint space (7 DoF), got {movement.n_dof} dimensions"
            )
        x = np.concatenate(
            [movement.coefficients.T.ravel(), [movement.duration, movement.release_phase]]
        )
        a = 2.0 * (x - self._lo) / (self._hi - self._lo) - 1.0
        bad = np.flatnonzero(np.abs(a) > 1.0 + 1e-9)
        if bad.size:
            i = int(bad[0])
            n = self.n_basis
            if i < 7 * n:
                what = (
                    f"coefficient {i % n} of joint {JOINT_NAMES[i // n]!r} = {x[i]:.4f} rad "
                    f"outside its limits [{self._lo[i]:.3f}, {self._hi[i]:.3f}]"
                )
            elif i == 7 * n:
                what = f"duration T = {x[i]:.4f} s outside duration_range {self.duration_range}"
            else:
                what = (
                    f"release phase s_r = {x[i]:.4f} outside release_phase_range "
                    f"{self.release_phase_range}"
                )
            raise ValueError(f"the movement does not fit the action box: {what}")
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    def _check_action(self, action: Any) -> np.ndarray:
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(
                f"action must be a numeric array of shape {self.action_space.shape}"
            ) from None
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError("action holds NaN or infinite values")
        if np.any(np.abs(a) > 1.0 + 1e-6):
            raise ValueError("action values must lie in [-1, 1] (the action space's box)")
        return np.clip(a, -1.0, 1.0)

    # ------------------------------------------------------------------- gym API
    @property
    def basket_position(self) -> np.ndarray:
        """(3,) world position of the basket's rim centre (m)."""
        return goal_xyz(self._basket, self.layout)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Place the basket (random, or ``options["basket"]``) and return its position."""
        super().reset(seed=seed)
        if options is not None and options.get("basket") is not None:
            basket = np.asarray(options["basket"], dtype=np.float64)
            if basket.shape != (2,) or not np.all(np.isfinite(basket)):
                raise ValueError(
                    f"options['basket'] must be 2 finite numbers (m), got {options['basket']!r}"
                )
            low, high = self.observation_space.low, self.observation_space.high
            if np.any(basket < low - 1e-6) or np.any(basket > high + 1e-6):
                raise ValueError(
                    f"options['basket'] {basket.tolist()} lies outside the area "
                    f"{low.tolist()} .. {high.tolist()} (m)"
                )
        else:
            low = self.observation_space.low.astype(np.float64)
            high = self.observation_space.high.astype(np.float64)
            basket = self.np_random.uniform(low, high)
        self._basket = basket
        self._pose_start()
        self._frames = []
        return self._obs(), {"basket": self.basket_position}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Execute the whole throw the action encodes; always terminated=True."""
        movement = self.decode(action)
        goal = self.basket_position
        self._frames = []
        self._entry = None
        rendering = self.render_mode is not None
        observer = self._capture if self.render_mode == "rgb_array_list" else None
        result = self.controller.execute(
            self.data,
            movement,
            until="end" if rendering else "release",
            hold=self._flight_hold(movement, goal) if rendering else 0.0,
            observer=observer,
            observe_every=RENDER_EVERY,
        )
        if rendering:
            self.data.mocap_pos[self._basket_mocap] = goal
            if self.render_mode == "rgb_array":
                self._frames = [self._render_frame()]
        info = self._outcome(result, goal)
        reward = -float(info["error_m"])
        return self._obs(), reward, True, False, info

    def _outcome(self, result: Any, goal: np.ndarray) -> dict[str, Any]:
        if result.unstable:
            error, point, reached = self.max_error, np.zeros(3), False
        else:
            raw, crossing = miss_and_crossing(
                result.release_position, result.release_velocity, goal
            )
            error, point, reached = (
                min(float(raw), self.max_error),
                crossing.point,
                crossing.reached,
            )
        threshold = BASKET_RADIUS - BALL_RADIUS
        return {
            "error_m": float(error),
            "is_success": bool(error < threshold and not result.unstable),
            "release_position": np.array(result.release_position, dtype=np.float64),
            "release_velocity": np.array(result.release_velocity, dtype=np.float64),
            "release_time": float(result.release_time),
            "crossing_point": np.array(point, dtype=np.float64),
            "crossing_reached": bool(reached),
            "tracking_rmse": float(result.tracking_rmse),
            "torque_saturated": bool(result.torque_saturated),
            "unstable": bool(result.unstable),
            "basket": goal.copy(),
        }

    def _obs(self) -> np.ndarray:
        return self._basket.astype(np.float32)

    # -------------------------------------------------------------- rendering
    def _pose_start(self) -> None:
        """Arm at its rest posture holding the ball, basket at its place (for rendering)."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[: len(JOINT_NAMES)] = self._home
        self.data.mocap_pos[self._basket_mocap] = self.basket_position
        mujoco.mj_kinematics(self.model, self.data)
        self.controller._place_ball(
            self.data, self.data.site_xpos[self.controller.site].copy(), np.zeros(3)
        )
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def _flight_hold(self, movement: SplineMovement, goal: np.ndarray) -> Any:
        """Seconds to keep simulating after T so the video shows the ball into the basket."""
        depth = 0.11  # the ball's centre rests this far below the rim

        def hold(pos: np.ndarray, vel: np.ndarray) -> float:
            entry = rim_crossing(pos, vel, goal[2])
            inside = np.hypot(*(entry.point[:2] - goal[:2])) < BASKET_RADIUS - BALL_RADIUS
            self._entry = entry.point.copy() if bool(entry.reached) and inside else None
            crossing = rim_crossing(pos, vel, goal[2] - depth)
            flight = float(crossing.time) if bool(crossing.reached) else 1.0
            flight = min(flight, 3.0)
            return max(0.0, movement.release_time + flight - movement.duration) + 0.1

        return hold

    def _capture(self, data: mujoco.MjData, t: float, released: bool) -> None:
        data.mocap_pos[self._basket_mocap] = self.basket_position
        self._clamp_ball_in_basket(data)
        self._frames.append(self._render_frame())

    def _clamp_ball_in_basket(self, data: mujoco.MjData) -> None:
        """Once the drawn ball has entered the basket, let it drop straight down to the
        bottom (the parabola would carry it through the wall: the env has no contacts)."""
        adr = self.controller.ball_qadr
        goal = self.basket_position
        ball = data.qpos[adr : adr + 3]
        if self._entry is not None and ball[2] < goal[2]:
            ball[:2] = self._entry[:2]
            ball[2] = max(ball[2], goal[2] - 0.11)
        mujoco.mj_kinematics(self.model, data)  # also moves the basket (mocap) into place
        mujoco.mj_comPos(self.model, data)
        mujoco.mj_camlight(self.model, data)

    def _render_frame(self) -> np.ndarray:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        if self.render_mode == "rgb_array":
            self._clamp_ball_in_basket(self.data)
        self._renderer.update_scene(self.data, camera="side")
        return self._renderer.render().copy()

    def render(self) -> np.ndarray | list[np.ndarray] | None:
        """``"rgb_array"``: (H, W, 3) uint8, the last frame of the last throw (or the
        start pose). ``"rgb_array_list"``: the frames of the whole last throw at 50 fps."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; returning None")
            return None
        if self.render_mode == "rgb_array":
            return self._frames[-1].copy() if self._frames else self._render_frame()
        frames = self._frames or [self._render_frame()]
        return [f.copy() for f in frames]

    def close(self) -> None:
        """Release the renderer's OpenGL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # --------------------------------------------------------------- pickling
    def __getstate__(self) -> dict[str, Any]:
        rng = self._np_random
        return {
            "kwargs": self._kwargs,
            "basket": self._basket,
            "np_random": None if rng is None else rng.bit_generator.state,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])
        self._basket = np.asarray(state["basket"], dtype=np.float64)
        if state["np_random"] is not None:
            rng = np.random.Generator(np.random.PCG64())
            rng.bit_generator.state = state["np_random"]
            self._np_random = rng
        self._pose_start()

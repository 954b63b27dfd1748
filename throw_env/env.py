"""``BasketThrowEnv``: one throw per episode of a 7-DoF MuJoCo arm at a basket."""

# ruff: noqa: E501  (the class docstring is the env's manual; its tables are wide)

from __future__ import annotations

import dataclasses
import sys
import warnings
from types import FrameType
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import EzPickle
from gymnasium.vector import AutoresetMode

from throw_env.codec import DURATION_RANGE, RELEASE_PHASE_RANGE
from throw_env.control import DEFAULT_WN
from throw_env.core import BASKET_TOLERANCE, MAX_WN, ThrowCore, check_seed, throw_info
from throw_env.robot import RobotInstance, RobotModel
from throw_env.task import MAX_ERROR

__all__ = ["BASKET_TOLERANCE", "MAX_WN", "BasketThrowEnv"]

_EPISODE = ("_basket", "_observed", "_robot", "_np_random", "_np_random_seed")
"""What a pickle keeps besides the constructor's arguments: the basket and the generator."""
NEXT_STEP_WARNING = (
    "BasketThrowEnv runs in a Gymnasium vector env with autoreset_mode NEXT_STEP: every "
    "other step of each sub-env is a reset step (no throw, reward 0, actions ignored), so "
    "half of every rollout is wasted and per-episode logs that read info['final_info'] "
    "(CleanRL's episodic_return) see nothing. Use the native vector env, "
    "gym.make_vec('BasketThrow-v0', num_envs=N) (N throws every step), or pass "
    "vector_kwargs={'autoreset_mode': gymnasium.vector.AutoresetMode.SAME_STEP} "
    "(SyncVectorEnv(..., autoreset_mode=AutoresetMode.SAME_STEP)); see docs/clients.md."
)
"""The warning of an env reset by a next-step vector env (once per env, at its first
reset after a throw)."""


class BasketThrowEnv(ThrowCore, gym.Env, EzPickle):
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
    stays within the joint limits. The map is ``env.unwrapped.codec``
    (:class:`throw_env.codec.SplineActionCodec`): ``codec.encode(movement)``,
    ``codec.decode(action)`` and their batched forms. Actions may exceed [-1, 1] by
    ``throw_env.codec.ACTION_TOLERANCE`` (1e-6, float rounding) and are then clipped.
    Any array of real numbers is accepted (float32 or float64, a list, a CPU tensor);
    complex numbers, strings and other non-numbers raise ``TypeError`` (so does a torch
    tensor that requires grad: pass ``action.detach().cpu().numpy()``).

    ## Observation Space
    ``Box(low, high, (2,), float32)``: the basket's rim centre (m).

    | Layout    | obs[0]               | obs[1]                    |
    |-----------|----------------------|---------------------------|
    | ``paper`` | x in [1.2, 5.2] m    | z (height) in [0.1, 2.1] m; the basket is at (x, 0, z) |
    | ``floor`` | x in [1.2, 5.2] m    | y in [-1, 1] m; the basket stands on the floor, rim at z = 0.15 m |

    The areas, radii and the judge are :mod:`throw_env.task`'s (``PAPER``, ``FLOOR``).
    Every observation lies in ``observation_space`` (float32 rounding included).

    ## Rewards
    ``reward = -error_m``: the horizontal distance (m) between the basket's rim centre and
    the point where the ball's centre comes down through the rim's plane (the paper's
    error). If the ball never comes down through that plane, the error is the 3-D
    distance of the flight's apex to the rim centre. Errors are clipped at ``max_error``
    (10 m); an unstable simulation scores ``-max_error``.

    ## Starting State
    ``reset`` places the basket uniformly at random in the layout's area (from
    ``self.np_random``), or at ``options={"basket": (a, b)}`` (observation coordinates,
    m). A basket up to 1e-6 m outside the area is accepted and moved onto its edge;
    further out raises ``ValueError``. ``options`` other than a dict, or a basket that is
    not two real numbers, raise ``TypeError``; keys other than ``"basket"`` raise
    ``ValueError``.
    In ``step`` the arm starts at rest at the movement's first posture, holding the ball.

    ## Physics
    Computed-torque + PD tracking at 500 Hz (RK4, 2 ms) within the actuators' torque
    limits, the ball's mass lumped into the hand until release, the release at exactly
    t = s_r T with the hand's (``ball_site``'s) position and velocity, then the drag-free
    flight in closed form (``throw_env.ballistics``). See :mod:`throw_env.control`. The
    simulation stops at the release (the follow-through cannot change the flight), in
    every render mode: ``render()`` films the last throw on demand.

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
    | tracking_rmse      | RMS joint tracking error up to release (rad); NaN if unstable |
    | torque_saturated   | whether a commanded torque exceeded its limit            |
    | unstable           | the simulation diverged (NaN, MuJoCo warning, > 500 rad/s) |
    | basket             | (3,) the basket's rim centre (m)                         |

    On a robot other than ``"ideal"`` (``robot=``) two more keys: ``observed_basket``, (3,)
    the basket as the policy observed it (m: the observation is the true basket plus the
    robot's perception noise, drawn at ``reset``; the judge uses the true one), and
    ``measured_landing``, (3,) the crossing point as the robot measures it (m, with the
    same noise). The robot's random effects of a throw are drawn from ``self.np_random``.
    With ``domain_randomization=True`` one more: ``robot_seed``, the episode's robot.

    A NaN, infinite, out-of-box or wrongly shaped action raises ``ValueError``; an action
    that is not real numbers raises ``TypeError``. An unstable simulation is reported, never
    raised: ``error_m = max_error``, ``is_success=False``, ``unstable=True``, the release
    state and crossing point zeros and ``tracking_rmse`` NaN.

    ## Arguments
    ``gym.make("BasketThrow-v0", **kwargs)`` (after ``import throw_env``) or
    ``BasketThrowEnv(**kwargs)``:

    | Argument              | Default           | Meaning                                     |
    |-----------------------|-------------------|---------------------------------------------|
    | layout                | ``"paper"``       | ``"paper"`` or ``"floor"`` (``BasketThrowFloor-v0``) |
    | knots                 | ``DEFAULT_KNOTS`` | any clamped quintic knot vector on [0, 1]   |
    | duration_range        | (0.3, 1.6)        | bounds of T (s)                             |
    | release_phase_range   | (0.3, 0.8)        | bounds of s_r                               |
    | wn                    | 150.0             | PD natural frequency (rad/s), in (0, 1e6]   |
    | max_error             | 10.0              | error clip and unstable score (m)           |
    | render_mode           | None              | ``"rgb_array"`` (last frame of the throw) or ``"rgb_array_list"`` (all frames, 50 fps) |
    | width, height         | 640, 480          | rendered image size (pixels)                |
    | robot                 | ``"ideal"``       | who throws: ``"ideal"`` (commanded = executed), ``"realistic"`` or a ``RobotModel`` (:mod:`throw_env.robot`) |
    | robot_seed            | 0                 | which instance of the robot (its systematic effects) |
    | domain_randomization  | False             | draw a new robot instance (its systematic effects) at every ``reset``, from ``self.np_random`` after the basket; ``info["robot_seed"]`` names it. Needs a robot other than ``"ideal"`` and ``robot_seed`` 0 |

    A movement on other knots is encoded exactly when the env's knots refine its own
    (knot insertion); otherwise ``codec.encode`` raises and names the two fixes: fit the
    synthesizer on the env's knots, ``LWRSynthesizer(knots=env.unwrapped.codec.knots)``,
    or make the env on the synthesizer's, ``gym.make("BasketThrow-v0", knots=synth.knots)``.

    ## Version History
    * v0: initial version.
    """

    _spec: EnvSpec | None = None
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
        robot: str | RobotModel = "ideal",
        robot_seed: int = 0,
        domain_randomization: bool = False,
    ) -> None:
        modes = tuple(self.metadata["render_modes"])
        if render_mode is not None and render_mode not in modes:
            raise ValueError(f"render_mode must be None or one of {modes}, got {render_mode!r}")
        world = dict(
            layout=layout,
            knots=None if knots is None else np.array(knots),
            duration_range=duration_range,
            release_phase_range=release_phase_range,
            wn=wn,
            max_error=max_error,
            robot=robot,
            robot_seed=robot_seed,
            domain_randomization=domain_randomization,
        )
        ThrowCore.__init__(self, **world, n_throws=1)
        EzPickle.__init__(self, **world, render_mode=render_mode, width=width, height=height)
        self.render_mode = render_mode
        self.action_space = self.codec.action_space
        self.observation_space = self.basket_space
        self.scene = self.make_scene(render_mode, width, height)
        """The picture: the start pose and the last throw (:class:`throw_env.core.ThrowScene`)."""
        self._basket = np.array(self.task.area.low, dtype=np.float64)
        self._observed = self._basket
        self._robot: RobotInstance | None = None
        """The episode's robot (domain randomization; None: the core's own)."""
        self.scene.start(self.basket_position)
        self._check_autoreset: bool | None = False
        """False before the first throw; True after it, until the next reset checks who
        resets this env (:func:`warn_if_next_step`); None once checked."""

    @property
    def spec(self) -> EnvSpec | None:
        """The env's ``EnvSpec``; array-valued kwargs (``knots``) are kept as lists, so that
        ``spec.to_json()`` and ``gym.make(spec)`` work with every argument."""
        return self._spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        if value is not None and any(isinstance(v, np.ndarray) for v in value.kwargs.values()):
            kwargs = {
                k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in value.kwargs.items()
            }
            value = dataclasses.replace(value, kwargs=kwargs)
        self._spec = value

    # ------------------------------------------------------------------- gym API
    @property
    def basket_position(self) -> np.ndarray:
        """(3,) world position of the basket's rim centre (m)."""
        return self.task.goal_xyz(self._basket)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Place the basket (random, or ``options["basket"]``) and return its position.

        Args:
            seed: seeds ``self.np_random`` (a non-negative integer), or None.
            options: None, or a dict whose only key ``"basket"`` holds (a, b), the basket's
                position in observation coordinates (m), or None (random).

        Raises:
            TypeError: if ``seed`` is not an integer, ``options`` not a dict, or the basket
                not two real numbers.
            ValueError: for a negative seed, unknown option keys, or a basket that is not
                finite, not of shape (2,), or more than 1e-6 m outside the area.
        """
        if self._check_autoreset:
            self._check_autoreset = None
            warn_if_next_step(sys._getframe(1))
        basket = self.basket_option(options)
        super().reset(seed=check_seed(seed))
        self._basket = self.task.area.sample(self.np_random) if basket is None else basket
        self._observed = self.perceive(self._basket, self.np_random)
        self._robot = self.episode_robot(self.np_random)
        self.scene.start(self.basket_position)
        return self.observe(self._observed), {"basket": self.basket_position}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Execute the whole throw the action encodes; always terminated=True."""
        movement = self.codec.decode(action)
        if self._check_autoreset is False:
            self._check_autoreset = True
        thrown = self.throw(
            [movement], self._basket[None], [self.np_random], self._observed[None], [self._robot]
        )
        info = throw_info(thrown, 0)
        self.scene.thrown((movement, info["basket"].copy()))
        return self.observe(self._observed), -info["error_m"], True, False, info

    # -------------------------------------------------------------- rendering
    def render(self) -> np.ndarray | list[np.ndarray] | None:
        """``"rgb_array"``: (H, W, 3) uint8, the last frame of the last throw (or the
        start pose). ``"rgb_array_list"``: the frames of the whole last throw at 50 fps.
        The throw is filmed here, on demand (``step`` renders nothing)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; returning None")
            return None
        frames = self.scene.frames()
        if self.render_mode == "rgb_array":
            return frames[-1].copy()
        return [f.copy() for f in frames]

    def close(self) -> None:
        """Release the renderer's OpenGL context and the executor's threads."""
        self.scene.close()
        self.stop()

    # --------------------------------------------------------------- pickling
    def __getstate__(self) -> dict[str, Any]:
        """EzPickle's state (the constructor's arguments) and the episode's: the basket
        and the generator, so that a copy steps as the original does."""
        return {**EzPickle.__getstate__(self), **{key: getattr(self, key) for key in _EPISODE}}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Rebuild the env from its arguments (EzPickle), then restore the episode."""
        EzPickle.__setstate__(self, state)
        for key in _EPISODE:
            setattr(self, key, state[key])
        self.scene.start(self.basket_position)


def warn_if_next_step(frame: FrameType | None) -> None:
    """Warn (:data:`NEXT_STEP_WARNING`, a ``UserWarning``) if ``frame`` or a frame that
    called it runs a Gymnasium vector env's ``step`` in ``NEXT_STEP`` autoreset mode:
    ``VectorEnv.step`` (``SyncVectorEnv`` and any subclass or wrapper of it; the mode is
    its ``metadata["autoreset_mode"]``) or ``AsyncVectorEnv``'s worker. Gymnasium tells an
    env nothing of its vector env, so the callers are read, once per env; SB3's VecEnvs
    and other callers are not vector envs, and nothing is said."""
    while frame is not None:
        code = frame.f_code
        if code.co_name == "step" and code.co_varnames[:1] == ("self",):
            owner = frame.f_locals.get("self")
            if isinstance(owner, gym.vector.VectorEnv):
                mode = owner.metadata.get("autoreset_mode")
                break
        elif code.co_name == "_async_worker" and "autoreset_mode" in code.co_varnames:
            mode = frame.f_locals.get("autoreset_mode")
            break
        frame = frame.f_back
    else:
        return
    if mode is AutoresetMode.NEXT_STEP:
        warnings.warn(NEXT_STEP_WARNING, UserWarning, stacklevel=2)

"""The world of basket-throw: the task, the action codec, the arm and its controller, the
ball's flight, example throws and the env.

The three facts everything else reads: :mod:`throw_env.task` (areas, layouts, the judge),
:mod:`throw_env.codec` (what an action means) and :mod:`throw_env.control` (the controller's
law: how a movement becomes torques and a release). One throw: ``codec.decode ->
executor.execute -> controller.plan -> controller.run (servo_steps, finish) -> task.judge``.

Importing the package registers ``BasketThrow-v0`` (the paper's layout: the basket in the
vertical throwing plane) and ``BasketThrowFloor-v0`` (the basket on the floor at (x, y)) with
Gymnasium; see :class:`throw_env.env.BasketThrowEnv`. ``gym.make_vec(env_id, num_envs=N)``
gives their native vector env, :class:`throw_env.vector.BasketThrowVectorEnv` (N whole throws
per step on every core). ``BasketThrowGoal-v0`` is the same env with goal-conditioned
observations for hindsight relabeling (:class:`throw_env.goal_env.BasketThrowGoalEnv`).
"""

import ctypes.util
import importlib
import os
import sys

from gymnasium.envs.registration import WrapperSpec, register, registry


def _choose_gl_backend() -> None:
    """On a machine without a display, with ``MUJOCO_GL`` unset, pick MuJoCo's headless
    OpenGL backend (EGL, else OSMesa) before MuJoCo is imported: its default (GLFW) cannot
    open a context there. A backend the user set is left alone."""
    if os.environ.get("MUJOCO_GL") or sys.platform in ("darwin", "win32"):
        return
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    for backend, library in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(library):
            os.environ["MUJOCO_GL"] = backend
            return


_choose_gl_backend()

for _env_id, _layout in (("BasketThrow-v0", "paper"), ("BasketThrowFloor-v0", "floor")):
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="throw_env.env:BasketThrowEnv",
            vector_entry_point="throw_env.vector:BasketThrowVectorEnv",
            kwargs={"layout": _layout},
        )

if "BasketThrowGoal-v0" not in registry:  # goal-conditioned, for HER (any layout= kwarg)
    register(
        id="BasketThrowGoal-v0",
        entry_point="throw_env.goal_env:BasketThrowGoalEnv",
        additional_wrappers=(
            WrapperSpec("GoalRewardAccess", "throw_env.wrappers:GoalRewardAccess", {}),
        ),
    )

__all__: list[str] = []


def __getattr__(name: str) -> str:
    """``__version__``: ``synthesis.__version__`` (the one source), imported when asked."""
    if name == "__version__":
        return importlib.import_module("synthesis").__version__
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""The world of basket-throw: the task, the action codec, the arm and its controller, the
ball's flight, example throws and the env.

The three facts everything else reads: :mod:`throw_env.task` (areas, layouts, the judge),
:mod:`throw_env.codec` (what an action means) and :mod:`throw_env.control` (how a movement
is executed). One throw: ``codec.decode -> controller.execute -> task.judge``.

Importing the package registers ``BasketThrow-v0`` (the paper's layout: the basket in the
vertical throwing plane) and ``BasketThrowFloor-v0`` (the basket on the floor at (x, y)) with
Gymnasium; see :class:`throw_env.env.BasketThrowEnv`. ``gym.make_vec(env_id, num_envs=N)``
gives their native vector env, :class:`throw_env.vector.BasketThrowVectorEnv` (N whole throws
per step on every core).
"""

from gymnasium.envs.registration import register, registry

for _env_id, _layout in (("BasketThrow-v0", "paper"), ("BasketThrowFloor-v0", "floor")):
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="throw_env.env:BasketThrowEnv",
            vector_entry_point="throw_env.vector:BasketThrowVectorEnv",
            kwargs={"layout": _layout},
        )

__all__: list[str] = []

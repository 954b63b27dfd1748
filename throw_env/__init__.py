"""The world of basket-throw: the arm, the ball's flight, example throws and the env.

Importing the package registers ``BasketThrow-v0`` (the paper's layout: the basket in the
vertical throwing plane) and ``BasketThrowFloor-v0`` (the basket on the floor at (x, y)) with
Gymnasium; see :class:`throw_env.env.BasketThrowEnv`.
"""

from gymnasium.envs.registration import register, registry

for _env_id, _layout in (("BasketThrow-v0", "paper"), ("BasketThrowFloor-v0", "floor")):
    if _env_id not in registry:
        register(id=_env_id, entry_point="throw_env.env:BasketThrowEnv", kwargs={"layout": _layout})

__all__: list[str] = []

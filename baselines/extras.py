"""Which extra to install when an optional dependency is missing.

The core (``pip install basket-throw``) is the env, the synthesizers and the command line;
the rest comes in extras (``pyproject.toml``): ``rl`` (Stable-Baselines3, torch,
TensorBoard), ``plots`` (matplotlib, imageio, moviepy), ``study`` (Ray Tune, rliable,
Optuna, pandas) and ``zoo`` (RL Zoo). :func:`require` checks, before any work starts, that
an extra's modules can be imported (without importing them); :func:`missing_extra` turns
the ``ModuleNotFoundError`` of an extra's module into a :class:`MissingExtraError` that
names the extra. Only the standard library is imported here.
"""

from __future__ import annotations

import importlib.util

__all__ = ["EXTRA_MODULES", "MissingExtraError", "install_command", "missing_extra", "require"]

DISTRIBUTION = "basket-throw"
EXTRA_MODULES = {
    "rl": ("torch", "stable_baselines3", "tensorboard", "rich", "yaml"),
    "plots": ("matplotlib", "imageio", "moviepy"),
    "study": ("ray", "rliable", "optuna", "pandas"),
    "zoo": ("rl_zoo3", "requests"),
}
"""Extra -> the top-level modules it installs that the project imports."""


class MissingExtraError(ModuleNotFoundError):
    """An optional dependency is not installed; the message names the extra to install."""


def install_command(extra: str) -> str:
    """The pip command that installs ``extra``."""
    return f'pip install "{DISTRIBUTION}[{extra}]"'


def _extra_of(module: str) -> str | None:
    top = module.partition(".")[0]
    return next((extra for extra, names in EXTRA_MODULES.items() if top in names), None)


def _error(module: str, extra: str, needed_for: str) -> MissingExtraError:
    purpose = f" for {needed_for}" if needed_for else ""
    return MissingExtraError(
        f"{module} is not installed: it comes with the {extra!r} extra, needed{purpose}; "
        f"install it with {install_command(extra)}",
        name=module,
    )


def missing_extra(exc: ImportError, needed_for: str = "") -> MissingExtraError | None:
    """The :class:`MissingExtraError` of ``exc`` when the module it could not import
    belongs to an extra, else None (``exc`` itself if it already is one)."""
    if isinstance(exc, MissingExtraError):
        return exc
    extra = _extra_of(exc.name or "") if isinstance(exc, ModuleNotFoundError) else None
    return None if extra is None else _error(exc.name, extra, needed_for)


def require(*extras: str, needed_for: str = "") -> None:
    """Check that every module of the ``extras`` can be imported (found, not imported).

    Raises:
        MissingExtraError: naming the first missing module and its extra.
        ValueError: for an unknown extra.
    """
    for extra in extras:
        if extra not in EXTRA_MODULES:
            raise ValueError(f"unknown extra {extra!r}; extras: {', '.join(EXTRA_MODULES)}")
        for module in EXTRA_MODULES[extra]:
            if importlib.util.find_spec(module) is None:
                raise _error(module, extra, needed_for)

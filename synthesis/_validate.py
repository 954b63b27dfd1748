"""Input checks shared by the package: finite float arrays of stated shapes, fitted models."""

from __future__ import annotations

from typing import Any

import numpy as np

Dim = int | str
"""One axis of an accepted shape: an exact length (int), or a name (str, e.g. ``"Q"``) for a
length that may take any value."""


class NotFittedError(RuntimeError):
    """A model was used before its ``fit``."""


def format_shapes(shapes: tuple[tuple[Dim, ...], ...]) -> str:
    """The accepted shapes as text, e.g. ``(2,) or (Q, 2)``."""

    def one(shape: tuple[Dim, ...]) -> str:
        axes = ", ".join(str(axis) for axis in shape)
        return f"({axes},)" if len(shape) == 1 else f"({axes})"

    return " or ".join(one(shape) for shape in shapes)


def _matches(shape: tuple[int, ...], accepted: tuple[Dim, ...]) -> bool:
    return len(shape) == len(accepted) and all(
        isinstance(axis, str) or length == axis
        for length, axis in zip(shape, accepted, strict=True)
    )


def finite_array(value: Any, name: str, *shapes: tuple[Dim, ...]) -> np.ndarray:
    """``value`` as a float array, after checking that it has one of ``shapes`` and is finite.

    Args:
        value: anything :func:`numpy.asarray` converts to floats (an array of floats is
            returned as is, not copied).
        name: the argument's name, as the error messages call it.
        shapes: the accepted shapes, each a tuple of :data:`Dim` (``()`` is a scalar); none
            given: any shape.

    Returns:
        The float array.

    Raises:
        ValueError: naming ``name`` and the accepted shapes, if ``value`` is not numeric, has
            another shape, or holds NaN or infinite values.
    """
    accepted = f" of shape {format_shapes(shapes)}" if shapes else ""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a finite float array{accepted}: {exc}") from None
    if shapes and not any(_matches(array.shape, shape) for shape in shapes):
        raise ValueError(f"{name} must be a finite float array{accepted}, got shape {array.shape}")
    finite = np.isfinite(array)
    if not np.all(finite):
        first = tuple(int(i) for i in np.argwhere(~finite)[0])
        raise ValueError(
            f"{name} must be finite: it holds {int(np.sum(~finite))} NaN or infinite value(s), "
            f"the first at index {first}"
        )
    return array


def require_fitted(fitted: bool, model: object, how: str, method: str) -> None:
    """Raise :class:`NotFittedError` for a call of ``method`` on ``model`` unless ``fitted``.

    Args:
        fitted: whether ``model`` has been fitted.
        model: the model, named in the message by its class.
        how: how to fit it, e.g. ``"fit the synthesizer on a MovementLibrary (fit(library))"``.
        method: the method that was called.
    """
    if not fitted:
        raise NotFittedError(f"{type(model).__name__} is not fitted: {how} before {method}")

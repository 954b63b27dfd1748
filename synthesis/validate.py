"""Input checks shared by the package: arrays of real numbers, finite float arrays of stated
shapes, fitted models.

The exception contract: a value of the wrong *type* (a string, bytes, a dict, None, complex
numbers, a tensor that cannot be converted) raises ``TypeError``; a value of the right type
that is wrong (shape, NaN, out of range) raises ``ValueError``.
"""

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


def _described(value: Any, dtype: object = None) -> str:
    """What ``value`` is, for an error message: its type, and its (or ``dtype``) dtype."""
    dtype = getattr(value, "dtype", dtype)
    kind = type(value).__name__
    shown = dtype is not None and getattr(dtype, "kind", None) != "O"
    return f"{kind} of dtype {dtype}" if shown else kind


def numeric_array(value: Any, name: str, expected: str = "an array of real numbers") -> np.ndarray:
    """``value`` as a float64 array of any shape, if it holds real numbers.

    Booleans, integers and floats are accepted (an array of float64 is returned as is, not
    copied); so is anything :func:`numpy.asarray` turns into them (lists, a CPU tensor).

    Args:
        value: the argument.
        name: the argument's name, as the error messages call it.
        expected: what the argument must be, for the error messages.

    Raises:
        TypeError: naming ``name``, if ``value`` is not real numbers: strings, bytes, complex
            numbers, dicts, None, datetimes, objects, or something :func:`numpy.asarray`
            cannot convert (e.g. a torch tensor that requires grad: its message says how).
        ValueError: naming ``name``, for a ragged nested sequence.
    """
    if type(value) is np.ndarray and value.dtype == np.float64:
        return value
    try:
        raw = np.asarray(value)
    except ValueError as exc:  # a ragged nested sequence: the right type, a bad shape
        raise ValueError(f"{name} must be {expected}: {exc}") from None
    except (TypeError, RuntimeError) as exc:  # e.g. a tensor that requires grad
        raise TypeError(f"{name} must be {expected}, got {_described(value)}: {exc}") from None
    kind = raw.dtype.kind
    if kind in "biuf":
        return raw.astype(np.float64, copy=False)
    if kind == "O" and not any(item is None for item in raw.flat):
        try:  # e.g. Python integers beyond int64 (numpy would turn None into NaN)
            return raw.astype(np.float64)
        except (TypeError, ValueError):
            pass
    raise TypeError(f"{name} must be {expected}, got {_described(value, raw.dtype)}")


def finite_array(value: Any, name: str, *shapes: tuple[Dim, ...]) -> np.ndarray:
    """``value`` as a float array, after checking that it has one of ``shapes`` and is finite.

    Args:
        value: real numbers in any form :func:`numeric_array` accepts (an array of floats is
            returned as is, not copied).
        name: the argument's name, as the error messages call it.
        shapes: the accepted shapes, each a tuple of :data:`Dim` (``()`` is a scalar); none
            given: any shape.

    Returns:
        The float array.

    Raises:
        TypeError: naming ``name``, if ``value`` is not real numbers (see
            :func:`numeric_array`).
        ValueError: naming ``name`` and the accepted shapes, if ``value`` is ragged, has
            another shape, or holds NaN or infinite values.
    """
    accepted = f" of shape {format_shapes(shapes)}" if shapes else ""
    array = numeric_array(value, name, f"a finite float array{accepted}")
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

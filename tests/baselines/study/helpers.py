"""Helpers of the study's tests: synthetic tidy rows and the rliable marker."""

import importlib.util

import pytest

needs_rliable = pytest.mark.skipif(
    importlib.util.find_spec("rliable") is None, reason="rliable (the study extra) not installed"
)
"""Skips a test where rliable (the ``study`` extra) is not installed."""


def synthetic_rows(n_seeds: int = 5, budget: int = 100) -> list[dict]:
    """Seed s's mean error falls from 8 cm as 8 / (1 + throws / 10) / (1 + s)."""
    rows = []
    for s in range(n_seeds):
        for t in (0, 25, 50, 100):
            err = 8.0 / (1 + t / 10) / (1 + s)
            rows.append(
                {
                    "method": "m",
                    "seed": s,
                    "budget": budget,
                    "throws": t,
                    "mean_error_cm": err,
                    "median_error_cm": err / 2,
                    "success_rate": min(1.0, t / 100),
                }
            )
    return rows

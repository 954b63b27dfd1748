"""The environment's pinned default knot vector.

``DEFAULT_KNOTS`` is what :class:`synthesis.lwr.LWRSynthesizer` selects with its default
options on the paper's 0.5 m joint-space library, i.e.
``synthesis.knots.select_common_knots(throw_env.demos.make_library(0.5, space="joint"))``:
42 interior knots, N = 48 basis functions per joint, so the default action has
7 N + 2 = 338 dimensions. It is stored as a literal (not recomputed at import)
so that the env's action space stays fixed for ``BasketThrow-v0`` even if the designer or the
knot selection changes; ``tests/throw_env/test_joint_demos.py`` checks it still equals the
selection.
"""

from __future__ import annotations

import numpy as np

from synthesis.bspline import clamped_knots

DEFAULT_INTERIOR_KNOTS: tuple[float, ...] = (
    0.08118811881188118,
    0.17346938775510207,
    0.241635687732342,
    0.24669603524229075,
    0.2518518518518518,
    0.2576419213973799,
    0.2633663366336634,
    0.26930693069306927,
    0.2752475247524752,
    0.28118811881188116,
    0.2871287128712871,
    0.295049504950495,
    0.30978260869565216,
    0.326530612244898,
    0.33333333333333337,
    0.34438775510204084,
    0.3520408163265306,
    0.37244897959183676,
    0.4209183673469388,
    0.5502183406113538,
    0.5567685589519651,
    0.5633187772925764,
    0.5698689956331878,
    0.5764192139737991,
    0.5843520782396088,
    0.5916870415647921,
    0.5981481481481481,
    0.6055555555555555,
    0.6141304347826086,
    0.6211453744493393,
    0.6303797468354431,
    0.6377952755905512,
    0.6428571428571429,
    0.6544715447154471,
    0.6694560669456067,
    0.6746724890829695,
    0.7092592592592593,
    0.765079365079365,
    0.8091286307053942,
    0.826530612244898,
    0.9336734693877551,
    0.9566326530612246,
)
"""Interior knots (normalized time, strictly increasing inside (0, 1))."""

DEFAULT_KNOTS: np.ndarray = clamped_knots(DEFAULT_INTERIOR_KNOTS)
"""Clamped quintic knot vector on [0, 1] (six zeros, the interior knots, six ones)."""
DEFAULT_KNOTS.flags.writeable = False

__all__ = ["DEFAULT_INTERIOR_KNOTS", "DEFAULT_KNOTS"]

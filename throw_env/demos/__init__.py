"""Example throws designed with Eq. 13, and the :class:`~synthesis.MovementLibrary` of them.

- :mod:`~throw_env.demos.design`: the throw design (its description is that module's
  docstring): :func:`design_throw`, :func:`design_timing`, :class:`ThrowDesign`;
- :mod:`~throw_env.demos.path`: the hand path and the speed profile along it;
- :mod:`~throw_env.demos.joint`: the designs in joint space by inverse kinematics;
- :mod:`~throw_env.demos.libraries`: libraries of designed throws (:func:`make_library`,
  :func:`library_for_goals`, :func:`floor_library`, :func:`release_at_samples`);
- :mod:`~throw_env.demos.cache`: the on-disk cache of built libraries
  (``BASKET_THROW_CACHE``).

Goal areas, layouts and rim heights come from :mod:`throw_env.task`. Importing this package
does not import MuJoCo; building a joint-space library does.
"""

from throw_env.demos.design import (
    BASE_XZ,
    DESIGN_VERSION,
    ENTRY_ANGLE,
    DesignTiming,
    ThrowDesign,
    design_parameters,
    design_throw,
    design_timing,
    release_angles,
)
from throw_env.demos.joint import (
    JOINT_IK_STEP_TOL,
    JOINT_IK_TOL,
    JointConversion,
    joint_conversion,
    joint_library,
)
from throw_env.demos.libraries import (
    floor_library,
    library_for_goals,
    make_library,
    release_at_samples,
)
from throw_env.demos.path import (
    ARC_RADIUS,
    ARC_START,
    BLEND_LENGTH,
    FOLLOW_THROUGH,
    LINE_LENGTH,
    SHOULDER,
    START_POSITION,
)

__all__ = [
    "ARC_RADIUS",
    "ARC_START",
    "BASE_XZ",
    "BLEND_LENGTH",
    "DESIGN_VERSION",
    "ENTRY_ANGLE",
    "FOLLOW_THROUGH",
    "JOINT_IK_STEP_TOL",
    "JOINT_IK_TOL",
    "LINE_LENGTH",
    "SHOULDER",
    "START_POSITION",
    "DesignTiming",
    "JointConversion",
    "ThrowDesign",
    "design_parameters",
    "design_throw",
    "design_timing",
    "floor_library",
    "joint_conversion",
    "joint_library",
    "library_for_goals",
    "make_library",
    "release_angles",
    "release_at_samples",
]

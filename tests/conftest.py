"""Test-session set-up shared by all test folders."""

import os

# Headless rendering: MuJoCo picks its OpenGL backend when it is first imported, which may
# be in any test module, so the choice is made here, before any of them.
os.environ.setdefault("MUJOCO_GL", "egl")

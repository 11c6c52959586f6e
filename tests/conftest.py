"""MuJoCo picks its GL backend at first import: default to EGL (headless) before any test module loads it."""

import models  # noqa: F401  (sets the headless MUJOCO_GL default before any test module imports MuJoCo)

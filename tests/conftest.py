"""MuJoCo picks its GL backend at first import: default to EGL (headless) before any test module loads it."""

import os

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

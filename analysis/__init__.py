"""Experiments, outputs and the `sqkf` command line (DESIGN §5: analysis -> tasks -> models; analysis -> sqkf)."""

import models  # noqa: F401  (sets the headless MUJOCO_GL default before anything imports MuJoCo)

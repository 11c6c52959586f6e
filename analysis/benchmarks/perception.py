"""Benchmark: perception cost per decision step for the three robots (render, detection, fusion), with the
bare renderer's share, in one run.

Run with ``python -m analysis.benchmarks.perception``. The MuJoCo world (``realistic`` preset) is reset,
the robots are placed around the box (each 1 m from a face, looking at it: every robot detects the box,
the costliest case), and ``--repeats`` decision steps are timed, interleaved with the same number of bare
renders:

- **perception**: ``PerceivedState.perceive()``: per robot, one render of its onboard camera, blob
  detection and the box estimate; then the team's fusion.
- **bare render**: for each robot, one ``update_scene`` + ``render`` of a plain ``mujoco.Renderer`` with
  the same size and scene flags, nothing else.

What perception adds on top of rendering (detection, box estimate, fusion) is measured inside the same
calls (a perception's time less its own renders' time) and set against the bare render; it is split into
the blob detection and the box estimate (``perceiver.Timing``) and the team's fusion (the rest).

The fastest of each is reported (the minimum is what the code costs; slower runs are other work on the
shared machine), with the medians beside. Goal (issue 11): at most 40 ms per decision step for all three
robots, with detection and fusion at most 30% on top of the bare render.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from tasks.box_task import BoxPushingTask  # noqa: E402
from tasks.mujoco import Randomization, make_env  # noqa: E402
from tasks.mujoco.perception.camera import CameraConfig  # noqa: E402
from tasks.mujoco.perception.state_source import PerceivedState  # noqa: E402

#: Robot poses around a box at the origin with yaw 0: 1 m from the px, py and ny faces, facing them.
_POSES = [(1.6 + 0.131, 0.1, math.pi), (0.1, 1.4 + 0.131, -math.pi / 2), (-0.1, -1.4 - 0.131, math.pi / 2)]


def _bare_renderers(env, config: CameraConfig) -> list:
    m = env.physics.model.ptr
    out = []
    samples = int(m.vis.quality.offsamples)
    m.vis.quality.offsamples = config.multisamples
    try:
        for rb in env.task.robots:
            r = mujoco.Renderer(m, config.height, config.width)
            r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(config.shadows)
            r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = int(config.reflections)
            r.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = int(config.skybox)
            out.append((r, rb.mjcf_model.find("camera", "onboard").full_identifier))
    finally:
        m.vis.quality.offsamples = samples
    return out


def run(repeats: int = 30, width: int = 160, height: int = 120, seed: int = 0) -> dict:
    """Time ``repeats`` perceptions and bare renders; returns the costs per decision step [s]."""
    camera = CameraConfig(width=width, height=height)
    env = make_env("realistic", seed=seed, definition=BoxPushingTask(obstacle_count_range=(0, 0)),
                   randomization=Randomization.nominal())
    env.reset()
    env.task.place(env.physics, box=(0.0, 0.0, 0.0), robots=_POSES, obstacles=[], goal=(3.0, 3.0))
    cfg = env.task.config
    for _ in range(round(cfg.sensing_period / cfg.control_timestep) + 1):  # a scan of the placed layout
        timestep = env.step([np.zeros(2)] * len(env.action_spec()))
    source = PerceivedState(env, camera)
    source.observe(timestep.observation)
    bare = _bare_renderers(env, camera)
    data = env.physics.data.ptr
    seen = source.perceive()
    perception, render, blobs, estimate, bare_times = [], [], [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        seen = source.perceive() and seen
        perception.append(time.perf_counter() - t0)
        render.append(sum(p.timing.render for p in source.perceivers))
        blobs.append(sum(p.timing.blobs for p in source.perceivers))
        estimate.append(sum(p.timing.estimate for p in source.perceivers))
        t0 = time.perf_counter()
        for r, cam in bare:
            r.update_scene(data, camera=cam)
            r.render()
        bare_times.append(time.perf_counter() - t0)
    for r, _ in bare:
        r.close()
    source.close()
    return {"perception": np.array(perception), "render": np.array(render), "blobs": np.array(blobs),
            "estimate": np.array(estimate), "bare": np.array(bare_times), "seen": seen,
            "views": [v.seen for v in source.views]}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="decision steps timed (default 30)")
    parser.add_argument("--width", type=int, default=160, help="image width [px] (default 160)")
    parser.add_argument("--height", type=int, default=120, help="image height [px] (default 120)")
    args = parser.parse_args(argv)
    res = run(args.repeats, args.width, args.height)
    ms = {k: 1e3 * res[k] for k in ("perception", "render", "blobs", "estimate", "bare")}
    best = {k: float(v.min()) for k, v in ms.items()}
    med = {k: float(np.median(v)) for k, v in ms.items()}
    over = ms["perception"] - ms["render"]  # detection, box estimate and fusion, within the same calls
    other = float(over.min())
    print(f"three robots, {args.width}x{args.height}, MUJOCO_GL={os.environ.get('MUJOCO_GL')}, "
          f"{args.repeats} decision steps; every robot saw the box: {res['views']}")
    print(f"perception per decision step: best {best['perception']:.1f} ms, median {med['perception']:.1f} ms "
          f"(goal <= 40 ms)")
    fusion = ms["perception"] - ms["render"] - ms["blobs"] - ms["estimate"]
    print(f"  of which (best) render {best['render']:.1f} ms, blob detection {best['blobs']:.2f} ms, box estimate "
          f"{best['estimate']:.2f} ms, team fusion {float(fusion.min()):.2f} ms")
    print(f"bare renderer (3 renders): best {best['bare']:.1f} ms, median {med['bare']:.1f} ms; "
          f"share of perception {best['bare'] / best['perception']:.0%}")
    print(f"detection + fusion on top of the bare render: {other:.1f} ms = {other / best['bare']:.0%} "
          f"(goal <= 30%)")


if __name__ == "__main__":
    main()

"""Determinism across fresh processes, and robustness of randomized episodes under random commands."""

import hashlib
import subprocess
import sys
import textwrap

import numpy as np

from analysis import robustness

_SCRIPT = textwrap.dedent("""
    import hashlib
    import numpy as np
    from tasks.mujoco import make_env

    env = make_env("realistic", seed=7, time_limit=1e9)
    commands = np.random.RandomState(8)
    specs = env.action_spec()
    h = hashlib.sha256()
    ts = env.reset()
    for _ in range(1000):
        ts = env.step([commands.uniform(s.minimum, s.maximum, size=s.shape) for s in specs])
        h.update(env.physics.data.qpos.tobytes())
        h.update(env.physics.data.qvel.tobytes())
        for obs in ts.observation:
            for value in obs.values():
                h.update(np.ascontiguousarray(value).tobytes())
    print(h.hexdigest())
""")


def _run_fresh() -> str:
    out = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True, check=True,
                         timeout=300)
    return out.stdout.strip().splitlines()[-1]


def test_same_seed_gives_bit_identical_trajectories_in_fresh_processes():
    first, second = _run_fresh(), _run_fresh()
    assert len(first) == 64
    assert first == second


def test_different_seeds_differ():
    from tasks.mujoco import make_env

    poses = []
    for seed in (0, 1):
        env = make_env("realistic", seed=seed)
        env.reset()
        poses.append(hashlib.sha256(env.physics.data.qpos.tobytes()).hexdigest())
    assert poses[0] != poses[1]


def test_randomized_episodes_raise_no_warnings_and_no_nans():
    counts = robustness.run(episodes=10, steps=60, seed=3, preset="realistic")
    assert counts["episodes"] == 10
    assert sum(counts["warnings"].values()) == 0, counts["warnings"]
    assert counts["physics_errors"] == 0
    assert counts["nonfinite"] == 0
    # The randomization really covered friction, mass and obstacles.
    assert counts["wheel_friction"][1] - counts["wheel_friction"][0] > 0.05
    assert counts["box_mass"][1] - counts["box_mass"][0] > 0.5
    assert counts["obstacles"] >= 10
    assert np.isfinite(counts["control_steps"])


def test_robustness_cli_prints_counts(capsys):
    assert robustness.main(["--episodes", "2", "--steps", "10"]) == 0
    out = capsys.readouterr().out
    assert "MuJoCo warnings 0" in out and "non-finite steps 0" in out

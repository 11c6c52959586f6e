"""Wheel slip and dead-reckoning drift, measured from the contact physics and printed (run with -s)."""

import numpy as np
import pytest

from .helpers import PARKED, scripted_env, settle


def push_and_turn(wheel_friction, box_mass, preset="perfect", seed=0, robot=0, speed=0.4):
    """Robot ``robot`` pushes the box 4 s from its rear face, backs off 1 s, turns in place 2 s and drives 2 s.

    Returns the mean slip ratio over the push, the box's travel [m], the final dead-reckoning position error
    [m] and the path length the encoders measured [m].
    """
    env = scripted_env(preset, seed=seed, wheel_friction=wheel_friction, box_mass=box_mass)
    task, physics = env.task, env.physics
    rb = task.robots[robot]
    robots = list(PARKED)
    robots[robot] = (-1.0 - 0.6 - task._front_extent[robot] - 0.01, 0.0, 0.0)
    task.place(physics, box=(-1.0, 0.0, 0.0), robots=robots, obstacles=[], goal=(3.0, 0.0))
    settle(env)
    w = speed / rb.wheel_radius
    box_start = task.box_pose(physics)[0]

    def drive(left, right, steps):
        for _ in range(steps):
            actions = [np.zeros(2) for _ in task.robots]
            actions[robot] = np.array([left, right])
            env.step(actions)

    drive(w, w, 40)
    slip = float(task.slip_summary()[robot]["mean"].mean())
    box_travel = task.box_pose(physics)[0] - box_start
    drive(-w, -w, 10)
    drive(-w, w, 20)
    drive(w, w, 20)
    drive(0.0, 0.0, 5)
    error = float(np.hypot(*task.pose_errors(physics)[robot][:2]))
    return slip, box_travel, error, float(task.odometry_distance()[robot])


def test_slip_and_drift_rise_with_lower_friction_and_heavier_box():
    runs = {
        "mu 1.0, box 12 kg": push_and_turn(1.0, 12.0),
        "mu 0.6, box 12 kg": push_and_turn(0.6, 12.0),
        "mu 0.8, box  6 kg": push_and_turn(0.8, 6.0),
        "mu 0.8, box 12 kg": push_and_turn(0.8, 12.0),
    }
    print()
    for name, (slip, travel, error, dist) in runs.items():
        print(f"3-AT push-and-turn, {name}: mean slip ratio during the push {slip:.3f}, box moved {travel:.2f} m, "
              f"dead-reckoning error {error * 1000:.0f} mm after {dist:.2f} m")
    hi_mu, lo_mu = runs["mu 1.0, box 12 kg"], runs["mu 0.6, box 12 kg"]
    light, heavy = runs["mu 0.8, box  6 kg"], runs["mu 0.8, box 12 kg"]
    assert lo_mu[0] > hi_mu[0] > 0.0
    assert heavy[0] > light[0] > 0.0
    assert lo_mu[2] > hi_mu[2]
    assert heavy[2] > light[2]


def test_perfect_odometry_matches_ground_truth_without_slip():
    """3-DX alone, 1 m straight at 0.2 m/s on nominal friction, `perfect` sensors: error below 1 mm."""
    env = scripted_env("perfect")
    task, physics = env.task, env.physics
    settle(env)
    rb = task.robots[1]
    w = 0.2 / rb.wheel_radius
    start = task.true_poses(physics)[1]
    for k in range(60):
        actions = [np.zeros(2) for _ in task.robots]
        if k < 50:
            actions[1] = np.array([w, w])
        env.step(actions)
    driven = float(np.hypot(*(task.true_poses(physics)[1][:2] - start[:2])))
    error = float(np.hypot(*task.pose_errors(physics)[1][:2]))
    print(f"\nperfect sensors, no slip: drove {driven:.4f} m, dead-reckoning error {error * 1000:.4f} mm")
    assert driven > 0.95
    assert error < 1e-3


def _error_growth(seeds, preset):
    """Dead-reckoning error per metre driven of a 3-DX driving 1.8 m, turning left 90° and driving 0.9 m at
    0.3 m/s (an open path, so that heading errors do not cancel), one value per seed."""
    growth = []
    for seed in seeds:
        env = scripted_env(preset, seed=seed)
        task, physics = env.task, env.physics
        settle(env)
        w = 0.3 / task.robots[1].wheel_radius
        script = [(w, w, 60), (-w / 2, w / 2, 16), (w, w, 30), (0.0, 0.0, 5)]
        for left, right, steps in script:
            for _ in range(steps):
                actions = [np.zeros(2) for _ in task.robots]
                actions[1] = np.array([left, right])
                env.step(actions)
        error = float(np.hypot(*task.pose_errors(physics)[1][:2]))
        growth.append(error / task.odometry_distance()[1])
    return np.array(growth)


def test_realistic_error_growth_per_metre():
    growth = _error_growth(range(4), "realistic")
    print(f"\nrealistic sensors, 3-DX L-shaped path: dead-reckoning error {1000 * growth.mean():.1f} mm per metre "
          "driven "
          f"(seeds 0-3: {np.round(1000 * growth, 1)})")
    assert np.all(growth > 0.0)
    assert growth.mean() < 0.2


@pytest.mark.experiment
def test_realistic_error_growth_per_metre_many_seeds():
    for preset in ("perfect", "realistic", "noisy"):
        growth = _error_growth(range(20), preset)
        print(f"\n{preset}: dead-reckoning error per metre driven over 20 seeds: mean {1000 * growth.mean():.1f} mm/m, "
              f"median {1000 * np.median(growth):.1f}, 90th percentile {1000 * np.percentile(growth, 90):.1f}")

"""Noise presets and corruptors, the communication model and the dead-reckoning arithmetic."""

import dataclasses
import math

import numpy as np
import pytest

from sqkf.errors import ConfigError
from tasks.mujoco.sensors import noise
from tasks.mujoco.sensors.comms import CommsConfig, CommunicationChannel
from tasks.mujoco.sensors.odometry import DeadReckoning


def test_presets_are_frozen_and_named():
    assert set(noise.preset_names()) >= {"perfect", "realistic"}
    p = noise.get_preset("realistic")
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.laser_noise_std = 0.0
    perfect = noise.get_preset("perfect")
    assert all(getattr(perfect, f.name) in (0.0, False) for f in dataclasses.fields(perfect))


def test_unknown_preset_lists_accepted():
    with pytest.raises(ConfigError, match=r"unknown sensor noise preset 'shiny'; accepted: perfect, realistic"):
        noise.get_preset("shiny")


def test_negative_noise_rejected():
    with pytest.raises(ConfigError, match=r"compass_noise_std must be a finite number >= 0, got -0.1"):
        noise.SensorNoise(compass_noise_std=-0.1)
    with pytest.raises(ConfigError, match=r"laser_dropout is a probability in \[0, 1\]"):
        noise.SensorNoise(laser_dropout=1.5)


def test_encoder_quantization_and_jitter():
    rs = np.random.RandomState(0)
    enc = noise.EncoderCorruptor(500 * 38.3 * 4, noise.get_preset("realistic"))
    angles = np.array([0.1234567, -2.0])
    out = enc(angles, rs)
    ticks = out / enc.resolution
    np.testing.assert_allclose(ticks, np.round(ticks), atol=1e-9)
    assert np.all(np.abs(out - angles) < 6 * enc.resolution)
    exact = noise.EncoderCorruptor(1000, noise.get_preset("perfect"))
    np.testing.assert_array_equal(exact(angles, rs), angles)


def test_compass_bias_is_per_episode():
    rs = np.random.RandomState(1)
    c = noise.CompassCorruptor(noise.SensorNoise(compass_bias_std=0.1))
    c.reset(rs)
    first = [c(0.0, rs) for _ in range(3)]
    assert first[0] == first[1] == first[2] == pytest.approx(c.bias)
    c.reset(rs)
    assert c(0.0, rs) != first[0]
    assert -math.pi <= c(math.pi - 1e-9 + 1.0, rs) < math.pi


def test_range_noise_dropout_and_max_range():
    rs = np.random.RandomState(2)
    r = noise.RangeCorruptor(1.5, noise_std=0.01, dropout=0.5)
    true = np.full(2000, 1.0)
    true[:10] = 1.5
    out = r(true, rs)
    assert np.all(out[:10] == 1.5)  # no return stays no return
    hits = out[10:] < 1.5
    assert 0.4 < hits.mean() < 0.6
    assert abs(np.std(out[10:][hits]) - 0.01) < 0.002
    assert np.all((out >= 0.0) & (out <= 1.5))


def test_comms_ideal_delay_and_drop():
    rs = np.random.RandomState(3)
    ideal = CommunicationChannel(3, 2)
    ideal.exchange(np.arange(6.0).reshape(3, 2), rs)
    msgs, age = ideal.peers(0)
    np.testing.assert_array_equal(msgs, [[2, 3], [4, 5]])
    np.testing.assert_array_equal(age, [0, 0])

    delayed = CommunicationChannel(2, 1, CommsConfig(delay=2))
    for t in range(4):
        delayed.exchange(np.array([[10.0 + t], [20.0 + t]]), rs)
        msgs, age = delayed.peers(1)
        if t < 2:
            assert age[0] == -1
        else:
            assert msgs[0, 0] == 10.0 + t - 2 and age[0] == 2

    lossy = CommunicationChannel(3, 1, CommsConfig(drop_prob=0.5))
    for _ in range(200):
        lossy.exchange(np.zeros((3, 1)), rs)
    assert 0.4 < lossy.dropped_count / lossy.sent_count < 0.6
    with pytest.raises(ConfigError, match=r"comms drop_prob must be a finite number >= 0 and < 1, got"):
        CommsConfig(drop_prob=1.0)
    with pytest.raises(ConfigError, match=r"delay must be an integer >= 0"):
        CommsConfig(delay=-1)


def test_dead_reckoning_arc_matches_geometry():
    """Constant wheel speeds trace a circle of radius b/2 (v_r + v_l)/(v_r - v_l)."""
    r, b = 0.1, 0.4
    odo = DeadReckoning(r, b, compass_gain=0.0)
    odo.reset(np.zeros(3), 0.0, 0.0)
    wl, wr, dt, steps = 2.0, 3.0, 0.01, 1000
    for k in range(1, steps + 1):
        odo.update(wl * dt * k, wr * dt * k, None)
    v, omega = r * (wl + wr) / 2, r * (wr - wl) / b
    t = steps * dt
    expected = np.array([v / omega * math.sin(omega * t), v / omega * (1 - math.cos(omega * t))])
    np.testing.assert_allclose(odo.pose[:2], expected, atol=1e-4)
    assert odo.pose[2] == pytest.approx(math.remainder(omega * t, 2 * math.pi), abs=1e-9)


def test_dead_reckoning_compass_gain_one_follows_compass():
    odo = DeadReckoning(0.1, 0.4, compass_gain=1.0)
    odo.reset(np.zeros(3), 0.0, 0.0)
    odo.update(1.0, 1.5, 0.3)
    assert odo.pose[2] == pytest.approx(0.3)
    with pytest.raises(ConfigError, match=r"compass_gain must lie in \[0, 1\]"):
        DeadReckoning(0.1, 0.4, compass_gain=2.0)


def test_comms_exchange_all_matches_exchange_then_all_peers():
    rs = np.random.RandomState(4)
    for config in (CommsConfig(), CommsConfig(delay=1), CommsConfig(drop_prob=0.4)):
        a, b = CommunicationChannel(3, 4, config), CommunicationChannel(3, 4, config)
        rs_a, rs_b = np.random.RandomState(9), np.random.RandomState(9)
        for _ in range(6):
            msgs = rs.normal(size=(3, 4))
            got = a.exchange_all(msgs, rs_a)
            b.exchange(msgs, rs_b)
            want = b.all_peers()
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])
            np.testing.assert_array_equal(a.inbox, b.inbox)
            np.testing.assert_array_equal(a.received_step, b.received_step)
            assert (a.sent_count, a.dropped_count, a.step_count) == (b.sent_count, b.dropped_count, b.step_count)
            for r in range(3):
                np.testing.assert_array_equal(a.peers(r)[0], b.peers(r)[0])
                np.testing.assert_array_equal(a.peers(r)[1], b.peers(r)[1])


def test_fused_proprioception_matches_the_corruptors():
    """``Proprioception.read`` (Python floats, one noise draw) equals the per-kind corruptor calls."""
    from tasks.mujoco import make_env

    for preset in ("perfect", "realistic", "noisy"):
        env = make_env(preset, seed=1)
        env.reset()
        rs = np.random.RandomState(2)
        for _ in range(5):
            env.step([rs.uniform(-5.0, 5.0, size=2) for _ in range(3)])
        prop, data = env.task.sensors.proprioception, env.physics.data.ptr
        fast = prop.sample(data, np.random.Generator(np.random.PCG64(3)))
        ref = prop.sample_reference(data, np.random.Generator(np.random.PCG64(3)))
        np.testing.assert_allclose(np.concatenate(fast.encoders), np.concatenate(ref.encoders), rtol=0, atol=1e-12)
        for key in ("compass", "gyro", "accelerometer", "sides"):
            np.testing.assert_allclose(getattr(fast, key), getattr(ref, key), rtol=0, atol=1e-12, err_msg=key)


def test_compiled_team_sensing_matches_the_reference_formulas():
    """The task's compiled per-step sensing (``sense_team``): each wheel's slip equals ``WheelSlipGauge``'s numpy
    slip ratio, and each pose estimate equals the dead-reckoning equations (module ``odometry``) written out
    here, fed with the observed (corrupted) encoders and compass."""
    from tasks.mujoco import make_env

    env = make_env("realistic", seed=5, privileged_observations=True)
    start = env.reset().observation
    task, physics = env.task, env.physics
    data = physics.data.ptr
    states = []
    for i, rb in enumerate(task.robots):
        left, right = rb.side_weights @ data.qpos[rb.wheel_qpos_adr]  # the true angles at the reset
        states.append([*start[i]["pose_estimate"], left, right])  # the surveyed start pose
    k = task.config.compass_gain

    def wrap(a):
        return (a + math.pi) % (2 * math.pi) - math.pi

    rs = np.random.RandomState(6)
    for _ in range(40):
        obs = env.step([rs.uniform(-6.0, 6.0, size=2) for _ in task.robots]).observation
        for i, (rb, (r, b)) in enumerate(zip(task.robots, task.sensors.odometry_constants)):
            np.testing.assert_allclose(obs[i]["privileged_wheel_slip"], task.slip_ratios(physics)[i], rtol=0,
                                       atol=1e-12)
            x, y, theta, last_left, last_right = states[i]
            left, right = rb.side_weights @ obs[i]["wheel_encoders"]
            ds = r * ((right - last_right) + (left - last_left)) / 2
            theta_new = theta + r * ((right - last_right) - (left - last_left)) / b
            theta_new = wrap(theta_new + k * wrap(obs[i]["compass"][0] - theta_new))
            mid = theta + wrap(theta_new - theta) / 2
            states[i] = [x + ds * math.cos(mid), y + ds * math.sin(mid), theta_new, left, right]
            np.testing.assert_allclose(obs[i]["pose_estimate"], states[i][:3], rtol=0, atol=1e-9)


def test_compiled_range_readings_match_the_numpy_path():
    """``RangeCorruptor.readings_into`` (compiled) equals ``ranging.hit_returns``, the minimum over each
    reading's rays and ``corrupt_returns``, on misses, hits beyond range, negative offset hits, dropouts and
    quantization."""
    from tasks.mujoco.sensors import ranging

    rs = np.random.Generator(np.random.PCG64(8))
    dist = rs.uniform(-0.5, 2.0, size=600)
    dist[dist < 0.0] = -1.0  # mj_multiRay's no hit
    for offsets, rays, corruptor in (
            (None, 1, noise.RangeCorruptor(1.5, noise_std=0.015, dropout=0.1)),
            (rs.uniform(0.0, 0.2, size=600), 5, noise.RangeCorruptor(1.5, 0.03, 0.2, resolution=0.02)),
            (rs.uniform(0.0, 0.2, size=600), 3, noise.RangeCorruptor(1.5, 0.0, 0.0))):
        readings = len(dist) // rays
        draws = corruptor.draw(rs, (readings,))
        returns = ranging.hit_returns(dist, offsets, 1.5)
        want = corruptor.corrupt_returns(np.minimum.reduce(returns.reshape(readings, rays), axis=1), draws)
        got = np.empty(readings)
        corruptor.readings_into(dist, offsets, rays, draws, got)
        np.testing.assert_array_equal(got, want)
        assert np.any(want == 1.5) and np.all((want >= 0.0) & (want <= 1.5))

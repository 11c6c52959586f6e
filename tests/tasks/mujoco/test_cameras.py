import mujoco

from tasks.mujoco import make_env


def test_tracking_camera_targets_the_box():
    env = make_env(preset="perfect", seed=1)
    env.reset()
    m = env.physics.model.ptr
    cam = m.camera(env.task._arena.mjcf_model.find("camera", "tracking").full_identifier)
    assert cam.mode[0] == mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODY
    assert m.body(int(cam.targetbodyid[0])).name.endswith("box")

"""Every MuJoCo scene under models/ compiles, steps without warnings, has the expected sensors."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from scalf_casadi import config, conventions

SCENES = sorted(config.MODEL_DIR.glob("*/scene*.xml"))
N_SENSORDATA = 46  # IMU quat 4 + gyro 3 + accelerometer 3, then q, dq, tau of 12 joints

EXPECTED_SENSORS = (
    [("imu_quat", 4), ("imu_gyro", 3), ("imu_acc", 3)]
    + [(f"{leg}_{j}_{kind}", 1) for kind in ("q", "dq", "tau")
       for leg in conventions.LEGS for j in conventions.JOINTS_PER_LEG]
)


def test_scenes_found():
    assert any(p.parent.name == "scalf3" and p.name == "scene.xml" for p in SCENES)


@pytest.mark.parametrize("path", SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
@pytest.mark.parametrize("start", ["qpos0", "home"])
def test_scene_steps_without_warnings(path, start):
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    if start == "home":
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    for _ in range(100):
        mujoco.mj_step(m, d)
    warnings = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(d.warning)
                if w.number}
    assert not warnings, warnings
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.sensordata))


@pytest.mark.parametrize("path", SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_scene_sensors_and_keyframe(path):
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.nsensordata == N_SENSORDATA
    got = [(m.sensor(i).name, int(m.sensor_dim[i])) for i in range(m.nsensor)]
    assert got == EXPECTED_SENSORS
    assert m.key("home").name == "home"
    # the IMU sits at the trunk centre (frame B)
    imu = m.site("imu").id
    assert m.site_bodyid[imu] == m.body("trunk").id
    assert np.all(m.site_pos[imu] == 0.0)
    assert m.opt.timestep == 0.001 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # actuators and joints by name, in any order in the file
    for name in conventions.ACTUATOR_NAMES:
        assert m.actuator(name).trnid[0] == m.joint(f"{name}_joint").id

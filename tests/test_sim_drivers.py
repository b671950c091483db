"""The ``mujoco`` and ``pybullet`` drivers through the Driver lifecycle, on Mini-Hubo."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_sim_worlds import PLATFORMS

from conductor.driver import DriverContext
from conductor.errors import DriverError, SafetyError
from conductor.platform import Joint
from conductor.state import Schema, State
from conductor.world import World
from conductor_drivers.sim.mujoco_driver import MujocoDriver
from conductor_drivers.sim.pybullet_driver import PybulletDriver
from conductor_drivers.sim.sim_driver import TRUTH_VARIABLES, SimOptions

pytestmark = pytest.mark.skipif("mini_hubo" not in PLATFORMS, reason="platform mini_hubo is not present")
DRIVERS = {"mujoco": MujocoDriver, "pybullet": PybulletDriver}


@pytest.fixture(params=list(DRIVERS))
def make_driver(request):
    made = []

    def make(options: dict | None = None, platform=None, **context):
        platform = platform or PLATFORMS["mini_hubo"]
        ctx = DriverContext(**({"period": 1.0 / platform.control_rate, "lockstep": True} | context))
        cls = DRIVERS[request.param]
        driver = cls(platform, cls.Options(**(options or {})), ctx)
        made.append(driver)
        return driver

    yield make
    for driver in made:
        driver.close()


def run(driver, seconds: float) -> State:
    """Configure and activate ``driver``, then hold the home pose for ``seconds`` of control ticks."""
    state = State(Schema.for_platform(driver.platform, driver.extra_variables()))
    driver.configure()
    driver.activate()
    state.assign("joint.*.cmd", driver.platform.home_pose())
    for _ in range(round(seconds / driver.context.period)):
        driver.read(state)
        driver.write(state)
    driver.read(state)
    return state


def test_driver_names_and_options_ranges():
    assert (MujocoDriver.name, PybulletDriver.name) == ("mujoco", "pybullet")
    for cls in DRIVERS.values():
        assert issubclass(cls.Options, SimOptions)
        for f in dataclasses.fields(cls.Options):
            if f.default is dataclasses.MISSING:  # a nested section (sensor models), checked on its own
                continue
            assert f.metadata["min"] < f.default <= f.metadata["max"], f.name


def test_read_fills_every_provided_variable(make_driver):
    driver = make_driver()
    state = run(driver, 0.5)
    indices = state.schema.resolve(driver.provides())
    missing = [state.schema.names[i] for i in indices if not np.isfinite(state.values[i])]
    assert not missing
    assert {v.name: v.unit for v in driver.extra_variables()}["truth.lfoot.fz"] == "N"


def test_truth_variables_describe_a_standing_robot(make_driver):
    driver = make_driver()
    state = run(driver, 1.0)
    platform = driver.platform
    assert state["truth.base.z"] == pytest.approx(platform.home_base_height, abs=0.005)
    assert abs(state["truth.base.roll"]) < 0.02 and abs(state["truth.base.pitch"]) < 0.02
    weight = platform.mass * 9.81
    assert state["truth.lfoot.fz"] + state["truth.rfoot.fz"] == pytest.approx(weight, rel=0.02)
    # The measured F/T agrees with the contact truth foot by foot, less the foot plate below the sensor.
    assert state["ft.lfoot.fz"] == pytest.approx(state["truth.lfoot.fz"], rel=0.06)
    assert state["imu.pelvis.az"] == pytest.approx(9.81, rel=0.01)
    assert {v.name for v in TRUTH_VARIABLES} <= set(state.schema.names)


@pytest.mark.parametrize("physics_rate", [300.0, 1000.0, 2000.0])
def test_physics_rate_is_independent_of_the_control_rate(make_driver, physics_rate):
    driver = make_driver({"physics_rate": physics_rate})
    run(driver, 1.0)
    assert driver.world.timestep == pytest.approx(1.0 / physics_rate)
    # 200 control periods of 5 ms: the clock ends within half a physics step of 1 s.
    assert abs(driver.world.time - 1.0) <= 0.5 / physics_rate + 1e-12
    assert driver.metrics()["real_time_factor"] > 0.0


def test_gains_too_stiff_for_the_physics_rate_are_rejected(make_driver):
    with pytest.raises(DriverError, match="physics_rate"):
        make_driver({"physics_rate": 200.0, "kp_scale": 5.0}).configure()


def test_write_tracks_a_commanded_joint(make_driver):
    driver = make_driver()
    state = run(driver, 0.2)
    target = driver.platform.home_pose()
    target[driver.platform.joint_names.index("LSP")] = 0.5
    state.assign("joint.*.cmd", target)
    for _ in range(100):
        driver.write(state)
    driver.read(state)
    assert state["joint.LSP.pos"] == pytest.approx(0.5, abs=0.02)


def latched_run(driver) -> tuple[float, float]:
    """Stand 0.2 s, e-stop, then command LSP to 0.8 rad for 1.5 s: (held LSP, final LSP) [rad]."""
    state = run(driver, 0.2)
    driver.safe_state()
    driver.safe_state()  # idempotent
    held = state["joint.LSP.pos"]
    state["joint.LSP.cmd"] = 0.8  # valid, but the latched e-stop must ignore it
    for _ in range(300):
        driver.write(state)
    driver.read(state)
    return held, state["joint.LSP.pos"]


def test_safe_state_hold_latches_and_torque_off_collapses(make_driver):
    holding, limp = make_driver(safe_mode="hold"), make_driver(safe_mode="torque_off")
    held, final = latched_run(holding)
    latched_run(limp)
    home = holding.platform.home_base_height
    assert final == pytest.approx(held, abs=0.01)
    assert holding.world.time == pytest.approx(1.7)  # simulated time ran on
    assert holding.world.truth().base_position[2] > 0.98 * home
    assert limp.world.truth().base_position[2] < 0.8 * home


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 3.0])
def test_bad_command_raises_naming_the_joint_and_sends_nothing(make_driver, bad):
    driver = make_driver()
    state = run(driver, 0.05)
    before = driver.world.time
    state["joint.RKN.cmd"] = bad  # 3 rad is beyond the knee's upper limit
    with pytest.raises(SafetyError, match="RKN"):
        driver.write(state)
    assert driver.world.time == before
    assert np.array_equal(driver.world.pd.targets, driver.platform.home_pose())


def test_unknown_urdf_joint_raises_naming_it(make_driver):
    platform = PLATFORMS["mini_hubo"]
    bogus = dataclasses.replace(platform, joints=platform.joints + (Joint("BOGUS", -1.0, 1.0, 1.0, 1.0),))
    with pytest.raises(DriverError, match="BOGUS"):
        make_driver(platform=bogus).configure()


def test_bad_world_and_use_before_configure_raise(make_driver):
    with pytest.raises(DriverError, match="World"):
        make_driver(world={"terrain": "flat"}).configure()
    driver = make_driver(world=World())
    with pytest.raises(DriverError, match="before configure"):
        driver.read(State(Schema.for_platform(driver.platform)))
    driver.safe_state()  # never raises, even unconfigured


def test_camera_image_has_the_declared_size(make_driver):
    driver = make_driver()
    run(driver, 0.05)
    try:
        image = driver.camera_image("head")
    except DriverError as exc:
        pytest.skip(f"headless rendering unavailable: {exc}")
    camera = driver.platform.sensors_of("camera")[0].camera
    assert image.shape == (camera.height, camera.width, 3) and image.dtype == np.uint8 and image.std() > 10.0

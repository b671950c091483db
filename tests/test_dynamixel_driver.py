"""The Dynamixel driver end to end: configs, calibration and faults against the physics-backed emulator.

Each run is the real core runtime (``conductor.runtime.run``) on a config from
``configs/``, with the port pointed at an emulator driving MuJoCo in lockstep.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from dynamixel_fixtures import config_rate

from conductor.config import load_config
from conductor.driver import DriverContext
from conductor.runtime import load_platform, run
from conductor.state import Schema, State
from conductor_drivers.dynamixel.driver import DynamixelDriver, DynamixelOptions

ROOT = Path(__file__).resolve().parents[1]
STAND = ROOT / "scripts" / "stand.py"
CALIBRATION = ROOT / "platforms" / "calibration" / "mini_hubo_example.yaml"


def run_stand(emu, tmp_path, variant="rx28", duration=2.0, safe_mode="hold", latency_ms=500):
    overrides = [f"driver.options.port={emu.port}", f"driver.options.lockstep_latency_ms={latency_ms}",
                 "loop.clock=lockstep", "record.rerun=false", f"safety.safe_mode={safe_mode}",
                 f"script.duration={duration}"]
    config = load_config(ROOT / "configs" / f"mini_hubo_{variant}.yaml", overrides)
    return run(config, STAND, tmp_path / "out", config_name=f"mini_hubo_{variant}.yaml")


@pytest.mark.parametrize("variant", ["rx28", "xm430"])
def test_stand_runs_on_the_dynamixel_configs(physics_chain, tmp_path, variant):
    emu = physics_chain(variant)
    result = run_stand(emu, tmp_path, variant)
    assert result.ok, result.message
    platform = load_platform("mini_hubo")
    truth = emu.backend.physics.truth()
    assert truth.base_position[2] > 0.9 * platform.home_base_height  # still standing
    log = pd.read_parquet(tmp_path / "out" / "log")
    assert len(log) == result.summary["rows_recorded"] == 2.0 * config_rate(variant)
    lknee = log["joint.LKN.pos"].to_numpy()
    assert np.all(np.abs(lknee - platform.home["LKN"]) < 0.05)
    fz = log["ft.lfoot.fz"].to_numpy() + log["ft.rfoot.fz"].to_numpy()
    assert abs(np.median(fz) - platform.mass * 9.81) < 0.1 * platform.mass * 9.81
    assert result.summary["driver_metrics"]["transactions"] > 200


@pytest.mark.parametrize("safe_mode", ["hold", "torque_off"])
def test_servo_going_silent_mid_run_stops_named_and_safe(physics_chain, tmp_path, safe_mode):
    emu = physics_chain()
    emu.faults.silence_after(10, packets=150)  # LKN: configure and activate take a few, then ~1 per tick
    result = run_stand(emu, tmp_path, duration=5.0, safe_mode=safe_mode)
    assert result.summary["outcome"] == "driver_fault"
    assert "servo 10 (joint LKN): no reply to" in result.message
    log = pd.read_parquet(tmp_path / "out" / "log")
    assert 50 < len(log) == result.summary["rows_recorded"] < 500
    assert np.isfinite(log["joint.LKN.pos"].to_numpy()).all()
    others = [emu.device(i).state for i in range(1, 23) if i != 10]
    if safe_mode == "torque_off":
        assert not any(s.torque_enabled for s in others)
    else:
        assert all(s.torque_enabled for s in others)
        assert max(abs(s.goal - s.position) for s in others) < 0.05  # holding where they stand


def test_servo_missing_at_start_fails_configure_naming_it(physics_chain, tmp_path):
    emu = physics_chain()
    emu.faults.remove(3)
    result = run_stand(emu, tmp_path)
    assert result.summary["outcome"] == "driver_fault"
    assert "servo 3 (joint RKN): no reply to PING" in result.message
    assert "conductor emulate dynamixel --physics mujoco --platform mini_hubo --variant rx28" in result.message
    assert result.summary["rows_recorded"] == 0
    assert not any(emu.device(i).state.torque_enabled for i in range(1, 23))  # nothing was powered


@pytest.mark.parametrize("alarm", ["overload", "overheating"])
def test_alarm_mid_run_is_a_named_driver_fault(physics_chain, tmp_path, alarm):
    emu = physics_chain("xm430")
    emu.faults.set_alarms(9, alarm, after=150)  # LHP: bring-up takes a few instructions, then 2 per tick
    result = run_stand(emu, tmp_path, "xm430", duration=20.0)
    assert result.summary["outcome"] == "driver_fault"
    assert "servo 9 (joint LHP): reports ALERT" in result.message
    assert 50 < result.summary["rows_recorded"] < 100
    assert not emu.device(9).state.torque_enabled  # the servo's own shutdown
    assert emu.device(8).state.torque_enabled  # the others hold


def test_lossy_bus_is_absorbed_by_retries(physics_chain, tmp_path):
    emu = physics_chain()
    for servo_id in range(1, 23):
        emu.faults.drop_replies(servo_id, probability=0.004)
        emu.faults.corrupt_replies(servo_id, probability=0.004)
    result = run_stand(emu, tmp_path, latency_ms=20)  # a lost reply costs the allowance and a drain
    assert result.ok, result.message
    metrics = result.summary["driver_metrics"]
    assert metrics["retries"] > 0 and metrics["corrupt_frames"] > 0 and metrics["timeouts"] > 0


def test_calibration_file_removes_the_robots_zero_trims(physics_chain):
    emu = physics_chain(calibration=str(CALIBRATION))  # the emulated robot has the trims of the file
    platform = load_platform("mini_hubo")
    home = np.array(platform.home_pose())

    def measured(calibration: str) -> np.ndarray:
        ctx = DriverContext(period=0.01, lockstep=True)
        driver = DynamixelDriver(platform, DynamixelOptions(port=emu.port, latency_ms=50, calibration=calibration), ctx)
        state = State(Schema.for_platform(platform))
        driver.configure()
        try:
            driver.read(state)
        finally:
            driver.close()
        return state.view("joint.*.pos").copy()

    scale = np.radians(300 / 1024)
    names = platform.joint_names
    trimmed = {names.index(j): t for j, t in {"LHP": 3, "RHP": -2, "LKN": 4, "RAP": -3, "WST": 1}.items()}
    error = measured("") - home
    direction = {names.index(s.joint): s.direction for s in platform_table().servos}
    for k, trim in trimmed.items():
        assert error[k] == pytest.approx(direction[k] * trim * scale, abs=0.6 * scale)
    assert np.abs(measured(str(CALIBRATION)) - home).max() < 0.6 * scale


def platform_table():
    from conductor_platforms.mini_hubo_servos import RX28_TABLE

    return RX28_TABLE

"""Acceptance: the walking script walks DRC-Hubo and Hubo2+ 20 steps on their CAN configs.

The full-size tier's run goes through the real ``hubo_can`` driver, the Hubo CAN
protocol on two python-can buses and the emulated motor boards, which drive the
MuJoCo simulation of the robot. Only the config file differs from the virtual
tier (plus the emulator's channel names); the figures are the virtual tier's.
Bus load is measured from the frames the driver actually sent.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hubo_can_fixtures import running_emulator

from conductor.config import load_config
from conductor.runtime import load_platform, run
from conductor.world import World
from conductor_drivers.hubo_can.emulator.physics_setup import make_backend

ROOT = Path(__file__).resolve().parents[1]
COMMON = ["record.rerun=false", "script.steps=20", "loop.clock=lockstep"]


def check_walk(figures: dict) -> None:
    assert figures["completed"] and not figures["fell"] and figures["steps"] >= 20
    assert figures["zmp_inside_pct"] >= 98.0
    assert figures["com_error_rms_m"] <= 0.02
    assert abs(figures["distance_m"] - figures["planned_distance_m"]) <= 0.1 * figures["planned_distance_m"]


@pytest.mark.slow
@pytest.mark.parametrize("platform", ["drc_hubo", "hubo2"])
def test_twenty_steps_on_can_match_the_virtual_tier(platform, tmp_path):
    virtual = run(load_config(ROOT / "configs" / f"{platform}_mujoco.yaml", COMMON), ROOT / "scripts" / "walk.py",
                  tmp_path / "virtual")
    assert virtual.ok, virtual.message
    check_walk(virtual.summary["script"])
    backend = make_backend(load_platform(platform), "mujoco", World(), 1000.0)
    try:
        with running_emulator(platform, backend=backend) as robot:
            channels = "[" + ", ".join(robot.channels) + "]"
            overrides = COMMON + ["driver.options.interface=virtual", f"driver.options.channels={channels}"]
            can = run(load_config(ROOT / "configs" / f"{platform}_can.yaml", overrides), ROOT / "scripts" / "walk.py",
                      tmp_path / "can")
        simulated_x = backend.truth().base_position[0]  # where the simulated robot behind the boards really is
    finally:
        backend.close()
    assert can.ok, can.message
    for tier, result in (("virtual", virtual), ("can", can)):
        f = result.summary["script"]
        print(platform, tier, f"ZMP inside {f['zmp_inside_pct']:.2f} %, CoM {f['com_error_rms_m'] * 100:.2f} cm RMS, "
              f"{f['distance_m']:.3f} m ({f['planned_distance_m']:.3f})")
    print(platform, "bus load", [f"{bus['load']:.1%}" for bus in can.summary["driver_metrics"]["buses"]])
    check_walk(can.summary["script"])
    for bus in can.summary["driver_metrics"]["buses"]:
        assert bus["load"] <= 0.60, bus  # frames actually sent, exact bit stuffing
    planned = can.summary["script"]["planned_distance_m"]
    assert abs(simulated_x - planned) <= 0.1 * planned

"""Acceptance: the walking script walks Mini-Hubo 20 steps on the Dynamixel config, as on the virtual tier.

Both runs use the same script, parameters, rate and MuJoCo physics; the mini
tier's run goes through the real driver, the wire protocol and the emulated
servo chain (RX-28, protocol 1.0), so quantization to servo units and the bus
sensor nodes are in the loop. The figures must match the virtual tier's.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from conductor.config import load_config
from conductor.runtime import run

ROOT = Path(__file__).resolve().parents[1]
RATE = 100.0  # the Dynamixel config's rate (protocol 1.0 wire time, see configs/mini_hubo_rx28.yaml)
COMMON = ["record.rerun=false", "script.steps=20", f"loop.rate={RATE}", "loop.clock=lockstep"]


@pytest.mark.slow
def test_twenty_steps_on_dynamixel_match_the_virtual_tier(physics_chain, tmp_path):
    virtual = run(load_config(ROOT / "configs" / "mini_hubo_mujoco.yaml", COMMON), ROOT / "scripts" / "walk.py",
                  tmp_path / "virtual")
    assert virtual.ok, virtual.message
    emu = physics_chain("rx28", rate=RATE)
    overrides = COMMON + [f"driver.options.port={emu.port}", "driver.options.latency_ms=50"]
    mini = run(load_config(ROOT / "configs" / "mini_hubo_rx28.yaml", overrides), ROOT / "scripts" / "walk.py",
               tmp_path / "mini")
    assert mini.ok, mini.message
    v, m = virtual.summary["script"], mini.summary["script"]
    for tier, f in (("virtual", v), ("mini", m)):
        print(tier, f"ZMP inside {f['zmp_inside_pct']:.2f} %, CoM {f['com_error_rms_m'] * 100:.2f} cm RMS, "
              f"{f['distance_m']:.3f} m ({f['planned_distance_m']:.3f})")
    assert m["completed"] and not m["fell"] and m["steps"] >= 20
    assert m["zmp_inside_pct"] >= 98.0 and m["com_error_rms_m"] <= 0.02  # the virtual tier's acceptance
    assert m["com_error_rms_m"] <= max(0.005, 1.5 * v["com_error_rms_m"])
    assert m["zmp_inside_pct"] >= v["zmp_inside_pct"] - 1.0
    assert abs(m["distance_m"] - m["planned_distance_m"]) < 0.1 * m["planned_distance_m"]
    assert emu.backend.physics.truth().base_position[0] > 0.8 * m["planned_distance_m"]  # it really walked

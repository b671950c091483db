"""Teleoperated walking over Zenoh: command validation, and lockstep MuJoCo runs driven by a test operator.

The harness (a signing operator session, the run on a thread, a bare robot) is
``tests/teleop_fixtures.py``. Figures are read back from the run's Parquet log.
"""

from __future__ import annotations

import math
import re
import socket

import numpy as np
import pytest
from teleop_fixtures import CONFIG, BareRobot, Run, tilt_deg

from conductor.config import load_config
from conductor.errors import ConfigError
from conductor_algorithms.teleop import command_params, parse_command
from conductor_algorithms.walk_params import WalkingRobot, WalkParams
from conductor_platforms import mini_hubo

#: Forward stride of the commands [m].
STRIDE = 0.04

BAD_COMMANDS = [
    (b'{"steps": 4, "stride": "far"}', r"command\.stride: expected a number, got 'far'"),
    (b'{"steps": 4, "strid": 0.04}', r"command\.strid: unknown key"),
    (b'{"stride": 0.04}', r"command\.steps: required field is missing"),
    (b'{"steps": 0, "stride": 0.04}', r"command\.steps: 0 is outside \[1, 1000\]"),
    (b'{"steps": 2, "planner": "fast"}', r"command\.planner: expected one of"),
    (b'{"steps": 2, "turn_deg": 200}', r"command\.turn_deg: 200\.0 is outside"),
    (b'{"steps": 2, "stride": 0.5}', r"command\.stride: 0\.5 m is beyond the legs' reach"),
    (b"walk please", r"command: not valid JSON"),
    (b"[4, 0.04]", r"command: expected a mapping"),
]


@pytest.mark.parametrize("payload,reason", BAD_COMMANDS, ids=[r.split(":")[0] + f"-{i}" for i, (_, r) in
                                                               enumerate(BAD_COMMANDS)])
def test_a_bad_command_is_rejected_naming_the_field(payload, reason):
    platform = mini_hubo.PLATFORM
    robot = WalkingRobot.from_platform(platform)
    with pytest.raises(ConfigError, match=f"^{reason}"):
        command_params(WalkParams(planner="preview", ssp=0.5, dsp=0.15), parse_command(payload), robot)


def test_a_plan_check_rejects_when_dequeued_and_queue_zero_rejects_mid_walk(operator, key_file):
    def no_turns(plan):
        if plan.params.turn:
            raise ConfigError(f"turn: {plan.params.turn} deg is more than this test allows")

    robot = BareRobot(operator, key_file, link={"queue": 0}, check_plan=no_turns)
    robot.until(lambda s: s["status"] == "idle")
    operator.send({"steps": 2, "turn_deg": 10, "id": "T"})
    rejected = robot.until(lambda s: s["id"] == "T")
    assert rejected["status"] == "rejected: command.turn_deg: 10.0 deg is more than this test allows"
    operator.send({"steps": 2, "stride": 0.03, "id": "W"})
    robot.until(lambda s: s["id"] == "W" and s["status"] == "walking")
    operator.send({"steps": 1, "id": "X"})
    assert robot.until(lambda s: s["id"] == "X")["status"] == "rejected: busy: 0 command(s) already wait (queue 0)"
    end = robot.until(lambda s: s["status"] == "idle" and s["walks"] == 1)
    teleop = robot.teleop
    assert end["stance"] == pytest.approx([0.06, 0.0, 0.0]) and teleop.rejected == 2
    legs = [robot.state[f"joint.{j}.ref"] for j in teleop.walk.plan.joint_names]
    np.testing.assert_array_equal(legs, teleop.walk.plan.joints[-1])  # holds the last stance
    teleop.close()
    with socket.socket() as s:  # close() released the listener
        s.bind(("127.0.0.1", robot.port))


def test_walks_the_commands_in_turn_from_the_planned_feet(tmp_path, operator):
    """A 4-step walk, a 20° turn and 2 steps along the new heading; a fourth command overflows the queue."""
    robot = Run(tmp_path / "run", operator, duration=20.0)
    robot.wait(lambda s: s["status"] == "idle")
    operator.send({"steps": 4, "stride": STRIDE, "id": "A"})
    operator.send({"steps": 2, "turn_deg": 10.0, "id": "B"})
    operator.send({"steps": 2, "stride": STRIDE, "id": "C"})
    operator.send({"steps": 1, "stride": STRIDE, "id": "D"})  # queue: 2 commands behind the walk in progress
    busy = robot.wait(lambda s: s["id"] == "D")
    assert busy["status"].startswith("rejected: busy"), busy
    done = robot.wait(lambda s: s["status"] == "idle" and s["walks"] == 3)
    result, log = robot.finish()
    assert result.ok, result.message
    started = [s["id"] for s in operator.statuses if s["status"] == "walking"]
    assert [i for k, i in enumerate(started) if i not in started[:k]] == ["A", "B", "C"]

    # the first command: 4 strides forward within 20 %
    walks = log["teleop.walks"].to_numpy()
    base = log[["truth.base.x", "truth.base.y"]].to_numpy() - log[["truth.base.x", "truth.base.y"]].to_numpy()[0]
    after_a = base[np.argmax(walks == 2)]
    assert after_a[0] == pytest.approx(4 * STRIDE, rel=0.2) and abs(after_a[1]) < 0.2 * 4 * STRIDE

    # the turn and the last steps started where the previous walk left the feet
    heading = math.radians(20.0)
    planned = np.array([4 * STRIDE + 2 * STRIDE * math.cos(heading), 2 * STRIDE * math.sin(heading)])
    np.testing.assert_allclose(done["stance"][:2], planned, atol=1e-6)
    assert done["stance"][2] == pytest.approx(20.0, abs=1e-6)
    assert np.hypot(*(base[-1] - planned)) < 0.2 * np.hypot(*planned)
    assert math.degrees(log["truth.base.yaw"].iloc[-1]) == pytest.approx(20.0, rel=0.2)

    # did not fall
    home = mini_hubo.PLATFORM.home_base_height
    assert tilt_deg(log).max() < 10.0 and log["truth.base.z"].min() > 0.7 * home
    figures = result.summary["algorithms"]["teleop_walking"]
    assert figures["walks"] == 3 and figures["rejected"] == 1


def test_malformed_commands_are_rejected_and_the_robot_stays_still(tmp_path, operator):
    robot = Run(tmp_path / "run", operator, duration=4.0)
    robot.wait(lambda s: s["status"] == "idle")
    for payload, _ in BAD_COMMANDS:
        operator.send(payload)
    replies = [robot.wait(lambda s: s["status"].startswith("rejected")) for _ in BAD_COMMANDS]
    result, log = robot.finish()
    assert result.ok, result.message
    for reply, (_, reason) in zip(replies, BAD_COMMANDS):
        assert re.match(f"rejected: {reason}", reply["status"]) and reply["walks"] == 0, reply
    assert log["teleop.rejected"].iloc[-1] == len(BAD_COMMANDS)
    assert (log["teleop.walks"] == 0).all() and (log["plan.support"] == 0).all()
    for foot in ("lfoot", "rfoot"):
        assert np.ptp(log[[f"plan.{foot}.x", f"plan.{foot}.y", f"plan.{foot}.z"]].to_numpy(), axis=0).max() == 0.0
    stance = log[log["time"] >= load_config(CONFIG).safety.ramp_time]  # after the ramp into the walking stance
    base = stance[["truth.base.x", "truth.base.y"]].to_numpy()
    assert np.abs(base - base[0]).max() < 0.002
    assert tilt_deg(log).max() < 3.0

"""The operator link's safety: stop, heartbeat watchdog, e-stop and the shared key, on measured outcomes.

Mini-Hubo in MuJoCo, lockstep, ``scripts/teleop_walk.py`` on a thread (``tests/teleop_fixtures.py``).
"Standing" is measured on simulator truth: the whole-body CoM slower than
:data:`STILL` from then on, both feet on the ground. The bound stated in
``docs/teleop-and-streaming.md``: both feet down within two step periods of the
stop, the CoM at rest within :data:`SETTLE` more.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from teleop_fixtures import KEY, BareRobot, Operator, Run, free_port, loopback, tilt_deg, write_key

from conductor.errors import ConfigError
from conductor_algorithms.teleop_auth import sign
from conductor_platforms import mini_hubo

#: The teleop script's Mini-Hubo step period, SSP + DSP [s].
PERIOD = 0.526 + 0.217
#: Standing time of a commanded walk before its first step [s] (``scripts/walk.py``'s SETTLE).
STAND_BEFORE = 1.6
#: CoM speed below which the robot stands still [m/s].
STILL = 0.01
#: Time the CoM takes to come to rest once both feet are down [s] (measured: 0.3-0.45 s).
SETTLE = 0.8
#: Forward stride of the commands [m].
STRIDE = 0.04


def standing_after(log, t0: float) -> float:
    """Seconds from ``t0`` until the truth CoM is slower than :data:`STILL` for good, both feet loaded."""
    t = log["time"].to_numpy()
    speed = np.hypot(*np.gradient(log[["truth.com.x", "truth.com.y"]].to_numpy(), t, axis=0).T)
    loaded = (log["truth.lfoot.fz"].to_numpy() > 1.0) & (log["truth.rfoot.fz"].to_numpy() > 1.0)
    moving = np.flatnonzero((speed >= STILL) | ~loaded)
    assert moving[-1] + 1 < len(t), "the robot never stood still"
    return float(t[moving[-1] + 1] - t0)


def assert_upright(log) -> None:
    """Tilt under 5 deg and the pelvis at its height, all along (simulator truth)."""
    assert tilt_deg(log).max() < 5.0
    assert log["truth.base.z"].min() > 0.9 * mini_hubo.PLATFORM.home_base_height


def walk_into(robot: Run, operator: Operator, steps: int, periods: float) -> None:
    """Command ``steps`` strides and return ``periods`` step periods after the first step began."""
    robot.wait(lambda s: s["status"] == "idle")
    operator.send({"steps": steps, "stride": STRIDE, "id": "W"})
    walking = robot.wait(lambda s: s["status"] == "walking")
    robot.wait(lambda s: s["time"] >= walking["time"] + STAND_BEFORE + periods * PERIOD)


@pytest.mark.slow
def test_a_stop_command_brings_the_walk_to_a_stand_at_the_next_safe_phase(tmp_path, operator):
    robot = Run(tmp_path / "run", operator, 14.0)
    walk_into(robot, operator, 8, 1.3)  # in step 1
    operator.send({"stop": True, "id": "S"})
    stopping = robot.wait(lambda s: s["status"] == "stopping")
    assert stopping["reason"] == "stop command S" and stopping["id"] == "S"
    idle = robot.wait(lambda s: s["status"] == "idle" and s["time"] > stopping["time"])
    operator.send({"steps": 2, "stride": STRIDE, "id": "again"})  # a stop is no latch: the next command walks
    robot.wait(lambda s: s["status"] == "idle" and s["walks"] == 2)
    result, log = robot.finish()
    assert result.ok, result.message

    (stop,) = result.summary["algorithms"]["teleop_walking"]["stops"]
    assert stop["steps_kept"] in (2, 3) and stop["steps_commanded"] == 8  # the step in progress, no more
    assert stop["feet_down_s"] <= 2 * PERIOD
    t_stop = log["time"].to_numpy()[np.argmax(log["teleop.stopping"].to_numpy() > 0)]
    assert t_stop == pytest.approx(stop["time"])
    before_again = log[log["teleop.walks"] == 1]
    assert standing_after(before_again, t_stop) <= 2 * PERIOD + SETTLE
    assert_upright(log)
    # it stood where the stop plan put it: kept steps, not eight strides
    planned_x = idle["stance"][0]
    assert planned_x == pytest.approx(stop["steps_kept"] * STRIDE)
    walked = before_again["truth.base.x"].iloc[-1] - log["truth.base.x"].iloc[0]
    assert walked == pytest.approx(planned_x, rel=0.2)


OPERATOR = textwrap.dedent("""
    import sys, time
    from conductor.console.client import OperatorClient
    port, key_file = int(sys.argv[1]), sys.argv[2]
    op = OperatorClient("mini_hubo", key_file=key_file, listen=[f"tcp/127.0.0.1:{port}"], heartbeat=0.1)
    print("ready", flush=True)
    op.wait_for(lambda s: s["status"] == "idle", timeout=120)
    op.send({"steps": 10, "stride": 0.04, "id": "W"})
    print("sent", flush=True)
    time.sleep(600)
""")


@pytest.mark.slow
def test_the_watchdog_stops_the_walk_when_the_operator_is_killed(tmp_path, observer):
    """The operator is a process that walks the robot and beats; SIGKILL silences it mid-walk."""
    watchdog, port = 0.5, free_port()
    key_file = write_key(tmp_path / "teleop.key")
    pilot = subprocess.Popen([sys.executable, "-c", OPERATOR, str(port), str(key_file)], stdout=subprocess.PIPE,
                             text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        assert pilot.stdout.readline().strip() == "ready"  # imports done: the robot's run may start
        robot = Run(tmp_path / "run", observer, 12.0, f"script.teleop.watchdog={watchdog}",
                    f"script.teleop.connect=[{loopback(observer.port)}, {loopback(port)}]")
        assert pilot.stdout.readline().strip() == "sent"
        walking = robot.wait(lambda s: s["status"] == "walking")
        robot.wait(lambda s: s["time"] >= walking["time"] + STAND_BEFORE + 1.5 * PERIOD)
        pilot.send_signal(signal.SIGKILL)
        killed = time.monotonic()
        stopping = robot.wait(lambda s: s["status"] == "stopping")
        noticed = time.monotonic() - killed
        robot.wait(lambda s: s["status"] == "idle" and s["time"] > stopping["time"])
        result, log = robot.finish()
    finally:
        pilot.kill()
        pilot.wait()
    assert result.ok, result.message
    assert stopping["reason"].startswith("watchdog: operator silent for ") and stopping["id"] is None
    assert watchdog - 0.1 - 0.05 <= noticed <= watchdog + 1.5  # the last beat came up to 0.1 s before the kill
    (stop,) = result.summary["algorithms"]["teleop_walking"]["stops"]
    assert stop["steps_kept"] < 10 and stop["feet_down_s"] <= 2 * PERIOD
    at = np.argmax(log["teleop.stopping"].to_numpy() > 0)
    assert log["teleop.operator_age"].iloc[at] > watchdog
    assert standing_after(log, stop["time"]) <= 2 * PERIOD + SETTLE
    assert_upright(log)
    # then it holds its stance: the pelvis still to 2 mm over the last second
    last = log[log["time"] >= log["time"].iloc[-1] - 1.0][["truth.base.x", "truth.base.y"]].to_numpy()
    assert np.ptp(last, axis=0).max() < 0.002


@pytest.mark.slow
def test_an_estop_over_the_link_latches_the_driver_and_ends_the_run(tmp_path, operator):
    robot = Run(tmp_path / "run", operator, 20.0)
    walk_into(robot, operator, 6, 1.0)
    operator.estop("E")
    assert robot.wait(lambda s: s["status"] == "e-stop")["id"] == "E"
    result, log = robot.finish()
    assert result.outcome == "e-stop" and result.exit_status == 1
    assert result.message.startswith("e-stop (operator link, command E) at t=")
    assert result.message.endswith("the driver is latched in its safe state (hold)")
    assert log["loop.stop"].iloc[-1] == 3 and (log["loop.stop"].iloc[:-1] == 0).all()
    assert result.summary["driver_metrics"]["safe_state_error"] is None
    assert log["time"].iloc[-1] < 20.0 - 1.0  # it ended there, not at its duration


def test_commands_need_the_shared_key(operator, key_file):
    robot = BareRobot(operator, key_file)
    robot.until(lambda s: s["status"] == "idle")
    cases = [
        (json.dumps({"steps": 2, "stride": 0.03, "id": "unsigned"}).encode(), "auth: the command is not signed"),
        (json.dumps(sign(b"another-key-0123456789", {"steps": 2, "id": "foreign"})).encode(), "auth: wrong mac"),
        (json.dumps(sign(KEY, {"steps": 2, "id": "old"}, now=time.time() - 100.0)).encode(),
         "auth: stale command (t is +100"),
    ]
    altered = sign(KEY, {"steps": 2, "stride": 0.01, "id": "altered"})
    altered["stride"] = 0.03
    cases.append((json.dumps(altered).encode(), "auth: wrong mac"))
    for payload, reason in cases:
        operator.send_raw(payload)
        ident = json.loads(payload)["id"]
        reply = robot.until(lambda s, ident=ident: s["id"] == ident)
        assert reply["status"].startswith(f"rejected: {reason}"), reply
    replayed = json.dumps(sign(KEY, {"heartbeat": True, "id": "beat"})).encode()
    operator.send_raw(replayed)
    operator.send_raw(replayed)
    assert robot.until(lambda s: s["id"] == "beat")["status"] == "rejected: auth: replayed command " \
                                                                "(its nonce was already used)"
    operator.estop("E")  # signed, but this bare robot was given no stop request
    assert robot.until(lambda s: s["id"] == "E")["status"].startswith("rejected: estop: this run gave")
    assert robot.teleop.walks == 0 and robot.teleop.rejected == len(cases) + 2
    robot.teleop.close()


def test_a_key_file_others_can_read_is_refused(operator, tmp_path):
    key_file = write_key(tmp_path / "teleop.key")
    key_file.chmod(0o644)
    with pytest.raises(ConfigError, match=r"teleop\.key: the teleop key is readable by others \(mode 0644\)"):
        BareRobot(operator, key_file)
    short = write_key(tmp_path / "short.key", b"abc")
    with pytest.raises(ConfigError, match=r"short\.key: the teleop key has 3 characters, fewer than 16"):
        BareRobot(operator, short)

"""Split processes: ``conductor serve-driver`` and the ``remote`` driver, on measured outcomes.

Mini-Hubo in MuJoCo. The driver server is a subprocess on a free loopback port;
the controller is ``scripts/walk.py`` unchanged, with ``driver.name: remote``.
In lockstep the split walk must give the single-process figures (ZMP inside
share, CoM error) to the last digit: the server's simulator steps once per
command, so nothing but the process boundary differs. A controller killed mid
walk must leave the robot held upright by the server, the outcome recorded.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from teleop_fixtures import free_port, loopback, tilt_deg

from conductor.config import load_config
from conductor.errors import ConfigError
from conductor.remote.server import DriverServer, ServeOptions
from conductor.remote.wire import HEADER, MAGIC, Kind, decode_reply, decode_request, encode_reply, encode_request
from conductor.runtime import run
from conductor_platforms import mini_hubo

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "mini_hubo_mujoco.yaml"
WALK = ROOT / "scripts" / "walk.py"
CONDUCTOR = str(Path(sys.executable).with_name("conductor"))
#: A short walk: the figures compared, not the distance.
SHORT = ["record.rerun=false", "script.steps=4"]
#: The servers' command timeout where no loss is tested: a loaded machine stalls a lockstep tick 0.25 s [s].
PATIENT = 10.0
#: Wall-clock bound of one process [s].
WAIT = 300.0


def remote(port: int) -> list[str]:
    """Overrides that make a run's driver the server on ``port``."""
    return ["driver.name=remote",
            f"driver.options={{endpoint: {loopback(port)}, serves: mujoco, serves_options: {{physics_rate: 1000}}}}"]


def serve(out: Path, port: int, *extra: str) -> subprocess.Popen:
    """``conductor serve-driver`` on ``port``, returned once it listens."""
    proc = subprocess.Popen([CONDUCTOR, "serve-driver", str(CONFIG), "--listen", loopback(port), "--out", str(out),
                             "--set", "record.rerun=false", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    line = proc.stdout.readline()
    assert line.startswith("serving mini_hubo on mujoco"), line + proc.stderr.read()
    return proc


def summary(out: Path) -> dict:
    """A run directory's ``summary.json``."""
    return json.loads((out / "summary.json").read_text())


def test_the_link_refuses_malformed_messages_naming_what_is_wrong():
    write = encode_request(Kind.WRITE, 7, 3, values=np.array([0.5, 0.1, -0.2]))
    message = decode_request(write)
    assert (message.kind, message.session, message.seq) == (Kind.WRITE, 7, 3)
    assert message.values.tolist() == [0.5, 0.1, -0.2]
    reply = decode_reply(encode_reply(Kind.READ, 7, 4, {"x": 1}, np.array([2.0])))
    assert (reply.data, reply.values.tolist(), reply.seq) == ({"x": 1}, [2.0], 4)
    bad = {
        b"CDR": "shorter than the",
        HEADER.pack(b"XXXX", Kind.READ, 1, 1): "magic",
        HEADER.pack(MAGIC, 99, 1, 1): "unknown message kind 99",
        HEADER.pack(MAGIC, Kind.HELLO, 1, 1) + b"{not json": "HELLO request is not valid JSON",
        HEADER.pack(MAGIC, Kind.HELLO, 1, 1) + b"[1]": "must be a JSON object",
        HEADER.pack(MAGIC, Kind.WRITE, 1, 1) + b"\0" * 9: "not a whole number of float64",
    }
    for payload, words in bad.items():
        with pytest.raises(ValueError, match=words):
            decode_request(payload)


def test_a_server_refuses_to_serve_a_remote_driver_and_non_loopback_endpoints():
    config = load_config(CONFIG, ["record.rerun=false", *remote(7450)])
    with pytest.raises(ConfigError, match="serves a real driver"):
        DriverServer(config, ServeOptions(), "remote.yaml")
    with pytest.raises(ConfigError, match="10.0.0.5"):
        DriverServer(load_config(CONFIG, ["record.rerun=false"]), ServeOptions(listen=["tcp/10.0.0.5:7450"]))


@pytest.mark.slow
def test_a_lockstep_split_walk_gives_the_single_process_figures(tmp_path):
    single = run(load_config(CONFIG, SHORT), WALK, tmp_path / "single").summary["script"]
    port = free_port()
    server = serve(tmp_path / "driver", port, "--command-timeout", str(PATIENT))
    try:
        result = run(load_config(CONFIG, [*SHORT, *remote(port)]), WALK, tmp_path / "controller")
        assert server.wait(WAIT) == 0, server.stderr.read()
    finally:
        server.kill()
    split = result.summary["script"]
    assert result.summary["outcome"] == "completed" and not split["fell"]
    assert split["zmp_inside_pct"] > 95.0 and split["com_error_rms_m"] < 0.01  # docs/walking.md's bounds
    for figure in ("zmp_inside_pct", "zmp_margin_p5_m", "com_error_rms_m", "com_error_max_m", "distance_m",
                   "max_tilt_deg"):
        assert split[figure] == pytest.approx(single[figure], rel=1e-9, abs=1e-12), figure
    far = summary(tmp_path / "driver")
    assert far["outcome"] == "completed" and far["ticks"] == result.summary["ticks"]
    trips = result.summary["driver_metrics"]["round_trip_ms"]
    assert 0 < trips["p50"] <= trips["p99"]


@pytest.mark.slow
def test_a_controller_killed_mid_walk_leaves_the_robot_held_upright_then_limp_as_configured(tmp_path):
    port, hold, timeout = free_port(), 1.0, 1.0
    server = serve(tmp_path / "driver", port, "--command-timeout", str(timeout), "--torque-off-after", str(hold))
    controller = subprocess.Popen(
        [CONDUCTOR, "run", str(CONFIG), str(WALK), "--out", str(tmp_path / "controller"),
         *(a for s in ["record.rerun=false", "script.steps=10", *remote(port)] for a in ("--set", s))],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        seen, deadline = b"", time.monotonic() + WAIT
        while time.monotonic() < deadline:  # the progress line: "\r  t=   3.05/11.90 s ..."
            chunk = os.read(controller.stderr.fileno(), 256)
            assert chunk, "the controller ended before it walked"
            seen = (seen + chunk)[-512:]
            times = [float(t) for t in re.findall(r"t=\s*([0-9.]+)/", seen.decode(errors="replace"))]
            if times and times[-1] >= 3.5:  # 1.6 s of standing after the 0.5 s ramp, then walking
                break
        controller.send_signal(signal.SIGKILL)
        controller.wait(WAIT)
        time.sleep(timeout + hold + 1.0)  # the server notices, holds, then makes the robot limp
        server.send_signal(signal.SIGTERM)
        assert server.wait(WAIT) == 1, server.stderr.read()
    finally:
        controller.kill()
        server.kill()
    far = summary(tmp_path / "driver")
    assert far["outcome"] == "controller_lost"
    assert far["latch"]["by"] == "watchdog" and "no command from the controller" in far["latch"]["reason"]
    assert far["latch"]["mode"] == "torque_off" and far["held_ticks"] > 0
    log = pd.read_parquet(tmp_path / "driver" / "log")
    commanded, held = log[log["serve.latched"] == 0], log[log["serve.latched"] == 1]
    assert commanded["time"].max() >= 3.0, "killed before the walk began"
    # latched once the controller was silent for the timeout (plus what a loaded machine delays the server by)
    assert timeout <= held["serve.command_age"].iloc[0] < timeout + 2.0
    # the hold ticked on the server's own clock: 200 per second nominal, a tenth of that on a loaded machine
    assert len(held) >= 0.1 * hold / 0.005 and held["time"].iloc[-1] > commanded["time"].max()
    assert (log["serve.latched"] == 2).any()  # then torque off, as configured
    assert np.all(np.diff(log["serve.latched"].to_numpy()) >= 0)  # never re-armed
    assert tilt_deg(pd.concat([commanded, held])).max() < 5.0
    assert held["truth.base.z"].min() > 0.9 * mini_hubo.PLATFORM.home_base_height


LAGGING = """
import time
from conductor.algorithm import Algorithm

class Lag(Algorithm):
    name = "lag"
    def step(self, state):
        if abs(state["time"] - 1.0) < 1e-9:  # one tick 1 s in takes 3 s of wall time
            time.sleep(3.0)

def build(ctx):
    ctx.add("noop")
    ctx.add(Lag(ctx.platform))
    ctx.duration = 2.0
"""


def test_a_controller_that_lags_past_the_command_timeout_finds_the_robot_held(tmp_path):
    port, script = free_port(), tmp_path / "lagging.py"
    script.write_text(LAGGING)
    server = serve(tmp_path / "driver", port, "--command-timeout", "1.0")
    try:
        result = run(load_config(CONFIG, ["record.rerun=false", "safety.ramp_time=0.2", *remote(port)]), script,
                     tmp_path / "controller")
        assert server.wait(WAIT) == 1, server.stderr.read()
    finally:
        server.kill()
    assert result.outcome == "driver_fault" and "latched (watchdog): no command from the controller" in result.message
    far = summary(tmp_path / "driver")
    assert far["outcome"] == "controller_lost" and far["latch"]["mode"] == "hold"
    assert far["latch"]["after_tick"] <= 199  # at the latest after t = 0.995 s: the tick at 1.0 s lagged
    log = pd.read_parquet(tmp_path / "driver" / "log")
    assert (log["serve.latched"] == 1).any() and tilt_deg(log).max() < 2.0

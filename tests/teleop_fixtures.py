"""The teleop tests' harness: a signing operator session, a teleop run on a thread, a bare robot.

The operator is a Zenoh session of the test on a free loopback port; the run
(``scripts/teleop_walk.py`` on ``configs/mini_hubo_mujoco.yaml``, lockstep) connects
to it from a thread, with the key file of :data:`KEY`. Every Zenoh session here comes
from ``open_session`` (multicast scouting disabled, loopback only).
"""

from __future__ import annotations

import gc
import json
import queue
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from conductor.config import load_config
from conductor.console.client import OperatorClient
from conductor.runtime import run
from conductor.state import Schema, State
from conductor_algorithms.teleop import TeleopWalking
from conductor_algorithms.walk_params import WalkParams
from conductor_platforms import mini_hubo

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "mini_hubo_mujoco.yaml"
SCRIPT = ROOT / "scripts" / "teleop_walk.py"
#: Wall-clock bound of one wait or run [s].
WAIT = 120.0
#: The shared key of the test operator and robot.
KEY = b"conductor-test-key-0123456789"


def write_key(path: Path, key: bytes = KEY) -> Path:
    """``key`` in a key file at ``path``, mode 0600."""
    path.write_bytes(key + b"\n")
    path.chmod(0o600)
    return path


@pytest.fixture
def key_file(tmp_path) -> Path:
    """A key file holding :data:`KEY`, mode 0600."""
    return write_key(tmp_path / "teleop.key")


@pytest.fixture
def operator():
    """An operator session on a free port that beats every 0.2 s (the robot's watchdog sees it)."""
    op = Operator()
    yield op
    op.close()


@pytest.fixture
def observer():
    """An operator session that only listens: it sends no heartbeat."""
    op = Operator(heartbeat=None)
    yield op
    op.close()


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def loopback(port: int) -> str:
    """``tcp/127.0.0.1:PORT``."""
    return f"tcp/127.0.0.1:{port}"


class Operator(OperatorClient):
    """The test's side of the link: a listening operator session that signs what it sends and beats."""

    def __init__(self, heartbeat: float | None = 0.2):
        self.port = free_port()
        super().__init__("mini_hubo", key=KEY, listen=[loopback(self.port)], heartbeat=heartbeat)
        self.statuses = self.seen

    def send(self, command: dict | bytes) -> None:
        """Sign and publish a command (bytes that decode to a JSON object are signed too; others go as they are)."""
        if isinstance(command, bytes):
            try:
                command = json.loads(command)
            except ValueError:
                pass
        if isinstance(command, dict):
            super().send(command)
        else:
            self.send_raw(command if isinstance(command, bytes) else json.dumps(command).encode())


class Run:
    """``scripts/teleop_walk.py`` in lockstep on a thread, its teleop session connected to the operator."""

    def __init__(self, out: Path, operator: Operator, duration: float, *overrides: str):
        self.out, self.operator, self.port = out, operator, free_port()
        key_file = write_key(out.parent / "teleop.key")  # out is tmp_path / "run"
        config = load_config(CONFIG, ["record.rerun=false", f"script.duration={duration}",
                                      f"script.teleop.listen=[{loopback(self.port)}]",
                                      f"script.teleop.connect=[{loopback(operator.port)}]",
                                      f"script.teleop.key_file={key_file}", *overrides])
        self._outcome: dict[str, Any] = {}
        self._thread = threading.Thread(target=self._run, args=(config,), daemon=True)
        self._thread.start()

    def _run(self, config) -> None:
        try:
            self._outcome["result"] = run(config, SCRIPT, self.out)
        except BaseException as exc:  # reported by wait() and finish()
            self._outcome["error"] = exc

    def wait(self, predicate: Callable[[dict], bool]) -> dict[str, Any]:
        """The next status satisfying ``predicate``; fails at once if the run has ended without one."""
        deadline = time.monotonic() + WAIT
        while time.monotonic() < deadline:
            try:
                status = self.operator.inbox.get(timeout=0.1)
            except queue.Empty:
                if not self._thread.is_alive() and self.operator.inbox.empty():
                    pytest.fail(f"the run ended ({self._outcome}) before the status; "
                                f"last: {self.operator.statuses[-3:]}")
                continue
            self.operator.statuses.append(status)
            if predicate(status):
                return status
        pytest.fail(f"no matching status within {WAIT} s; last: {self.operator.statuses[-3:]}")

    def finish(self):
        """Wait for the run; return its result and log, after checking its teleop session was closed."""
        self._thread.join(WAIT)
        assert not self._thread.is_alive(), f"the run did not end within {WAIT} s"
        assert "result" in self._outcome, self._outcome
        gc.collect()
        with socket.socket() as s:  # the robot's listener is gone: its session was closed
            # SO_REUSEADDR: connections the robot closed may linger in TIME_WAIT; a listener still refuses the bind
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind(("127.0.0.1", self.port))
        return self._outcome["result"], pd.read_parquet(self.out / "log")


def tilt_deg(log: pd.DataFrame) -> np.ndarray:
    """Pelvis tilt from the vertical, from the simulator's roll and pitch [deg]."""
    return np.degrees(np.arccos(np.cos(log["truth.base.roll"]) * np.cos(log["truth.base.pitch"])))


class BareRobot:
    """A :class:`TeleopWalking` stepped tick by tick on a bare state (no driver, no simulator)."""

    def __init__(self, operator: Operator, key_file: Path, **options: Any):
        self.operator, self.port = operator, free_port()
        link = {"listen": [loopback(self.port)], "connect": [loopback(operator.port)], "key_file": str(key_file),
                **options.pop("link", {})}
        self.teleop = TeleopWalking(mini_hubo.PLATFORM, WalkParams(planner="preview", ssp=0.5, dsp=0.15), link,
                                    **options)
        schema = Schema.for_platform(mini_hubo.PLATFORM, self.teleop.outputs())
        self.teleop.bind(schema)
        self.state = State(schema)
        self.state["time"], self.tick = 0.0, 0
        self.teleop.start(self.state)

    def until(self, predicate: Callable[[dict], bool]) -> dict[str, Any]:
        """Step (about 1 ms of wall time per tick) until a status satisfies ``predicate``."""
        deadline = time.monotonic() + WAIT
        while time.monotonic() < deadline:
            self.state["time"] = self.tick * self.teleop.robot.dt
            self.teleop.step(self.state)
            self.tick += 1
            try:
                status = self.operator.inbox.get(timeout=0.001)
            except queue.Empty:
                continue
            self.operator.statuses.append(status)
            if predicate(status):
                return status
        pytest.fail(f"no matching status within {WAIT} s; last: {self.operator.statuses[-3:]}")

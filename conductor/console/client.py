"""The operator's end of the teleop link: signed commands, a heartbeat, and the robot's statuses.

Used by the web console (:mod:`conductor.console.server`), by tests and by
operator scripts::

    from conductor.console.client import OperatorClient

    with OperatorClient("mini_hubo", connect=["tcp/127.0.0.1:7448"]) as op:  # the default key file
        op.wait_for(lambda s: s["status"] == "idle")
        op.send({"steps": 4, "stride": 0.04, "id": "fwd"})
        op.wait_for(lambda s: s["status"] == "idle" and s["walks"] == 1, timeout=30)

While it is open it sends ``{"heartbeat": true}`` every ``heartbeat`` seconds (while
``alive()`` says so), so the robot's watchdog sees the operator; closing it (or the
process dying) silences the heartbeat and the robot stops walking.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import zenoh

from conductor.streaming import check_key
from conductor.zenoh_config import open_session
from conductor_algorithms.teleop_auth import load_key, sign
from conductor_algorithms.teleop_link import TeleopLink

#: Statuses kept until :meth:`OperatorClient.wait_for` takes them; older ones are dropped.
INBOX = 4096


class OperatorClient:
    """Sends signed messages to a robot's teleop link and collects its statuses.

    Args:
        platform: the robot's platform name (fills ``{platform}`` in the keys).
        key: the shared key, or None to read ``key_file``.
        key_file: the key file (None: the default, ``TeleopLink.key_file``).
        listen: endpoints this session listens on.
        connect: endpoints to connect to (the robot's ``script.teleop.listen``).
        heartbeat: period of the heartbeat [s]; None sends none.
        alive: the heartbeat is sent only while this returns True (the console: a page is open).
        link: the robot's keys (default :class:`TeleopLink`'s).
    """

    def __init__(self, platform: str, *, key: bytes | None = None, key_file: str | Path | None = None,
                 listen: Sequence[str] = (), connect: Sequence[str] = (), heartbeat: float | None = 0.25,
                 alive: Callable[[], bool] | None = None, link: TeleopLink | None = None):
        link = link or TeleopLink()
        self.key = key if key is not None else load_key(key_file)
        self.command_key = check_key(link.command_key.replace("{platform}", platform), "operator.command_key")
        self.status_key = check_key(link.status_key.replace("{platform}", platform), "operator.status_key")
        self.inbox: queue.Queue[dict[str, Any]] = queue.Queue(INBOX)
        self.latest: dict[str, Any] | None = None
        """The robot's last status."""
        self.seen: list[dict[str, Any]] = []
        """Every status :meth:`wait_for` has looked at, in order."""
        self.session = open_session(listen, connect, "operator")
        self._subscriber = self.session.declare_subscriber(self.status_key, zenoh.handlers.Callback(self._on_status))
        self._publisher = self.session.declare_publisher(self.command_key)
        self._closed = threading.Event()
        self._beat: threading.Thread | None = None
        if heartbeat is not None:
            self._beat = threading.Thread(target=self._heartbeat, args=(heartbeat, alive or (lambda: True)),
                                          name="operator-heartbeat", daemon=True)
            self._beat.start()

    def _on_status(self, sample: zenoh.Sample) -> None:
        try:
            status = json.loads(sample.payload.to_bytes())
        except ValueError:
            return
        self.latest = status
        try:
            self.inbox.put_nowait(status)
        except queue.Full:
            self.inbox.get_nowait()
            self.inbox.put_nowait(status)

    def _heartbeat(self, period: float, alive: Callable[[], bool]) -> None:
        while not self._closed.wait(period):
            if alive():
                self.send({"heartbeat": True})

    def send(self, message: Mapping[str, Any]) -> dict[str, Any]:
        """Sign ``message`` and publish it; returns what was sent."""
        signed = sign(self.key, message)
        self.send_raw(json.dumps(signed).encode())
        return signed

    def send_raw(self, payload: bytes) -> None:
        """Publish ``payload`` as it is (tests: unsigned or altered messages)."""
        if not self._closed.is_set():
            self._publisher.put(payload)

    def stop(self, ident: str | None = None) -> dict[str, Any]:
        """Ask the robot to stop walking at the next safe phase."""
        return self.send({"stop": True, **({"id": ident} if ident else {})})

    def estop(self, ident: str | None = None) -> dict[str, Any]:
        """E-stop the robot's run (its driver latches in its safe state)."""
        return self.send({"estop": True, **({"id": ident} if ident else {})})

    def wait_for(self, predicate: Callable[[dict[str, Any]], bool], timeout: float = 60.0) -> dict[str, Any]:
        """The next status satisfying ``predicate``.

        Raises:
            TimeoutError: none within ``timeout`` seconds (naming the last statuses seen).
        """
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                status = self.inbox.get(timeout=min(left, 0.1))
            except queue.Empty:
                continue
            self.seen.append(status)
            if predicate(status):
                return status
        raise TimeoutError(f"no matching status within {timeout:g} s; last: {self.seen[-3:]}")

    def close(self) -> None:
        """Stop the heartbeat and close the session (safe to call twice)."""
        self._closed.set()
        if self._beat is not None:
            self._beat.join(2.0)
        if not self.session.is_closed():
            self.session.close()

    def __enter__(self) -> OperatorClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

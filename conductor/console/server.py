"""The operator console's web server: one static page and a small JSON API, on 127.0.0.1 only.

=====================  ====  ==================================================================
path                   auth  what
=====================  ====  ==================================================================
``GET /``              no    the page (``page.html``): live state, gait commands, stop, e-stop
``GET /api/state``     no    the latest streamed state and teleop status as JSON (polled by the page)
``POST /api/command``  key   one message for the robot (a gait command, stop, estop), JSON
=====================  ====  ==================================================================

Watching needs no key: the server listens on the loopback address only, and the
state carries no secret. Commanding does: a POST must carry the shared key in the
``X-Conductor-Key`` header (compared in constant time), else it is answered 403 and
nothing is sent. A custom header cannot be sent cross-origin without a CORS
preflight, which this server never grants, so another web page in the same browser
cannot command the robot; requests whose ``Host`` is not this server's loopback
address are refused too (DNS rebinding). The console signs what it forwards
(:class:`~conductor.console.client.OperatorClient`).

The robot's watchdog sees the *page*: the console's heartbeat goes out only while
the page has polled within :data:`PAGE_TIMEOUT`, so closing the tab (or the browser
dying) stops the robot's walk as the operator going silent does.
"""

from __future__ import annotations

import hmac
import json
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Sequence
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

from conductor.assembly import load_platform
from conductor.console.client import OperatorClient
from conductor.streaming import StateMessage, StateSubscriber

log = logging.getLogger(__name__)

#: The console's only address.
HOST = "127.0.0.1"
#: The page counts as open this long after its last poll [s]; the heartbeat stops after it.
PAGE_TIMEOUT = 1.0
#: Largest command body accepted [bytes].
MAX_BODY = 4096
#: Streamed messages the loop-health figures are taken over.
HEALTH_WINDOW = 100
PAGE = Path(__file__).with_name("page.html")


class Console:
    """The console: state subscriber, operator client and HTTP server for one robot.

    Args:
        platform: the robot's registered platform name (its soles are drawn).
        key: the shared key of the robot's teleop link.
        robot: endpoints of the robot's teleop session (``script.teleop.listen``).
        stream: endpoints of the robot's state streamer (``stream.listen``).
        port: TCP port on 127.0.0.1 (0: any free port, see :attr:`url`).
        stream_key: the streamer's key prefix (default ``conductor/<platform>/state``).
    """

    def __init__(self, platform: str, key: bytes, robot: Sequence[str], stream: Sequence[str], port: int = 8765,
                 stream_key: str | None = None):
        self.platform, self.key = platform, key
        foot = load_platform(platform).foot("left")
        self.sole = (foot.length, foot.width)
        self._polled = -math.inf
        self._state: StateMessage | None = None
        self._received = -math.inf
        self._health: deque[tuple[float, float, float]] = deque(maxlen=HEALTH_WINDOW)
        self._closed = threading.Event()
        self.client = OperatorClient(platform, key=key, connect=robot, alive=self.page_open)
        self.stream = StateSubscriber(stream_key or f"conductor/{platform}/state", connect=stream)
        self.httpd = ThreadingHTTPServer((HOST, port), _handler(self))
        self.httpd.daemon_threads = True
        self._threads = [threading.Thread(target=self._receive, name="console-state", daemon=True),
                         threading.Thread(target=self.httpd.serve_forever, name="console-http", daemon=True)]

    @property
    def url(self) -> str:
        """``http://127.0.0.1:PORT/``."""
        return f"http://{HOST}:{self.httpd.server_address[1]}/"

    def start(self) -> Console:
        """Serve in background threads; returns self."""
        for thread in self._threads:
            thread.start()
        return self

    def page_open(self) -> bool:
        """True while the page polls (the heartbeat goes out only then)."""
        return time.monotonic() - self._polled < PAGE_TIMEOUT

    def _receive(self) -> None:
        while not self._closed.is_set():
            try:
                message = self.stream.receive(timeout=0.2)
            except (TimeoutError, ValueError) as exc:  # no streamer yet, or a foreign message
                log.debug("console: %s", exc)
                continue
            if message is not None:
                self._state, self._received = message, time.monotonic()
                values = dict(zip(message.names, message.values))
                self._health.append((values.get("loop.period", math.nan), values.get("loop.lateness", math.nan),
                                     values.get("loop.overrun", math.nan)))

    def snapshot(self) -> dict[str, Any]:
        """What ``GET /api/state`` answers: the latest state (``null`` where not streamed) and status."""
        self._polled = time.monotonic()
        message = self._state
        values = dict(zip(message.names, (float(v) for v in message.values))) if message is not None else {}

        def pick(*names: str) -> list[float | None] | None:
            got = [values.get(n) for n in names]
            return None if all(v is None for v in got) else [_finite(v) for v in got]

        imu = next((n[: -len(".qx")] for n in values if n.startswith("imu.") and n.endswith(".qx")), None)
        tilt = None
        if imu is not None and math.isfinite(values[f"{imu}.qx"]) and math.isfinite(values[f"{imu}.qy"]):
            qx, qy = values[f"{imu}.qx"], values[f"{imu}.qy"]
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy)))))
        period, late, over = zip(*self._health) if self._health else ((), (), ())
        return {
            "platform": self.platform,
            "sole": list(self.sole),
            "streaming": message is not None and time.monotonic() - self._received < 2.0,
            "state_age": _finite(time.monotonic() - self._received) if message is not None else None,
            "tick": message.tick if message is not None else None,
            "time": _finite(values.get("time")),
            "zmp": pick("zmp.x", "zmp.y"), "com": pick("com.x", "com.y", "com.z"),
            "lfoot": pick("est.lfoot.x", "est.lfoot.y", "est.lfoot.z"),
            "rfoot": pick("est.rfoot.x", "est.rfoot.y", "est.rfoot.z"),
            "plan_lfoot": pick("plan.lfoot.x", "plan.lfoot.y", "plan.lfoot.yaw"),
            "plan_rfoot": pick("plan.rfoot.x", "plan.rfoot.y", "plan.rfoot.yaw"),
            "tilt_deg": _finite(tilt),
            "loop": {"period_ms": _mean_ms(period), "lateness_ms": _mean_ms(late),
                     "overrun_share": _finite(sum(o for o in over if o == o) / len(over)) if over else None},
            "status": self.client.latest,
            "names": list(values),
        }

    def command(self, body: bytes, key: str | None) -> tuple[HTTPStatus, dict[str, Any]]:
        """Check the key and forward one message; (HTTP status, JSON answer)."""
        if key is None or not hmac.compare_digest(key.encode(), self.key):
            return HTTPStatus.FORBIDDEN, {"error": "the X-Conductor-Key header does not hold this robot's key"}
        try:
            message = json.loads(body)
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            return HTTPStatus.BAD_REQUEST, {"error": f"not valid JSON ({exc})"}
        if not isinstance(message, dict):
            return HTTPStatus.BAD_REQUEST, {"error": f"expected a JSON object, got {type(message).__name__}"}
        sent = self.client.send(message)
        log.info("console: sent %s", {k: v for k, v in sent.items() if k not in ("mac", "nonce")})
        return HTTPStatus.OK, {"sent": {k: v for k, v in sent.items() if k != "mac"}}

    def close(self) -> None:
        """Stop serving and close both sessions (safe to call twice)."""
        if self._closed.is_set():
            return
        self._closed.set()
        self.httpd.shutdown()
        self.httpd.server_close()
        self.client.close()
        self.stream.close()

    def __enter__(self) -> Console:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()


def _finite(value: float | None) -> float | None:
    return value if value is not None and math.isfinite(value) else None


def _mean_ms(values: Sequence[float]) -> float | None:
    finite = [v for v in values if math.isfinite(v)]
    return 1e3 * sum(finite) / len(finite) if finite else None


def _handler(console: Console) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        server_version = "conductor-console"

        def log_message(self, format: str, *args: Any) -> None:
            log.debug("console http: " + format, *args)

        def _local(self) -> bool:
            allowed = {f"{HOST}:{console.httpd.server_address[1]}", f"localhost:{console.httpd.server_address[1]}"}
            if self.headers.get("Host") in allowed:
                return True
            self._send(HTTPStatus.FORBIDDEN, {"error": f"Host {self.headers.get('Host')!r} is not this console"})
            return False

        def _send(self, status: HTTPStatus, body: dict[str, Any] | bytes, kind: str = "application/json") -> None:
            data = body if isinstance(body, bytes) else json.dumps(body).encode()
            self.send_response(status)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(data)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(data)

        def do_GET(self) -> None:
            if not self._local():
                return
            if self.path in ("/", "/index.html"):
                self._send(HTTPStatus.OK, PAGE.read_bytes(), "text/html; charset=utf-8")
            elif self.path == "/api/state":
                self._send(HTTPStatus.OK, console.snapshot())
            else:
                self._send(HTTPStatus.NOT_FOUND, {"error": f"no {self.path}"})

        def do_POST(self) -> None:
            if not self._local():
                return
            if self.path != "/api/command":
                self._send(HTTPStatus.NOT_FOUND, {"error": f"no {self.path}"})
                return
            length = int(self.headers.get("Content-Length") or 0)
            if length > MAX_BODY:
                self._send(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, {"error": f"a command is at most {MAX_BODY} bytes"})
                return
            self._send(*console.command(self.rfile.read(length), self.headers.get("X-Conductor-Key")))

    return Handler

"""The one Zenoh configuration Conductor uses: a loopback peer, no multicast.

Zenoh's default configuration scouts by UDP multicast and listens on every
interface; neither is allowed here (``docs/teleop-and-streaming.md``). Every
Zenoh session in the project is opened by :func:`open_session` from
:func:`zenoh_config`, which builds a *peer* with multicast scouting disabled
and only explicit ``tcp/127.0.0.1:PORT`` endpoints: the ones it listens on and
the ones it connects to. Anything else is rejected with a
:class:`~conductor.errors.ConfigError` naming the field before a socket opens.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from typing import Any

import zenoh

from conductor.errors import ConfigError

#: The only endpoint form allowed: TCP on the IPv4 loopback address.
LOOPBACK = re.compile(r"tcp/127\.0\.0\.1:(\d{1,5})")


def check_endpoint(endpoint: Any, path: str, listen: bool) -> str:
    """``endpoint`` if it is ``tcp/127.0.0.1:PORT``; port 0 (any free port) only to listen.

    Raises:
        ConfigError: ``"<path>: ..."`` naming the endpoint and what is allowed.
    """
    match = LOOPBACK.fullmatch(endpoint) if isinstance(endpoint, str) else None
    if match is None:
        raise ConfigError(f"{path}: {endpoint!r} is not a loopback endpoint (expected tcp/127.0.0.1:PORT)")
    port, lowest = int(match.group(1)), 0 if listen else 1
    if not lowest <= port <= 65535:
        raise ConfigError(f"{path}: port {port} is outside [{lowest}, 65535]")
    return endpoint


def zenoh_config_data(listen: Sequence[str], connect: Sequence[str], path: str = "zenoh") -> dict[str, Any]:
    """The configuration as plain data (what :func:`zenoh_config` hands to Zenoh).

    Args:
        listen: endpoints this session accepts connections on.
        connect: endpoints of other sessions to connect to.
        path: config field of the endpoints, for error messages (``stream``, ``script.teleop``).

    Raises:
        ConfigError: an endpoint is not ``tcp/127.0.0.1:PORT``, or there is none at all.
    """
    listen = [check_endpoint(e, f"{path}.listen[{i}]", True) for i, e in enumerate(listen)]
    connect = [check_endpoint(e, f"{path}.connect[{i}]", False) for i, e in enumerate(connect)]
    if not listen and not connect:
        raise ConfigError(f"{path}: give at least one listen or connect endpoint (tcp/127.0.0.1:PORT)")
    return {
        "mode": "peer",
        "listen": {"endpoints": listen},
        "connect": {"endpoints": connect},
        "scouting": {"multicast": {"enabled": False}},
    }


def zenoh_config(listen: Sequence[str], connect: Sequence[str], path: str = "zenoh") -> zenoh.Config:
    """A ``zenoh.Config``: peer mode, multicast scouting off, only the given loopback endpoints."""
    return zenoh.Config.from_json5(json.dumps(zenoh_config_data(listen, connect, path)))


def open_session(listen: Sequence[str], connect: Sequence[str], path: str = "zenoh") -> zenoh.Session:
    """Open a ``zenoh.Session`` with :func:`zenoh_config`; the caller closes it.

    Raises:
        ConfigError: a bad endpoint (see :func:`zenoh_config_data`), or Zenoh could
            not listen (e.g. the port is taken); the message names ``path``.
    """
    config = zenoh_config(listen, connect, path)
    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        raise ConfigError(f"{path}: cannot open a Zenoh session on listen {list(listen)}, "
                          f"connect {list(connect)}: {exc}") from None

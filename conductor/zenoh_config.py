"""The one Zenoh configuration Conductor uses: a loopback peer, no multicast.

Zenoh's default configuration scouts by UDP multicast and listens on every
interface; neither is allowed here (``docs/teleop-and-streaming.md``). Every
Zenoh session in the project is opened by :func:`open_session` from
:func:`zenoh_config`, which builds a *peer* with multicast scouting disabled
and only explicit ``tcp/127.0.0.1:PORT`` endpoints: the ones it listens on and
the ones it connects to. Anything else is rejected with a
:class:`~conductor.errors.ConfigError` naming the field before a socket opens.

Two machines (a controller and its driver server, an operator station and the
robot) need a network address. A lab allows one explicitly, per machine, with
the environment variable :data:`ALLOW_ENV` (``CONDUCTOR_ZENOH_ALLOW=192.168.10.2,192.168.10.3``):
a comma-separated list of literal IPv4 unicast addresses that endpoints may then
name as well as 127.0.0.1 (``docs/split-processes.md``). It is an environment
variable, not a config field, so a config file copied from a lab cannot open a
laptop to its network. Wildcard (any-interface) addresses, multicast, broadcast, host names,
UDP and scouting stay refused whatever it says.
"""

from __future__ import annotations

import ipaddress
import json
import os
import re
from collections.abc import Sequence
from typing import Any

import zenoh

from conductor.errors import ConfigError

#: The endpoint form: TCP on an IPv4 address, which must be 127.0.0.1 or one of :data:`ALLOW_ENV`.
TCP_IPV4 = re.compile(r"tcp/(\d{1,3}(?:\.\d{1,3}){3}):(\d{1,5})")
#: Environment variable listing the network addresses a lab allows besides 127.0.0.1.
ALLOW_ENV = "CONDUCTOR_ZENOH_ALLOW"


def allowed_addresses() -> frozenset[str]:
    """The IPv4 unicast addresses :data:`ALLOW_ENV` allows (empty when unset).

    Raises:
        ConfigError: an entry is not a literal IPv4 unicast address (naming it).
    """
    out = set()
    for item in filter(None, (part.strip() for part in os.environ.get(ALLOW_ENV, "").split(","))):
        try:
            address = ipaddress.IPv4Address(item)
        except ValueError:
            raise ConfigError(f"{ALLOW_ENV}: {item!r} is not a literal IPv4 address") from None
        if address.is_unspecified or address.is_multicast or address == ipaddress.IPv4Address("255.255.255.255"):
            raise ConfigError(f"{ALLOW_ENV}: {item!r} is a wildcard, multicast or broadcast address, never allowed")
        out.add(str(address))
    return frozenset(out)


def check_endpoint(endpoint: Any, path: str, listen: bool) -> str:
    """``endpoint`` if it is ``tcp/127.0.0.1:PORT`` or TCP on an allowed address; port 0 (any) only to listen.

    Raises:
        ConfigError: ``"<path>: ..."`` naming the endpoint and what is allowed.
    """
    match = TCP_IPV4.fullmatch(endpoint) if isinstance(endpoint, str) else None
    if match is None or (match.group(1) != "127.0.0.1" and match.group(1) not in allowed_addresses()):
        raise ConfigError(f"{path}: {endpoint!r} is not a loopback endpoint (expected tcp/127.0.0.1:PORT; a lab "
                          f"allows a network address with {ALLOW_ENV}, see docs/split-processes.md)")
    port, lowest = int(match.group(2)), 0 if listen else 1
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
        ConfigError: an endpoint is not ``tcp/127.0.0.1:PORT`` (nor on an address of
            :data:`ALLOW_ENV`), or there is none at all.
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
    """A ``zenoh.Config``: peer mode, multicast scouting off, only the given (checked) endpoints."""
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

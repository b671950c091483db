"""python-can buses for the Hubo driver and emulator (the emulator's loopback hub is in ``emulator.server``).

Three routes (see ``environment-notes.md``):

- ``virtual``: python-can's in-process bus; frames are shared by channel name.
  Open one bus object per emulated bus: each send is copied to every other
  bus object on the channel.
- ``socketcan``: Linux SocketCAN (``can0``/``can1`` or ``vcan0``/``vcan1``);
  needs a kernel with AF_CAN (:func:`socketcan_available` says why not).
- ``remote``: python-can-remote over a websocket on 127.0.0.1. The emulator
  process runs a ``RemoteHub`` (:mod:`conductor_drivers.hubo_can.emulator.server`)
  that serves each of its virtual buses on a loopback port; the driver opens
  ``ws://127.0.0.1:PORT/`` per bus.
"""

from __future__ import annotations

import socket
from collections.abc import Sequence
from typing import Literal
from urllib.parse import urlparse

import can

Interface = Literal["virtual", "socketcan", "remote"]
INTERFACES = ("virtual", "socketcan", "remote")
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")


def open_bus(interface: str, channel: str) -> can.BusABC:
    """Open one bus of the ``virtual``, ``socketcan`` or ``remote`` route.

    Raises:
        ValueError: unknown interface, or a remote address that is not loopback.
        can.CanError: the interface could not be opened (the message says why).
    """
    if interface == "virtual":
        return can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    if interface == "socketcan":
        return can.Bus(interface="socketcan", channel=channel, fd=False)
    if interface == "remote":
        url = channel if "://" in channel else f"ws://{channel}"
        host = urlparse(url).hostname
        if host not in LOOPBACK_HOSTS:
            raise ValueError(f"remote CAN address {channel!r}: only loopback hosts {LOOPBACK_HOSTS} are allowed")
        bus = can.Bus(interface="remote", channel=url)
        bus.socket.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # no Nagle delay on small frames
        return bus
    raise ValueError(f"unknown CAN interface {interface!r} (known: {', '.join(INTERFACES)})")


def open_buses(interface: str, channels: Sequence[str]) -> list[can.BusABC]:
    """Open one bus per channel; closes the ones already open if a later one fails."""
    buses: list[can.BusABC] = []
    try:
        for channel in channels:
            buses.append(open_bus(interface, channel))
    except BaseException:
        for bus in buses:
            bus.shutdown()
        raise
    return buses


def socketcan_available(channel: str = "vcan0") -> tuple[bool, str]:
    """Whether a raw CAN socket can be bound to ``channel``, and if not, why."""
    family = getattr(socket, "AF_CAN", None)
    if family is None:
        return False, "this Python has no socket.AF_CAN"
    try:
        sock = socket.socket(family, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError as exc:
        return False, f"the kernel has no AF_CAN (SocketCAN): {exc}"
    with sock:
        try:
            sock.bind((channel,))
        except OSError as exc:
            return False, f"no CAN interface {channel!r} (e.g. `ip link add dev {channel} type vcan`): {exc}"
    return True, f"SocketCAN interface {channel} is up"


class TransportLost(Exception):
    """A bus's transport failed: its receive thread died or a send was refused (a dead socket, adapter gone).

    Raised by a frame link (the driver's python-can link, or the emulator's
    in-memory pair simulating it) for the driver's bus I/O to name the bus.

    Args:
        bus: 0 or 1.
        detail: what failed, e.g. ``"receive: ConnectionResetError: [Errno 104] ..."``.
    """

    def __init__(self, bus: int, detail: str):
        super().__init__(f"bus {bus}: {detail}")
        self.bus = bus
        self.detail = detail


def shut_down(bus: can.BusABC) -> str | None:
    """Shut ``bus`` down; never raises. Returns what went wrong, or None.

    A remote bus whose hub died fails its close handshake (``OSError``); it is
    then marked shut down anyway (``can.BusABC.shutdown``) so python-can does not
    retry the handshake when the object is collected.
    """
    try:
        bus.shutdown()
        return None
    except Exception as exc:  # python-can interfaces raise their own errors, OSError on a dead socket
        can.BusABC.shutdown(bus)
        return f"{type(exc).__name__}: {exc}"

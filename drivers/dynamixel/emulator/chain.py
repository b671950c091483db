"""Instruction semantics of a chain of emulated devices on one bus.

:meth:`ServoChain.handle` takes one decoded instruction and returns the status
frames the devices send back, in wire order, with fault injection applied.
It is pure bus logic — no pty, no clock beyond the ``now`` it is given — so
the pty server (:mod:`.server`) and the in-memory link (:mod:`.link`) share it. Devices answer per the status
return level (PING always, reads from level 1, everything at level 2) and
never to broadcast writes; a device whose baud register does not match the
line, or that fault injection removed, neither acts nor answers. The chain
counts its cycles (goal-position group writes, one per control tick) and
injects the faults scheduled for them (:meth:`ServoChain.inject`).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

from ..models import servo_model
from ..packets import BROADCAST_ID, Instruction, Packet
from ..protocol import codec_for
from ..sensor_node import NODE_TABLES
from ..status_error import P2_ALERT, P1Error, P2Error
from ..timing import BITS_PER_BYTE
from .adapter import UsbSerialAdapter
from .backend import ServoJoints
from .device import EmulatedDevice, EmulatedServo, Outcome
from .faults import Fault, FaultInjector, ReplyFate, check_fault
from .sensors import EmulatedSensorNode

#: Servo model used when none is given, per protocol.
DEFAULT_MODEL = {1: "RX-28", 2: "XM430-W350"}


@dataclass
class EmulatorConfig:
    """What to emulate.

    Attributes:
        protocol: 1 or 2.
        ids: servo ids on the chain.
        model: servo model name (default RX-28 for protocol 1, XM430-W350 for 2).
        baud: line rate [bit/s]; every device is set to it.
        return_delay_us: initial Return Delay Time of every device [µs].
        sensor_nodes: sensor node id → kind (``"ft"`` or ``"imu"``).
        model_wire_time: False to answer as fast as possible (lockstep runs).
        spin_us: the last part of every modeled wait that is busy-waited rather
            than slept (a sleep wakes tens of µs late) [µs].
        adapter: the USB-serial adapter the pty server models between host and bus, or None.
    """

    protocol: int = 1
    ids: tuple[int, ...] = tuple(range(1, 23))
    model: str | None = None
    baud: float = 1_000_000
    return_delay_us: float = 0.0
    sensor_nodes: dict[int, str] = field(default_factory=dict)
    model_wire_time: bool = True
    spin_us: float = 50.0
    adapter: UsbSerialAdapter | None = None

    def devices(self) -> list[EmulatedDevice]:
        """Fresh emulated devices for this configuration."""
        table = servo_model(self.model or DEFAULT_MODEL[self.protocol])
        delay = self.return_delay_us * 1e-6
        out: list[EmulatedDevice] = [EmulatedServo(table, i, self.protocol, self.baud, delay) for i in self.ids]
        for node_id, kind in self.sensor_nodes.items():
            if kind not in NODE_TABLES:
                raise ValueError(f"sensor node {node_id}: kind {kind!r} is not one of {sorted(NODE_TABLES)}")
            out.append(EmulatedSensorNode(NODE_TABLES[kind], kind, node_id, self.protocol, self.baud, delay))
        ids = [d.id for d in out]
        if len(set(ids)) != len(ids):
            raise ValueError(f"emulator: duplicate device ids in {sorted(ids)}")
        return out


@dataclass(frozen=True)
class Reply:
    """One status frame and the device sending it (for its return delay)."""

    device: EmulatedDevice
    frame: bytes


class _Malformed(Exception):
    """Parameters of an instruction do not parse."""


class ServoChain:
    """Devices sharing one bus.

    Args:
        devices: the emulated servos and sensor nodes.
        protocol: 1 or 2.
        baud: line rate [bit/s]; devices set to another rate stay deaf.
        backend: physics behind the servos and sensor nodes.
        faults: fault plans consulted per packet.

    Attributes:
        cycles: goal-position group writes handled (the driver's control ticks).
    """

    def __init__(
        self, devices: Sequence[EmulatedDevice], protocol: int, baud: float, backend: ServoJoints,
        faults: FaultInjector,
    ):
        self.devices = list(devices)
        self.protocol = protocol
        self.codec = codec_for(protocol)
        self.baud = baud
        self.backend = backend
        self.faults = faults
        #: Wire time of one byte [s].
        self.byte_time = BITS_PER_BYTE / baud
        self.cycles = 0
        self._reindex()

    @classmethod
    def from_config(cls, config: EmulatorConfig, backend: ServoJoints | None = None,
                    faults: FaultInjector | None = None, now: float = 0.0) -> ServoChain:
        """The chain ``config`` describes, powered on at ``now`` [s].

        The default backend is first-order servos held in the air
        (:meth:`~.backend.ServoJoints.held_in_the_air`); the default faults none.
        """
        devices = config.devices()
        if backend is None:
            servos = [d for d in devices if isinstance(d, EmulatedServo)]
            backend = ServoJoints.held_in_the_air([d.id for d in servos], [d.state.position for d in servos])
        chain = cls(devices, config.protocol, config.baud, backend, faults or FaultInjector())
        chain.power_on(now)
        return chain

    def instruction_time(self, packet: Packet) -> float:
        """Wire time of instruction ``packet`` [s]."""
        return (self.codec.instruction_overhead + len(packet.params)) * self.byte_time

    def reply_schedule(self, replies: Iterable[Reply], start: float) -> Iterator[tuple[float, bytes]]:
        """Each reply's frame and when its last byte is on the wire, the instruction having ended at ``start``.

        Replies go back to back, each after its device's return delay. ``replies``
        is consumed lazily, so a group read's replies are made as they are sent.
        """
        t = start
        for reply in replies:
            t += reply.device.return_delay + len(reply.frame) * self.byte_time
            yield t, reply.frame

    def power_on(self, now: float) -> None:
        """Servos wake with their goal at the measured position, as real ones do."""
        self.backend.measure(self.servos, list(self.servos), now)
        for device in self.devices:
            if isinstance(device, EmulatedServo):
                device.hold_position()

    def inject(self, fault: Fault) -> None:
        """Inject a parsed ``fault`` now; ``ValueError`` names what does not fit this chain (:func:`.check_fault`)."""
        check_fault(fault, self.by_id, self.protocol)
        self.faults.apply(fault, sorted(self.by_id))

    def _reindex(self) -> None:
        self.by_id = {d.id: d for d in self.devices}
        self.servos = {d.id: d.state for d in self.devices if isinstance(d, EmulatedServo)}

    def _reachable(self, device_id: int) -> EmulatedDevice | None:
        device = self.by_id.get(device_id)
        if device is None or not device.hears(self.baud) or not self.faults.present(device_id):
            return None
        device.set_alarms(self.faults.alarms(device_id))
        device.encoder_offset = self.faults.encoder_offset(device_id)
        return device

    def _status(
        self, device: EmulatedDevice, outcome: Outcome, data: bytes = b"", as_id: int | None = None
    ) -> Reply | None:
        """The device's status frame; ``as_id`` answers under the id addressed (an id write replies as the old id)."""
        reply_id = device.id if as_id is None else as_id
        fate = self.faults.fate(reply_id)
        if fate is ReplyFate.DROP:
            return None
        frame = self.codec.encode_status(reply_id, self._flagged(reply_id, device.error_byte(outcome)), data)
        if fate is ReplyFate.CORRUPT:
            frame = frame[:-1] + bytes((frame[-1] ^ 0x5A,))
        return Reply(device, frame)

    def _flagged(self, device_id: int, error: int) -> int:
        """``error`` with the injected error flags of ``device_id`` (protocol 2.0: its error number replaced)."""
        flags = self.faults.error_flags(device_id)
        if not flags:
            return error
        if self.protocol == 1:
            return error | sum(int(P1Error[name.upper()]) for name in flags)
        return (error & P2_ALERT) | int(P2Error[flags[0].upper()])

    # -- parameter parsing ----------------------------------------------------------------

    def _addr(self, params: bytes, at: int = 0) -> tuple[int, int, int]:
        """(address, length, next offset) of an address/length pair at ``params[at:]``."""
        if self.protocol == 1:
            if len(params) < at + 2:
                raise _Malformed
            return params[at], params[at + 1], at + 2
        if len(params) < at + 4:
            raise _Malformed
        return int.from_bytes(params[at : at + 2], "little"), int.from_bytes(params[at + 2 : at + 4], "little"), at + 4

    def _write_head(self, params: bytes) -> tuple[int, bytes]:
        width = 1 if self.protocol == 1 else 2
        if len(params) <= width:
            raise _Malformed
        return int.from_bytes(params[:width], "little"), params[width:]

    # -- dispatch -------------------------------------------------------------------------

    def handle(self, packet: Packet, now: float) -> Iterable[Reply]:
        """Execute ``packet`` and return the replies, in the order they go on the wire.

        Group reads return a generator: each reply is made when the emulator is ready to send it.
        """
        inst = packet.instruction
        for fault in self.faults.due(self.cycles):
            self.inject(fault)
        try:
            if inst in (Instruction.SYNC_WRITE, Instruction.BULK_WRITE):
                return self._group_write(packet, now)
            if inst in (Instruction.SYNC_READ, Instruction.BULK_READ):
                return self._group_read(packet, now)
            if packet.id == BROADCAST_ID:
                return self._broadcast(packet, now)
            device = self._reachable(packet.id)
            if device is None:
                return []
            return self._unicast(device, packet, now)
        except _Malformed:
            device = None if packet.id == BROADCAST_ID else self._reachable(packet.id)
            if device is None:
                return []
            reply = self._status(device, Outcome.LENGTH if self.protocol == 2 else Outcome.INSTRUCTION)
            return [reply] if reply else []

    def _unicast(self, device: EmulatedDevice, packet: Packet, now: float) -> list[Reply]:
        inst, params = packet.instruction, packet.params
        level = device.status_return_level
        data = b""
        if inst == Instruction.PING:
            reply = self._status(device, Outcome.OK, device.ping_data() if self.protocol == 2 else b"")
            return [reply] if reply else []
        if inst == Instruction.READ:
            address, size, end = self._addr(params)
            if end != len(params):
                raise _Malformed
            self._measure([device], now)
            outcome, data = device.read(address, size)
            needed = 1
        elif inst in (Instruction.WRITE, Instruction.REG_WRITE):
            address, payload = self._write_head(params)
            stage = device.write if inst == Instruction.WRITE else device.reg_write
            outcome = stage(address, payload)
            self._sync(now, tick=False)
            needed = 2
        elif inst == Instruction.ACTION:
            outcome = device.action()
            self._sync(now, tick=False)
            needed = 2
        elif inst == Instruction.RESET:
            option = params[0] if params else 0xFF
            device.reset(keep_id=self.protocol == 2 and option in (1, 2), keep_baud=self.protocol == 2 and option == 2)
            self._sync(now, tick=False)
            outcome, needed = Outcome.OK, 2
        elif inst == Instruction.REBOOT and self.protocol == 2:
            device.reboot()
            self._sync(now, tick=False)
            outcome, needed = Outcome.OK, 2
        else:
            outcome, needed = Outcome.INSTRUCTION, 0
        if level < needed:
            return []
        reply = self._status(device, outcome, data, as_id=packet.id)
        return [reply] if reply else []

    def _broadcast(self, packet: Packet, now: float) -> list[Reply]:
        inst, params = packet.instruction, packet.params
        replies: list[Reply] = []
        targets = [d for d in (self._reachable(i) for i in sorted(self.by_id)) if d is not None]
        if inst == Instruction.PING and self.protocol == 2:
            for device in targets:
                reply = self._status(device, Outcome.OK, device.ping_data())
                if reply:
                    replies.append(reply)
        elif inst in (Instruction.WRITE, Instruction.REG_WRITE):
            address, payload = self._write_head(params)
            for device in targets:
                device.write(address, payload) if inst == Instruction.WRITE else device.reg_write(address, payload)
            self._sync(now, tick=False)
        elif inst == Instruction.ACTION:
            for device in targets:
                device.action()
            self._sync(now, tick=False)
        return replies

    def _group_write(self, packet: Packet, now: float) -> list[Reply]:
        params = packet.params
        writes: list[tuple[int, int, bytes]] = []
        if packet.instruction == Instruction.SYNC_WRITE:
            address, size, at = self._addr(params)
            stride = 1 + size
            if size == 0 or (len(params) - at) % stride:
                raise _Malformed
            for k in range(at, len(params), stride):
                writes.append((params[k], address, params[k + 1 : k + stride]))
        else:
            at = 0
            while at < len(params):
                device_id = params[at]
                address, size, at = self._addr(params, at + 1)
                if len(params) < at + size:
                    raise _Malformed
                writes.append((device_id, address, params[at : at + size]))
                at += size
        tick = False
        for device_id, address, data in writes:
            device = self._reachable(device_id)
            if device is None:
                continue
            if device.write(address, data) is Outcome.OK and isinstance(device, EmulatedServo):
                goal = device.table["goal_position"]
                tick |= address < goal.end and goal.address < address + len(data)
        self.cycles += tick
        self._sync(now, tick)
        return []

    def _group_read(self, packet: Packet, now: float) -> Iterable[Reply]:
        params = packet.params
        requests: list[tuple[int, int, int]] = []
        if packet.instruction == Instruction.SYNC_READ:
            if self.protocol == 1:
                return []
            address, size, at = self._addr(params)
            requests = [(i, address, size) for i in params[at:]]
        elif self.protocol == 1:
            if not params or (len(params) - 1) % 3:
                raise _Malformed
            requests = [(params[k + 1], params[k + 2], params[k]) for k in range(1, len(params), 3)]
        else:
            if len(params) % 5:
                raise _Malformed
            for k in range(0, len(params), 5):
                address, size, _ = self._addr(params, k + 1)
                requests.append((params[k], address, size))
        devices = [(self._reachable(i), a, s) for i, a, s in requests]
        devices = [(d, a, s) for d, a, s in devices if d is not None]
        if packet.instruction == Instruction.BULK_READ:
            devices = [(d, a, s) for d, a, s in devices if d.table.bulk_read]
        self._measure([d for d, _, _ in devices], now)
        return self._read_each(devices)

    def _read_each(self, devices: Sequence[tuple[EmulatedDevice, int, int]]) -> Iterator[Reply]:
        """Replies of a group read, made one at a time so the emulator sends each on time."""
        for device, address, size in devices:
            if device.status_return_level < 1:
                continue
            outcome, data = device.read(address, size)
            reply = self._status(device, outcome, data)
            if reply:
                yield reply

    # -- backend --------------------------------------------------------------------------

    def _measure(self, devices: Sequence[EmulatedDevice], now: float) -> None:
        self._sync(now, tick=False)
        servo_ids = [d.id for d in devices if isinstance(d, EmulatedServo)]
        if servo_ids:
            self.backend.measure(self.servos, servo_ids, now)
        for device in devices:
            if isinstance(device, EmulatedSensorNode):
                device.values = self.backend.sensor(device.id, device.kind, now)

    def _sync(self, now: float, tick: bool) -> None:
        """Reindex after id changes; tell the backend about new goals, speeds or torque enables."""
        changed = False
        for device in self.devices:
            if isinstance(device, EmulatedServo) and device.motion_changed:
                device.motion_changed = False
                changed = True
        if any(d.id_changed for d in self.devices):
            for device in self.devices:
                device.id_changed = False
            self._reindex()
        if changed or tick:
            self.backend.command(self.servos, now, tick)

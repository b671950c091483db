"""Property-based fuzzing: garbled or truncated byte streams never crash or hang the parsers or the bus."""

from __future__ import annotations

import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conductor_drivers.dynamixel import protocol1 as p1
from conductor_drivers.dynamixel import protocol2 as p2
from conductor_drivers.dynamixel.bus import DynamixelBus
from conductor_drivers.dynamixel.errors import DynamixelError
from conductor_drivers.dynamixel.timing import BusTiming
from conductor_drivers.emulation.clock import FakeClock

MODULES = {1: p1, 2: p2}
FUZZ = settings(max_examples=300, deadline=None)
# Garbage without 0xFF cannot contain a header, so it can never swallow a real frame.
NO_HEADER = st.binary(max_size=300).map(lambda b: b.replace(b"\xff", b"\x00"))


def chunked(data: bytes, cuts: list[int]) -> list[bytes]:
    points = sorted({c % (len(data) + 1) for c in cuts} | {0, len(data)})
    return [data[a:b] for a, b in zip(points, points[1:])]


@FUZZ
@given(protocol=st.sampled_from([1, 2]), data=st.binary(max_size=4000), cuts=st.lists(st.integers(0, 4000)))
def test_arbitrary_bytes_never_raise_and_stay_bounded(protocol, data, cuts):
    parser = MODULES[protocol].Parser(status=protocol == 1)
    start = time.perf_counter()
    for chunk in chunked(data, cuts):
        for packet in parser.feed(chunk):
            assert 0 <= packet.id <= 0xFE
    assert time.perf_counter() - start < 2.0
    # What stays buffered is at most one frame that may still complete.
    limit = 4 + 255 if protocol == 1 else 7 + p2.MAX_LENGTH
    assert parser.pending <= limit


@FUZZ
@given(
    protocol=st.sampled_from([1, 2]),
    before=NO_HEADER,
    after=NO_HEADER,
    device_id=st.integers(0, 0xFC),
    error=st.integers(0, 0x7F),
    data=st.binary(max_size=40),
    cuts=st.lists(st.integers(0, 400)),
)
def test_status_frames_survive_garbage_and_any_chunking(protocol, before, after, device_id, error, data, cuts):
    module = MODULES[protocol]
    frame = module.encode_status(device_id, error, data)
    parser = module.Parser(status=True)
    stream = before + frame + after + frame
    packets = [p for chunk in chunked(stream, cuts) for p in parser.feed(chunk)]
    assert [(p.id, p.error, p.data) for p in packets] == [(device_id, error, data)] * 2


@FUZZ
@given(
    protocol=st.sampled_from([1, 2]),
    data=st.binary(min_size=1, max_size=60),
    flips=st.lists(st.integers(0, 8 * 80 - 1), min_size=1, max_size=3, unique=True),
)
def test_bit_flipped_or_truncated_frames_are_never_returned(protocol, data, flips):
    module = MODULES[protocol]
    good = module.encode_status(7, 0, data)
    if protocol == 1:
        flips = flips[:1]  # a sum checksum catches every single-bit error
    frame = bytearray(good)
    for bit in flips:  # CRC-16/0x8005 catches every error of 1 to 3 bits in frames this short
        frame[(bit // 8) % len(frame)] ^= 1 << (bit % 8)
    if bytes(frame) == good:
        return
    assert module.Parser(status=True).feed(bytes(frame)) == []
    assert module.Parser(status=True).feed(good[:-1]) == []


FRAGMENTS = st.one_of(
    st.sampled_from([b"\xff\xff", b"\xff\xff\xfd\x00", b"\xff\xff\xfd\xfd", b"\xff"]),
    st.binary(max_size=12),
    st.builds(lambda i, d: p1.encode_status(i, 0, d), st.integers(0, 0xFD), st.binary(max_size=20)),
    st.builds(lambda i, d: p2.encode_status(i, 0, d), st.integers(0, 0xFC), st.binary(max_size=20)),
)


@FUZZ
@given(protocol=st.sampled_from([1, 2]), pieces=st.lists(FRAGMENTS, max_size=200))
def test_header_heavy_streams_never_raise_and_stay_bounded(protocol, pieces):
    parser = MODULES[protocol].Parser(status=True)
    start = time.perf_counter()
    for piece in pieces:
        parser.feed(piece)
    assert time.perf_counter() - start < 2.0
    assert parser.pending <= (4 + 255 if protocol == 1 else 7 + p2.MAX_LENGTH)


@FUZZ
@given(
    protocol=st.sampled_from([1, 2]),
    device_id=st.integers(0, 0xFC),
    instruction=st.sampled_from([0x01, 0x02, 0x03, 0x04, 0x05, 0x83, 0x92]),
    params=st.binary(max_size=200),
)
def test_decoded_packets_encode_back_to_the_same_bytes(protocol, device_id, instruction, params):
    module = MODULES[protocol]
    frame = module.encode(device_id, instruction, params)
    (packet,) = module.Parser(status=False).feed(frame)
    assert (packet.id, packet.instruction, packet.params) == (device_id, instruction, params)
    assert module.encode_packet(packet) == frame
    status = module.encode_status(device_id, 0x20, params)
    (reply,) = module.Parser(status=True).feed(status)
    assert module.encode_packet(reply) == status


class ScriptedLink:
    """A byte link whose replies are a fixed byte string, handed out in chunks, then nothing, on a fake clock."""

    def __init__(self, replies: bytes, chunk: int):
        self.replies = replies
        self.chunk = max(chunk, 1)
        self.clock = FakeClock()

    def write(self, data: bytes) -> None:
        pass

    def read(self, size: int, deadline: float) -> bytes:
        if not self.replies:
            self.clock.advance_to(deadline)
            return b""
        out, self.replies = self.replies[: min(size, self.chunk)], self.replies[min(size, self.chunk) :]
        return out

    def discard_input(self) -> None:
        self.replies = b""

    def now(self) -> float:
        return self.clock.now()

    def sleep(self, seconds: float) -> None:
        self.clock.sleep(seconds)

    def close(self) -> None:
        pass


@settings(max_examples=150, deadline=None)
@given(protocol=st.sampled_from([1, 2]), junk=st.binary(max_size=600), chunk=st.integers(1, 64))
def test_bus_on_garbage_returns_or_raises_a_bus_error_in_bounded_time(protocol, junk, chunk):
    link = ScriptedLink(junk, chunk)
    bus = DynamixelBus(link, protocol, BusTiming(1_000_000, latency=0.002), retries=1)
    start = time.perf_counter()
    try:
        if protocol == 2:
            bus.sync_read(132, 4, [1, 2, 3])
        else:
            bus.read(1, 36, 2)
            bus.read_block(36, 2, [1, 2, 3])  # pipelined READs
    except DynamixelError as exc:
        assert exc.servo_ids and exc.kind in ("no_reply", "corrupt_reply", "status")
    assert time.perf_counter() - start < 1.0  # never hangs
    assert link.now() < 0.1  # and waits only the bounded timeouts: a few 2-3 ms per attempt, on the fake clock


@pytest.mark.parametrize("protocol", [1, 2])
def test_bus_finds_the_reply_behind_garbage(protocol):
    module = MODULES[protocol]
    reply = module.encode_status(1, 0, b"\x34\x12")
    bus = DynamixelBus(ScriptedLink(b"\x00\xff\x01" + reply, 3), protocol, BusTiming(1_000_000, latency=0.01))
    assert bus.read(1, 36, 2) == b"\x34\x12"


def test_pipelined_reads_find_each_reply_behind_garbage():
    """Protocol 1.0 ``read_block``: each reply is found behind line noise, with no retry to spare."""
    module = MODULES[1]
    replies = [module.encode_status(i, 0, bytes((i, 0x10 + i))) for i in (1, 2, 3)]
    stream = b"\x00\xff\x01" + replies[0] + replies[1] + b"\x13\x37\xff" + replies[2]
    bus = DynamixelBus(ScriptedLink(stream, 5), 1, BusTiming(1_000_000, latency=0.01), retries=0)
    block = bus.read_block(36, 2, [1, 2, 3])
    assert block.tolist() == [[1, 0x11], [2, 0x12], [3, 0x13]]

"""Garbled frames never crash the decoders or the emulated boards, and decode in bounded time."""

from __future__ import annotations

import random
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conductor.runtime import load_platform
from conductor_drivers.hubo_can.commands import decode_command
from conductor_drivers.hubo_can.decoder import ReplyDecoder
from conductor_drivers.hubo_can.emulator.boards import Boards, EmulatorConfig
from conductor_drivers.hubo_can.emulator.device import BoardConfig
from conductor_drivers.hubo_can.frame import CMD_ID, REF_BASE, SENSOR_REQUEST_ID, Frame, FrameError
from conductor_platforms.hubo_can_boards import DRC_HUBO, HUBO2

DECODERS = [ReplyDecoder(HUBO2), ReplyDecoder(DRC_HUBO)]
REPLY_IDS = sorted({i for d in DECODERS for i in range(0x800) if d.knows(i)})
#: Decoding must cost a small part of a 5 ms cycle: mean and 99.9th percentile (the slowest
#: few samples measure the scheduler of a shared CI machine, not the decoder).
MEAN_DECODE_SECONDS = 50e-6
P999_DECODE_SECONDS = 1e-3

frames = st.builds(Frame, can_id=st.one_of(st.sampled_from(REPLY_IDS), st.integers(0, 0x7FF)),
                   data=st.binary(max_size=8))


@settings(max_examples=2000, deadline=None)
@given(frame=frames, which=st.integers(0, 1))
def test_reply_decoder_never_crashes(frame, which):
    try:
        reply = DECODERS[which].decode(frame)
    except FrameError as exc:
        assert f"0x{frame.can_id:03X}" in str(exc) or "sensor board" in str(exc)
    else:
        assert reply is None or reply.source


def test_decode_time_is_bounded():
    rng = random.Random(1)
    times = []
    for _ in range(20000):
        frame = Frame(rng.choice(REPLY_IDS), bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 8))))
        start = time.thread_time()  # CPU time: a descheduled thread is not a slow decoder
        try:
            DECODERS[rng.randint(0, 1)].decode(frame)
        except FrameError:
            pass
        times.append(time.thread_time() - start)
    assert sum(times) / len(times) < MEAN_DECODE_SECONDS
    assert sorted(times)[int(0.999 * len(times))] < P999_DECODE_SECONDS


@settings(max_examples=500, deadline=None)
@given(data=st.binary(max_size=8), can_id=st.sampled_from([CMD_ID, SENSOR_REQUEST_ID]))
def test_command_parser_never_crashes(data, can_id):
    try:
        command = decode_command(Frame(can_id, data))
    except FrameError:
        assert len(data) < 2
    else:
        assert command.target == data[0]


TX_IDS = [CMD_ID, SENSOR_REQUEST_ID] + list(range(REF_BASE, REF_BASE + 0x26))


@pytest.fixture(scope="module")
def emulators():
    """Both robots' emulated boards, driven directly (no bus, no thread); a partial cycle closes at once."""
    config = EmulatorConfig(boards=BoardConfig(home_duration=0.0))
    return {name: Boards(load_platform(name), table, config=config)
            for name, table in (("hubo2", HUBO2), ("drc_hubo", DRC_HUBO))}


@settings(max_examples=1500, deadline=None)
@given(can_id=st.sampled_from(TX_IDS), data=st.binary(max_size=8), bus=st.integers(0, 1),
       robot=st.sampled_from(["hubo2", "drc_hubo"]))
def test_emulated_boards_survive_garbage(emulators, can_id, data, bus, robot):
    boards = emulators[robot]
    replies = boards.handle(bus, Frame(can_id, data), time.monotonic, boards.close_incomplete_cycle)
    assert all(isinstance(r, Frame) for r in replies)

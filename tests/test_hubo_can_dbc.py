"""``hubo.dbc`` describes every frame the codec sends or receives, with its real length.

- The shipped file is current and loads in cantools with strict checks.
- Layouts, both directions: cantools decodes what the codec encodes, and the
  codec decodes what cantools encodes, for every board kind.
- Every command and request builder's frame is a DBC message of its real length.
- A short walk of each robot on the CAN tier against the emulated boards, every
  frame of both buses recorded by a tap, decodes in cantools (message picked by
  id and length) and with the codec, and the two agree signal by signal.
"""

from __future__ import annotations

import logging
import math
import random
from pathlib import Path

import cantools
import pytest
from hubo_can_fixtures import running_emulator

import conductor_drivers.hubo_can as hubo_can
from conductor.config import load_config
from conductor.runtime import run
from conductor_drivers.hubo_can import codec, commands, sensors, status
from conductor_drivers.hubo_can.commands import Cmd
from conductor_drivers.hubo_can.dbc import SHORT, dbc_text
from conductor_drivers.hubo_can.decoder import ReplyDecoder
from conductor_drivers.hubo_can.frame import CMD_ID, REF_BASE, SENSOR_REQUEST_ID, Frame
from conductor_drivers.hubo_can.status import MotorStatus
from conductor_drivers.hubo_can.transport import open_bus
from conductor_platforms.hubo_can_boards import DRC_HUBO, HUBO2, HuboCanTable

ROOT = Path(__file__).resolve().parents[1]
DBC_PATH = Path(hubo_can.__file__).with_name("hubo.dbc")
Messages = dict[tuple[int, int], cantools.database.Message]


@pytest.fixture(scope="module")
def db():
    """The shipped DBC, loaded with strict checks; shared ids are the only warnings."""
    records: list[logging.LogRecord] = []
    handler = logging.Handler()
    handler.emit = records.append
    logger = logging.getLogger("cantools")
    logger.addHandler(handler)
    try:
        database = cantools.database.load_file(str(DBC_PATH), strict=True)
    finally:
        logger.removeHandler(handler)
    for record in records:  # "Overwriting message A with B ... identical masked frame ids"
        assert "identical masked frame ids" in record.getMessage(), record.getMessage()
    return database


@pytest.fixture(scope="module")
def messages(db) -> Messages:
    """DBC messages by (CAN id, length): several share an id."""
    out = {(m.frame_id, m.length): m for m in db.messages}
    assert len(out) == len(db.messages), "two DBC messages share an id and a length"
    return out


def dbc_decode(messages: Messages, frame: Frame) -> dict:
    """cantools' reading of ``frame``, from the message of its id and length (no truncation allowed)."""
    message = messages.get((frame.can_id, frame.dlc))
    if message is None:
        raise AssertionError(f"hubo.dbc has no message for CAN id 0x{frame.can_id:03X} with DLC {frame.dlc}: {frame}")
    return message.decode(frame.data, decode_choices=False)


def dbc_encode(messages: Messages, can_id: int, dlc: int, signals: dict) -> Frame:
    return Frame(can_id, messages[(can_id, dlc)].encode(signals))


def test_shipped_dbc_is_generated_from_the_tables(db):
    assert DBC_PATH.read_text() == dbc_text(), "regenerate: python -m conductor_drivers.hubo_can.dbc > hubo.dbc"
    assert len(db.messages) == 120


# -- the codec's view of a frame, named as the DBC's signals ----------------------------------------


def command_signals(frame: Frame) -> dict:
    """BNO/SBNO, code and the arguments of a command or sensor request, parsed by ``commands``."""
    command = commands.decode_command(frame)
    if frame.can_id == SENSOR_REQUEST_ID:
        out = {"SBNO": command.target, "REQUEST": command.code}
        return out | ({"ARG": command.arg(0)} if frame.dlc == 3 else {})
    out = {"BNO": command.target, "CMD": command.code}
    code = command.code
    if Cmd.POS_GAIN_0 <= code <= Cmd.POS_GAIN_1:
        ch, kp, ki, kd = commands.gains_of(command)
        return out | {f"KP{ch}": kp, f"KI{ch}": ki, f"KD{ch}": kd}
    if Cmd.LOWER_LIMIT <= code < Cmd.UPPER_LIMIT + commands.LIMIT_CHANNELS:
        upper, ch, enable, update, counts = commands.limit_of(command)
        prefix = "ULIM" if upper else "LLIM"
        return out | {f"{prefix}_FLAGS_{ch}": (int(update) << 1) | int(enable), f"{prefix}_{ch}": counts}
    names = {Cmd.BOARD_INFO: "CAN_RATE", Cmd.ENCODER: "ENC_PART", Cmd.ZERO_ENCODER: "ZERO_CHANNEL",
             Cmd.DRIVER: "DRIVER_ON", Cmd.CONTROL_MODE: "CONTROL_MODE", Cmd.NULL_SENSOR: "NULL_TARGET",
             Cmd.HOME: "HOME_ARG"}
    if command.args and code in names:
        out[names[code]] = command.arg(0)
    return out


def reference_signals(table: HuboCanTable, frame: Frame) -> dict:
    board = next(b for b in table.boards if b.bno == frame.can_id - REF_BASE)
    first, counts = codec.decode_reference(board, frame)
    if board.kind == "2ch":
        return {k: v for m, c in enumerate(counts) for k, v in ((f"M{m}_MAG", abs(c)), (f"M{m}_SIGN", int(c < 0)))}
    return {f"R{first + i}": c for i, c in enumerate(counts)}


def reply_signals(decoder: ReplyDecoder, table: HuboCanTable, frame: Frame) -> dict:
    """The codec's decoded reply, named as the DBC's signals."""
    reply = decoder.decode(frame)
    assert reply is not None, f"no board of {table.robot} replies on {frame}"
    value = reply.value
    if reply.kind == "encoder":
        first, counts = value
        return {f"ENC{first + i}": c for i, c in enumerate(counts)}
    if reply.kind == "status":
        wide = table.board(reply.source).kind == "2ch"
        flags = status.WIDE_BITS if wide else status.NARROW_BITS
        out = {f"M{m}_{SHORT[f]}": int(getattr(s, f)) for m, s in enumerate(value) for f in flags}
        return out | ({f"M{m}_HME": s.home_state for m, s in enumerate(value)} if wide else {})
    if reply.kind == "current":
        board = table.board(reply.source)
        if board.kind == "2ch":
            units = [round(a / codec.CURRENT_SCALE["2ch"]) for a in value.amps]
            out = {f"CUR{m}_HI": u >> 2 for m, u in enumerate(units)}
            return out | {f"CUR{m}_LO": u & 3 for m, u in enumerate(units)} | {"TEMP": value.temperature}
        out = {f"CUR{c}": a for c, a in enumerate(value.amps)}
        return out | ({"TEMP": value.temperature} if value.temperature is not None else {})
    if reply.kind == "ft":
        return {"MX": value.mx, "MY": value.my, "FZ": value.fz}
    if reply.kind == "imu":
        return {"ANGLE_X": value.angle_x, "ANGLE_Y": value.angle_y, "RATE_X": value.rate_x, "RATE_Y": value.rate_y}
    if reply.kind == "tilt":
        return {f"T{i}": v for i, v in enumerate(value)}
    if reply.kind == "info":
        return {"CHANNELS": value.channels, "CAN_RATE": value.can_rate_ms}
    return {"VOLTAGE": value.voltage, "CURRENT": value.current}


def codec_signals(decoder: ReplyDecoder, table: HuboCanTable, frame: Frame) -> dict:
    """What the codec reads in ``frame`` (a command, request, reference or reply of ``table``'s boards)."""
    if frame.can_id in (CMD_ID, SENSOR_REQUEST_ID):
        return command_signals(frame)
    if decoder.knows(frame.can_id):
        return reply_signals(decoder, table, frame)
    return reference_signals(table, frame)


def assert_same(dbc: dict, ours: dict, frame: Frame, message: str) -> None:
    assert set(dbc) == set(ours), f"{frame} ({message}): DBC signals {sorted(dbc)}, codec {sorted(ours)}"
    for name, value in ours.items():
        assert math.isclose(dbc[name], value, rel_tol=1e-9, abs_tol=1e-9), \
            f"{frame} ({message}) {name}: DBC {dbc[name]}, codec {value}"


# -- layouts, both directions ---------------------------------------------------------------------


@pytest.mark.parametrize("board_name", ["JMC0", "JMC2", "EJMC3"])
def test_two_channel_reference_and_encoder(messages, board_name):
    board = HUBO2.board(board_name)
    rng = random.Random(board.bno)
    for _ in range(20):
        counts = [rng.randint(-0x7FFFFF, 0x7FFFFF) for _ in range(2)]
        (ref,) = codec.reference_frames(board, counts)
        fields = dbc_decode(messages, ref)
        assert [(-1 if fields[f"M{m}_SIGN"] else 1) * fields[f"M{m}_MAG"] for m in range(2)] == counts
        signals = {f"M{m}_MAG": abs(c) for m, c in enumerate(counts)}
        signals |= {f"M{m}_SIGN": int(c < 0) for m, c in enumerate(counts)}
        assert codec.decode_reference(board, dbc_encode(messages, ref.can_id, 6, signals))[1] == counts
        enc = codec.encoder_frame(board, counts)
        assert [dbc_decode(messages, enc)[f"ENC{m}"] for m in range(2)] == counts
        wire = dbc_encode(messages, enc.can_id, 8, {"ENC0": counts[0], "ENC1": counts[1]})
        assert codec.decode_encoder(board, wire) == (0, counts)


@pytest.mark.parametrize("table,board_name", [(HUBO2, "EJMC2"), (DRC_HUBO, "EJMC4"), (HUBO2, "EJMC5")])
def test_int16_reference_and_encoder_every_part(messages, table, board_name):
    board = table.board(board_name)
    rng = random.Random(7)
    for _ in range(20):
        counts = [rng.randint(-32768, 32767) for _ in range(board.channels)]
        refs = codec.reference_frames(board, counts)
        assert [dbc_decode(messages, f)[f"R{c}"] for f in refs for c in range(board.channels)
                if f"R{c}" in dbc_decode(messages, f)] == counts
        for part in range(codec.encoder_parts(board)):
            enc = codec.encoder_frame(board, counts, part)
            first, n = codec.PARTS_5CH[part] if board.kind == "5ch" else (0, 3)
            fields = dbc_decode(messages, enc)
            assert fields == {f"ENC{first + i}": counts[first + i] for i in range(n)}
            wire = dbc_encode(messages, enc.can_id, enc.dlc, fields)
            assert codec.decode_encoder(board, wire) == (first, counts[first:first + n])


def _random_status(rng: random.Random, narrow: bool) -> MotorStatus:
    names = list(status.NARROW_BITS if narrow else status.WIDE_BITS)
    flags = {n: rng.random() < 0.5 for n in names}
    return MotorStatus(home_state=None if narrow else rng.randint(0, 15), **flags)


@pytest.mark.parametrize("table,board_name", [(HUBO2, "JMC4"), (HUBO2, "EJMC2"), (HUBO2, "EJMC4"), (DRC_HUBO, "EJMC5")])
def test_status_bits(messages, table, board_name):
    board = table.board(board_name)
    narrow = board.kind != "2ch"
    rng = random.Random(board.bno)
    for _ in range(30):
        motors = [_random_status(rng, narrow) for _ in range(board.channels)]
        frame = status.status_frame(board, motors)
        fields = dbc_decode(messages, frame)
        for m, motor in enumerate(motors):
            for name in (status.NARROW_BITS if narrow else status.WIDE_BITS):
                assert fields[f"M{m}_{SHORT[name]}"] == int(getattr(motor, name)), (m, name)
            if not narrow:
                assert fields[f"M{m}_HME"] == motor.home_state
        assert status.decode_status(board, dbc_encode(messages, frame.can_id, frame.dlc, fields)) == motors


def test_currents_per_board_kind(messages):
    jmc = HUBO2.board("JMC6")
    f = dbc_decode(messages, codec.current_frame(jmc, [3.07, 9.99], temperature=41))
    assert [((f[f"CUR{m}_HI"] << 2) | f[f"CUR{m}_LO"]) * 0.01 for m in range(2)] == pytest.approx([3.07, 9.99])
    assert f["TEMP"] == 41
    for table, scale, temperature in ((HUBO2, 0.001, None), (DRC_HUBO, 1 / 250, 30)):
        board = table.board("EJMC4")  # 5 channels on Hubo2+, 3 on DRC-Hubo: separate messages on one id
        amps = [round(0.05 * (i + 1) / scale) * scale for i in range(board.channels)]
        frame = codec.current_frame(board, amps, temperature=temperature or 0)
        fields = dbc_decode(messages, frame)
        assert [fields[f"CUR{c}"] for c in range(board.channels)] == pytest.approx(amps)
        assert fields.get("TEMP") == temperature
        decoded = codec.decode_current(board, dbc_encode(messages, frame.can_id, frame.dlc, fields))
        assert decoded.amps == pytest.approx(amps)


def test_sensors_and_power(messages):
    ft = sensors.FtReading(-12.34, 5.67, 789.1)
    fields = dbc_decode(messages, sensors.ft_frame(1, ft))
    assert (fields["MX"], fields["MY"], fields["FZ"]) == pytest.approx((ft.mx, ft.my, ft.fz))
    wire = dbc_encode(messages, sensors.ft_frame(7, ft).can_id, 6, {"MX": 1.5, "MY": -2.25, "FZ": -30.0})
    assert sensors.decode_ft(wire) == sensors.FtReading(1.5, -2.25, pytest.approx(-30.0))
    imu = sensors.ImuReading(1.25, -3.5, 45.0, -0.75)
    fields = dbc_decode(messages, sensors.imu_frame(3, imu))
    assert [fields[k] for k in ("ANGLE_X", "ANGLE_Y", "RATE_X", "RATE_Y")] == pytest.approx([1.25, -3.5, 45.0, -0.75])
    assert dbc_decode(messages, sensors.tilt_frame(2, (5, -6, 7))) == {"T0": 5, "T1": -6, "T2": 7}
    fields = dbc_decode(messages, sensors.power_frame(sensors.PowerReading(48.5, 12.25)))
    assert (fields["VOLTAGE"], fields["CURRENT"]) == pytest.approx((48.5, 12.25))


#: One frame of every command and request builder, at its real length.
BUILT = [
    commands.initialize(0x05), commands.board_info_request(0x05, 10), commands.status_request(0x05),
    commands.encoder_request(0x05), commands.encoder_request(0x25, 1), commands.current_request(0x05),
    commands.zero_encoder(0x02), commands.zero_encoder(0x02, 1), commands.position_gains(0x07, 1, 1200, 3, 450),
    commands.position_gains(0x07, 0, 9, 8, 7), commands.driver_enable(0x03, True), commands.controller_on(0x03),
    commands.controller_off(0x03), commands.control_mode(0x05, current=True), commands.home(0x02),
    commands.home(0x02, channel=1), commands.position_limit(0x05, 3, upper=True, counts=-123456),
    commands.position_limit(0x05, 0, upper=False, counts=99, enable=True, update=False),
    commands.null_sensor(2, commands.NULL_TILT), commands.null_sensor(1, commands.NULL_FT),
    commands.null_sensor(3, None), commands.power_request(), commands.ft_request(1), commands.tilt_request(2),
    commands.imu_request(3),
]


@pytest.mark.parametrize("frame", BUILT, ids=str)
def test_every_command_builder_is_described_at_its_length(messages, frame):
    fields = dbc_decode(messages, frame)
    assert_same(fields, command_signals(frame), frame, messages[(frame.can_id, frame.dlc)].name)
    assert dbc_encode(messages, frame.can_id, frame.dlc, fields) == frame  # and encodes back byte for byte


# -- every frame of a short walk on the CAN tier ---------------------------------------------------


def record_walk(platform: str, tmp_path: Path) -> set[Frame]:
    """Every distinct frame on both buses during a short walk of ``platform`` on the emulated boards."""
    with running_emulator(platform) as robot:
        taps = [open_bus(robot.interface, ch) for ch in robot.channels]
        try:
            channels = "[" + ", ".join(robot.channels) + "]"
            overrides = ["record.rerun=false", "record.parquet=false", "script.steps=1", "script.stand_before=1.0",
                         "script.stand_after=0.2", "driver.options.interface=virtual",
                         f"driver.options.channels={channels}"]
            config = load_config(ROOT / "configs" / f"{platform}_can.yaml", overrides)
            result = run(config, ROOT / "scripts" / "walk.py", tmp_path / platform)
            assert result.ok, result.message
            frames = set()
            for tap in taps:
                while (msg := tap.recv(timeout=0.0)) is not None:
                    frames.add(Frame(msg.arbitration_id, bytes(msg.data)))
        finally:
            for tap in taps:
                tap.shutdown()
    return frames


@pytest.mark.slow
@pytest.mark.parametrize("table", [DRC_HUBO, HUBO2], ids=lambda t: t.robot)
def test_every_frame_of_a_walk_decodes_alike_in_cantools_and_the_codec(messages, table, tmp_path):
    frames = record_walk(table.robot, tmp_path)
    decoder = ReplyDecoder(table)
    seen = set()
    for frame in sorted(frames, key=lambda f: (f.can_id, f.data)):
        name = messages[(frame.can_id, frame.dlc)].name if (frame.can_id, frame.dlc) in messages else "?"
        assert_same(dbc_decode(messages, frame), codec_signals(decoder, table, frame), frame, name)
        seen.add(name)
    # the walk used every kind of message the driver sends and the boards answer (3-byte commands:
    # the 5-channel boards' encoder part requests, on Hubo2+ only)
    expected = {"BoardCommand2", "BoardCommand8", "SensorRequest2", "SensorRequest3",
                "REF_JMC0", "ENC_JMC0", "STATUS_JMC0", "CURRENT_JMC0", "INFO_JMC0",
                "FT_LFOOT", "IMU_PELVIS", "INFO_PELVIS", "INFO_POWER"}
    if table is HUBO2:
        expected |= {"BoardCommand3", "REF_EJMC2", "STATUS_EJMC2", "CURRENT_EJMC2", "REF_EJMC4_CH3_4",
                     "ENC_EJMC4_CH3_4", "STATUS_EJMC4_5CH", "CURRENT_EJMC4_5CH"}
    else:
        expected |= {"REF_EJMC4", "ENC_EJMC4", "STATUS_EJMC4_3CH", "CURRENT_EJMC4_3CH"}
    assert expected <= seen, sorted(expected - seen)

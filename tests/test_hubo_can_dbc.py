"""The shipped hubo.dbc is current, and cantools and the codec agree on every layout.

Each check encodes with one side and decodes with the other, for representative
boards of every kind (2-channel JMC, 3-channel neck and DRC wrist, 5-channel fingers).
"""

from __future__ import annotations

import random
from pathlib import Path

import cantools
import pytest

import conductor_drivers.hubo_can as hubo_can
from conductor_drivers.hubo_can import codec, commands, sensors, status
from conductor_drivers.hubo_can.dbc import dbc_text
from conductor_drivers.hubo_can.frame import Frame
from conductor_drivers.hubo_can.status import MotorStatus
from conductor_platforms.hubo_can_boards import DRC_HUBO, HUBO2

DBC_PATH = Path(hubo_can.__file__).with_name("hubo.dbc")


@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(DBC_PATH))


def decode(db, frame: Frame) -> dict:
    return db.decode_message(frame.can_id, frame.data, decode_choices=False, allow_truncated=True)


def test_shipped_dbc_is_generated_from_the_tables():
    assert DBC_PATH.read_text() == dbc_text(), "regenerate: python -m conductor_drivers.hubo_can.dbc > hubo.dbc"


@pytest.mark.parametrize("board_name", ["JMC0", "JMC2", "EJMC3"])
def test_two_channel_reference_and_encoder(db, board_name):
    board = HUBO2.board(board_name)
    rng = random.Random(board.bno)
    for _ in range(20):
        counts = [rng.randint(-0x7FFFFF, 0x7FFFFF) for _ in range(2)]
        (ref,) = codec.reference_frames(board, counts)
        fields = decode(db, ref)
        assert [(-1 if fields[f"M{m}_SIGN"] else 1) * fields[f"M{m}_MAG"] for m in range(2)] == counts
        msg = db.get_message_by_frame_id(ref.can_id)
        signals = {f"M{m}_MAG": abs(c) for m, c in enumerate(counts)}
        signals |= {f"M{m}_SIGN": int(c < 0) for m, c in enumerate(counts)}
        assert codec.decode_reference(board, Frame(ref.can_id, msg.encode(signals)))[1] == counts
        enc = codec.encoder_frame(board, counts)
        assert [decode(db, enc)[f"ENC{m}"] for m in range(2)] == counts
        encoded = db.get_message_by_frame_id(enc.can_id).encode({"ENC0": counts[0], "ENC1": counts[1]})
        assert codec.decode_encoder(board, Frame(enc.can_id, encoded)) == (0, counts)


@pytest.mark.parametrize("table,board_name", [(HUBO2, "EJMC2"), (DRC_HUBO, "EJMC4"), (HUBO2, "EJMC5")])
def test_int16_reference_and_encoder(db, table, board_name):
    board = table.board(board_name)
    rng = random.Random(7)
    for _ in range(20):
        counts = [rng.randint(-32768, 32767) for _ in range(board.channels)]
        ref = codec.reference_frames(board, counts)[0]
        assert [decode(db, ref)[f"R{c}"] for c in range(3)] == counts[:3]
        enc = codec.encoder_frame(board, counts, 0)
        encoded = db.get_message_by_frame_id(enc.can_id).encode({f"ENC{c}": v for c, v in enumerate(counts[:3])})
        assert codec.decode_encoder(board, Frame(enc.can_id, encoded)) == (0, counts[:3])


def _random_status(rng: random.Random, narrow: bool) -> MotorStatus:
    names = list(status.NARROW_BITS if narrow else status.WIDE_BITS)
    flags = {n: rng.random() < 0.5 for n in names}
    return MotorStatus(home_state=None if narrow else rng.randint(0, 15), **flags)


@pytest.mark.parametrize("table,board_name", [(HUBO2, "JMC4"), (HUBO2, "EJMC2"), (HUBO2, "EJMC4"), (DRC_HUBO, "EJMC5")])
def test_status_bits(db, table, board_name):
    board = table.board(board_name)
    narrow = board.kind != "2ch"
    short = {f: status.FLAG_NAMES.get(f, f) for f in status.WIDE_BITS}
    short.update(driver_on="HIP", controller_on="RUN", current_mode="MOD", limit_switch="LIM")
    rng = random.Random(board.bno)
    for _ in range(30):
        motors = [_random_status(rng, narrow) for _ in range(board.channels)]
        frame = status.status_frame(board, motors)
        fields = decode(db, frame)
        for m, motor in enumerate(motors):
            for name in (status.NARROW_BITS if narrow else status.WIDE_BITS):
                assert fields[f"M{m}_{short[name]}"] == int(getattr(motor, name)), (m, name)
            if not narrow:
                assert fields[f"M{m}_HME"] == motor.home_state
        msg = db.get_message_by_frame_id(frame.can_id)
        wire = msg.encode({s.name: fields.get(s.name, 0) for s in msg.signals})[:frame.dlc]
        assert status.decode_status(board, Frame(frame.can_id, wire)) == motors


def test_currents(db):
    jmc = HUBO2.board("JMC6")
    frame = codec.current_frame(jmc, [3.07, 9.99], temperature=41)
    f = decode(db, frame)
    assert [((f[f"CUR{m}_HI"] << 2) | f[f"CUR{m}_LO"]) * 0.01 for m in range(2)] == pytest.approx([3.07, 9.99])
    assert f["TEMP"] == 41
    neck = HUBO2.board("EJMC2")
    frame = codec.current_frame(neck, [0.2, 0.4, 0.8], temperature=30)
    assert [decode(db, frame)[f"CUR{c}"] for c in range(3)] == pytest.approx([0.2, 0.4, 0.8], abs=0.002)
    for table, scale, layout in ((HUBO2, 0.001, (0, 1, 2, 4, 5)), (DRC_HUBO, 1 / 250, (0, 1, 3))):
        board = table.board("EJMC4")  # mixed board: raw bytes in the DBC, the scale is per robot
        amps = [0.1 * (i + 1) * (250 * scale) for i in range(board.channels)]
        raw = decode(db, codec.current_frame(board, amps))
        assert [raw[f"CUR_B{b}"] * scale for b in layout] == pytest.approx(amps, abs=scale)


def test_sensors_and_power(db):
    ft = sensors.FtReading(-12.34, 5.67, 789.1)
    fields = decode(db, sensors.ft_frame(1, ft))
    assert (fields["MX"], fields["MY"], fields["FZ"]) == pytest.approx((ft.mx, ft.my, ft.fz))
    msg = db.get_message_by_name("FT_LWRIST")
    assert sensors.decode_ft(Frame(msg.frame_id, msg.encode({"MX": 1.5, "MY": -2.25, "FZ": -30.0}))) == \
        sensors.FtReading(1.5, -2.25, pytest.approx(-30.0))
    imu = sensors.ImuReading(1.25, -3.5, 45.0, -0.75)
    fields = decode(db, sensors.imu_frame(3, imu))
    assert [fields[k] for k in ("ANGLE_X", "ANGLE_Y", "RATE_X", "RATE_Y")] == pytest.approx([1.25, -3.5, 45.0, -0.75])
    fields = decode(db, sensors.power_frame(sensors.PowerReading(48.5, 12.25)))
    assert (fields["VOLTAGE"], fields["CURRENT"]) == pytest.approx((48.5, 12.25))


def test_board_commands_multiplexed(db):
    msg = db.get_message_by_name("BoardCommand")
    cases = [
        (commands.position_gains(0x07, 1, 1200, 3, 450), {"KP1": 1200, "KI1": 3, "KD1": 450}),
        (commands.home(0x02, channel=1), {"HOME_ARG": 0x22}),
        (commands.zero_encoder(0x02), {"ZERO_CHANNEL": 0x0F}),
        (commands.position_limit(0x05, 3, upper=True, counts=-123456), {"ULIM_3": -123456, "ULIM_FLAGS_3": 3}),
        (commands.control_mode(0x05, current=True), {"CONTROL_MODE": 1}),
        (commands.encoder_request(0x25, 1), {"ENC_PART": 1}),
        (commands.null_sensor(2, commands.NULL_TILT), {"NULL_TARGET": 4}),
    ]
    for frame, expected in cases:
        fields = decode(db, frame)
        assert fields["BNO"] == frame.data[0] and fields["CMD"] == frame.data[1]
        assert {k: fields[k] for k in expected} == expected
        wire = msg.encode({"BNO": frame.data[0], "CMD": frame.data[1], **expected})
        parsed = commands.decode_command(Frame(1, wire))
        assert parsed.args[:len(frame.data) - 2] == frame.data[2:]
    parsed = commands.decode_command(Frame(1, msg.encode({"BNO": 1, "CMD": 0x54, "LLIM_4": 99, "LLIM_FLAGS_4": 1})))
    assert commands.limit_of(parsed) == (False, 4, True, False, 99)

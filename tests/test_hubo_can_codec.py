"""Codec vectors computed by hand from the reference facts (hubo-can-protocol.md)."""

from __future__ import annotations

import struct

import pytest

from conductor_drivers.hubo_can import codec, commands, sensors, status
from conductor_drivers.hubo_can.frame import Frame, FrameError, info_id
from conductor_platforms.hubo_can_boards import DRC_HUBO, HUBO2


def test_sign_magnitude_24_bit():
    # bit 23 = sign, bits 0-22 = magnitude, little endian
    assert codec.encode_sm24(1000) == bytes([0xE8, 0x03, 0x00])
    assert codec.encode_sm24(-1000) == bytes([0xE8, 0x03, 0x80])
    assert codec.encode_sm24(-1) == bytes([0x01, 0x00, 0x80])
    assert codec.encode_sm24(0x7FFFFF) == bytes([0xFF, 0xFF, 0x7F])
    assert codec.encode_sm24(-0x7FFFFF) == bytes([0xFF, 0xFF, 0xFF])
    assert codec.decode_sm24(bytes([0x00, 0x00, 0x80])) == 0  # negative zero
    assert codec.decode_sm24(bytes([0x39, 0x30, 0x81])) == -(0x013039)
    for value in (0, 1, -1, 123456, -123456, 0x7FFFFF, -0x7FFFFF):
        assert codec.decode_sm24(codec.encode_sm24(value)) == value
    with pytest.raises(ValueError, match="24-bit"):
        codec.encode_sm24(0x800000)


def test_two_channel_reference_frame():
    jmc3 = HUBO2.board("JMC3")  # RAP, RAR: two motors
    (frame,) = codec.reference_frames(jmc3, [-1000, 70000])
    assert frame.can_id == 0x10 + 0x03 and frame.dlc == 6
    assert frame.data == bytes([0xE8, 0x03, 0x80]) + (70000).to_bytes(3, "little")
    assert codec.decode_reference(jmc3, frame) == (0, [-1000, 70000])


def test_single_motor_board_repeats_motor_0():
    jmc2 = HUBO2.board("JMC2")  # RKN only
    (frame,) = codec.reference_frames(jmc2, [-5])
    assert frame.data == bytes([5, 0, 0x80, 5, 0, 0x80])


def test_counts_formula_from_the_facts():
    # counts = rad * (driven/drive) * harmonic * enc/rev / (2 pi): RKN Hubo2+ 16:16, 160, 4000
    import math

    assert HUBO2.joint("RKN").to_counts(1.0) == round(1.0 * 16 / 16 * 160 * 4000 / (2 * math.pi))
    # DRC-Hubo knee 13:25; hip roll 324:1024 with harmonic 160
    assert DRC_HUBO.joint("LKN").to_counts(0.5) == round(0.5 * 25 / 13 * 160 * 4000 / (2 * math.pi))
    assert HUBO2.joint("LHR").to_counts(-0.2) == round(-0.2 * 1024 / 324 * 160 * 4000 / (2 * math.pi))
    # DRC wrist roll 1:2, harmonic 100, 128 counts/rev
    assert DRC_HUBO.joint("RWR").to_counts(1.0) == round(2 * 100 * 128 / (2 * math.pi))


def test_encoder_replies():
    jmc0 = HUBO2.board("JMC0")
    frame = Frame(0x60, struct.pack("<2i", -123456, 7))
    assert codec.decode_encoder(jmc0, frame) == (0, [-123456, 7])
    assert codec.encoder_frame(jmc0, [-123456, 7]) == frame
    neck = HUBO2.board("EJMC2")  # 3 channels, int16
    frame = Frame(0x60 + 0x22, bytes([0x10, 0x00, 0xF0, 0xFF, 0x00, 0x80]))
    assert codec.decode_encoder(neck, frame) == (0, [16, -16, -32768])
    fingers = HUBO2.board("EJMC4")  # 5 channels: part 0 = ch 0-2 (DLC 6), part 1 = ch 3-4 (DLC 4)
    counts = [1, -2, 3, -4, 5]
    part0, part1 = (codec.encoder_frame(fingers, counts, p) for p in (0, 1))
    assert (part0.dlc, part1.dlc) == (6, 4)
    assert codec.decode_encoder(fingers, part0) == (0, [1, -2, 3])
    assert codec.decode_encoder(fingers, part1) == (3, [-4, 5])


def test_int16_reference_of_ejmc_boards():
    wrist = DRC_HUBO.board("EJMC4")  # 3-channel on DRC-Hubo
    (frame,) = codec.reference_frames(wrist, [-300, 0, 0])
    assert frame.can_id == 0x34 and frame.data == struct.pack("<3h", -300, 0, 0)
    with pytest.raises(ValueError, match="EJMC4.*int16"):
        codec.reference_frames(wrist, [40000, 0, 0])


def test_currents_10_bit():
    jmc1 = HUBO2.board("JMC1")
    # cur_i = (B[i] << 2) | ((B3 >> 2i) & 3), in 10 mA; temperature in B2
    frame = Frame(0x1C1, bytes([0x40, 0x12, 37, 0b1011]))
    reading = codec.decode_current(jmc1, frame)
    assert reading.amps == pytest.approx(((0x40 << 2 | 3) / 100, (0x12 << 2 | 2) / 100))
    assert reading.temperature == 37
    assert codec.current_frame(jmc1, [2.59, 0.74], 37) == frame
    assert codec.decode_current(jmc1, codec.current_frame(jmc1, [50.0, 0.0])).amps[0] == pytest.approx(10.23)


def test_status_two_channel_layout():
    jmc0 = HUBO2.board("JMC0")
    # ch0: HIP + RUN, HME = 6 (homed); JAM + BIG; TMP.  ch1: only HME = 0xE (failed), ENC.
    data = bytes([0x63, 0x05, 0x10, 0x00, 0xE0, 0x08, 0x00, 0x00])
    ch0, ch1 = status.decode_status(jmc0, Frame(0x150, data))
    assert ch0.driver_on and ch0.controller_on and not ch0.current_mode and ch0.home_state == 6 and ch0.homed
    assert ch0.errors == ["JAM", "BIG", "TMP"]
    assert ch1.home_state == 0xE and ch1.homed is False and ch1.errors == ["ENC"]
    assert status.status_frame(jmc0, [ch0, ch1]).data == data


def test_status_one_byte_layout():
    neck = HUBO2.board("EJMC2")
    # HIP RUN MOD LIM JAM PWM BIG ENC = b0..b7
    motors = status.decode_status(neck, Frame(0x172, bytes([0x43, 0x10, 0x80])))
    assert motors[0].driver_on and motors[0].controller_on and motors[0].big_error and motors[0].home_state is None
    assert motors[1].errors == ["JAM"] and not motors[1].driver_on
    assert motors[2].errors == ["ENC"]
    with pytest.raises(FrameError, match=r"EJMC2.*0x172"):
        status.decode_status(neck, Frame(0x172, bytes([0x43])))


def test_ft_and_imu_scaling():
    # F/T: Mx, My int16 /100 N.m, Fz int16 /10 N
    frame = Frame(0x41, struct.pack("<3h", -150, 25, 4123))
    assert sensors.decode_ft(frame) == sensors.FtReading(-1.5, 0.25, pytest.approx(412.3))
    assert sensors.ft_frame(1, sensors.FtReading(-1.5, 0.25, 412.3)) == frame
    # IMU 0x53: angle x, angle y [deg], rate x, rate y [deg/s], int16 / 100
    frame = Frame(0x53, struct.pack("<4h", 150, -275, 1000, -1))
    reading = sensors.decode_imu(frame)
    angles = (reading.angle_x, reading.angle_y, reading.rate_x, reading.rate_y)
    assert angles == pytest.approx((1.5, -2.75, 10.0, -0.01))
    assert sensors.decode_ft(sensors.ft_frame(2, sensors.FtReading(0, 0, 1e6))).fz == pytest.approx(3276.7)


def test_board_commands():
    assert commands.initialize(0x05) == Frame(0x01, bytes([0x05, 0xFA]))
    assert commands.controller_on(0x23) == Frame(0x01, bytes([0x23, 0x0E]))
    assert commands.controller_off(0x23) == Frame(0x01, bytes([0x23, 0x0F]))
    assert commands.home(0x03).data == bytes([0x03, 0x11, 0xF2, 0, 0, 0, 0, 0])
    assert commands.home(0x03, channel=1).data[2] == ((1 + 1) << 4) | 0x02
    assert commands.zero_encoder(0x04).data == bytes([0x04, 0x06, 0x0F])
    assert commands.zero_encoder(0x04, 1).data == bytes([0x04, 0x06, 0x01])
    assert commands.position_gains(0x08, 1, 1000, 2, 300).data == bytes([0x08, 0x08, 0xE8, 0x03, 2, 0, 0x2C, 0x01])
    assert commands.control_mode(0x08, current=True).data == bytes([0x08, 0x10, 0x01])
    assert commands.driver_enable(0x08, False).data == bytes([0x08, 0x0B, 0x00])
    frame = commands.position_limit(0x02, 0, upper=True, counts=-5)
    assert frame.data == bytes([0x02, 0x56, 0x03]) + struct.pack("<i", -5)
    assert commands.position_limit(0x02, 1, upper=False, counts=9, update=False).data[1:3] == bytes([0x51, 0x01])
    assert commands.status_request(0x0A) == Frame(0x01, bytes([0x0A, 0x02]))
    assert commands.encoder_request(0x24, 1) == Frame(0x01, bytes([0x24, 0x03, 0x01]))
    assert commands.current_request(0x0A) == Frame(0x01, bytes([0x0A, 0x04]))


def test_sensor_requests_and_null():
    assert commands.ft_request(1) == Frame(0x02, bytes([1, 0x12]))
    assert commands.tilt_request(2) == Frame(0x02, bytes([2, 0x22]))
    assert commands.imu_request(3) == Frame(0x02, bytes([3, 0x00, 0x01]))
    # null: 0x01 [SBNO + 0x2F, 0x81, t], t = 0 for F/T, 4 for tilt
    assert commands.null_sensor(1, commands.NULL_FT) == Frame(0x01, bytes([0x30, 0x81, 0x00]))
    assert commands.null_sensor(2, commands.NULL_TILT) == Frame(0x01, bytes([0x31, 0x81, 0x04]))
    assert info_id(0x31) == 0x190 + 0x31 + 0x80 and info_id(0x05) == 0x195


def test_command_parsing_round_trip():
    cmd = commands.decode_command(commands.home(0x09, channel=1))
    assert (cmd.target, cmd.code) == (0x09, commands.Cmd.HOME)
    assert commands.home_channels(cmd, 2) == [1]
    assert commands.home_channels(commands.decode_command(commands.home(0x09)), 2) == [0, 1]
    assert commands.gains_of(commands.decode_command(commands.position_gains(1, 0, 7, 8, 9))) == (0, 7, 8, 9)
    limit = commands.decode_command(commands.position_limit(1, 2, upper=False, counts=-77))
    assert commands.limit_of(limit) == (False, 2, True, True, -77)
    with pytest.raises(FrameError, match="board 0x09"):
        commands.home_channels(commands.Command(0x09, commands.Cmd.HOME, bytes([0x52])), 2)


def test_errors_name_id_and_board():
    with pytest.raises(FrameError, match=r"encoder reply from JMC3 \(CAN id 0x063\): DLC 5, expected 8"):
        codec.decode_encoder(HUBO2.board("JMC3"), Frame(0x63, bytes(5)))
    with pytest.raises(FrameError, match=r"current reply from EJMC4"):
        codec.decode_current(HUBO2.board("EJMC4"), Frame(0x1E4, bytes(3)))
    with pytest.raises(FrameError, match="11-bit"):
        Frame(0x800, b"")

"""Generate ``hubo.dbc``, the DBC description of the Hubo CAN messages of both robots.

Run ``python -m conductor_drivers.hubo_can.dbc > drivers/hubo_can/hubo.dbc``
after changing a board table; a test checks the shipped file is current and
that cantools and :mod:`~conductor_drivers.hubo_can.codec` agree on every layout.

DBC cannot express two things of the protocol, so they are split into fields:
24-bit sign-magnitude references become ``Mn_MAG`` (23 bits) and ``Mn_SIGN``
(1 = negative), and 10-bit 2-channel currents become ``CURn_HI`` (bits 9–2 in
byte n) and ``CURn_LO`` (bits 1–0 in byte 3). EJMC4/5 are 5-channel boards on
Hubo2+ and 3-channel boards on DRC-Hubo: their current reply is listed as raw
bytes (the scale differs per robot).
"""

from __future__ import annotations

import sys
from collections import defaultdict

from conductor_drivers.hubo_can.commands import LIMIT_CHANNELS, Cmd
from conductor_drivers.hubo_can.frame import (
    CMD_ID,
    CURRENT_BASE,
    ENC_BASE,
    FT_BASE,
    IMU_BASE,
    REF_BASE,
    SENSOR_REQUEST_ID,
    STATUS_BASE,
    info_id,
)
from conductor_drivers.hubo_can.sensors import POWER_REPLY_ID
from conductor_drivers.hubo_can.status import FLAG_NAMES, NARROW_BITS, WIDE_BITS
from conductor_platforms.hubo_can_boards import CHANNELS, POWER_BOARD_BNO, TABLES, HuboCanTable

HEADER = 'VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: Driver Boards\n'
_SHORT = {**FLAG_NAMES, "driver_on": "HIP", "controller_on": "RUN", "current_mode": "MOD", "limit_switch": "LIM"}


def _sig(name: str, start: int, length: int, signed: bool = False, scale: float = 1, unit: str = "",
         mux: str = "", rx: str = "Boards") -> str:
    sign = "-" if signed else "+"
    lo, hi = (-(1 << (length - 1)), (1 << (length - 1)) - 1) if signed else (0, (1 << length) - 1)
    mux_part = f" {mux}" if mux else ""
    return (f' SG_ {name}{mux_part} : {start}|{length}@1{sign} ({_num(scale)},0) '
            f'[{_num(lo * scale)}|{_num(hi * scale)}] "{unit}" {rx}')


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:.10g}"


def _msg(can_id: int, name: str, dlc: int, sender: str, signals: list[str]) -> str:
    return "\n".join([f"BO_ {can_id} {name}: {dlc} {sender}", *signals]) + "\n"


def _mux(code: int) -> str:
    return f"m{int(code)}"


def _command_message() -> str:
    sigs = [_sig("BNO", 0, 8), _sig("CMD", 8, 8, mux="M"),
            _sig("CAN_RATE", 16, 8, unit="ms", mux=_mux(Cmd.BOARD_INFO)),
            _sig("ENC_PART", 16, 8, mux=_mux(Cmd.ENCODER)),
            _sig("ZERO_CHANNEL", 16, 8, mux=_mux(Cmd.ZERO_ENCODER)),
            _sig("DRIVER_ON", 16, 8, mux=_mux(Cmd.DRIVER)),
            _sig("CONTROL_MODE", 16, 8, mux=_mux(Cmd.CONTROL_MODE)),
            _sig("HOME_ARG", 16, 8, mux=_mux(Cmd.HOME)),
            _sig("NULL_TARGET", 16, 8, mux=_mux(Cmd.NULL_SENSOR))]
    for ch, code in enumerate((Cmd.POS_GAIN_0, Cmd.POS_GAIN_1)):
        sigs += [_sig(f"{g}{ch}", 16 + 16 * i, 16, mux=_mux(code)) for i, g in enumerate(("KP", "KI", "KD"))]
    for prefix, base in (("LLIM", Cmd.LOWER_LIMIT), ("ULIM", Cmd.UPPER_LIMIT)):
        for ch in range(LIMIT_CHANNELS):
            sigs += [_sig(f"{prefix}_FLAGS_{ch}", 16, 8, mux=_mux(base + ch)),
                     _sig(f"{prefix}_{ch}", 24, 32, signed=True, mux=_mux(base + ch))]
    return _msg(CMD_ID, "BoardCommand", 8, "Driver", sigs)


def _board_messages(name: str, bno: int, kinds: set[str]) -> list[str]:
    kind = next(iter(kinds)) if len(kinds) == 1 else "mixed"
    if kind == "mixed" and "2ch" in kinds:
        raise ValueError(f"board {name} is a 2-channel board on one robot and an EJMC on another")
    channels = max(CHANNELS[k] for k in kinds)
    out = []
    if kind == "2ch":
        ref = [s for m in range(2) for s in (_sig(f"M{m}_MAG", 24 * m, 23), _sig(f"M{m}_SIGN", 24 * m + 23, 1))]
        out.append(_msg(REF_BASE + bno, f"REF_{name}", 6, "Driver", ref))
        out.append(_msg(ENC_BASE + bno, f"ENC_{name}", 8, "Boards",
                        [_sig(f"ENC{m}", 32 * m, 32, signed=True, rx="Driver") for m in range(2)]))
        status = [_sig(f"M{m}_{_SHORT[f]}", 32 * m + 8 * byte + bit, 1, rx="Driver")
                  for m in range(2) for f, (byte, bit) in WIDE_BITS.items()]
        status += [_sig(f"M{m}_HME", 32 * m + 4, 4, rx="Driver") for m in range(2)]
        out.append(_msg(STATUS_BASE + bno, f"STATUS_{name}", 8, "Boards", status))
        cur = [_sig(f"CUR{m}_HI", 8 * m, 8, rx="Driver") for m in range(2)]
        cur += [_sig("TEMP", 16, 8, rx="Driver")] + [_sig(f"CUR{m}_LO", 24 + 2 * m, 2, rx="Driver") for m in range(2)]
        out.append(_msg(CURRENT_BASE + bno, f"CURRENT_{name}", 4, "Boards", cur))
    else:
        ref = [_sig(f"R{c}", 16 * c, 16, signed=True) for c in range(3)]
        out.append(_msg(REF_BASE + bno, f"REF_{name}", 6, "Driver", ref))
        out.append(_msg(ENC_BASE + bno, f"ENC_{name}", 6, "Boards",
                        [_sig(f"ENC{c}", 16 * c, 16, signed=True, rx="Driver") for c in range(3)]))
        status = [_sig(f"M{m}_{_SHORT[f]}", 8 * m + bit, 1, rx="Driver")
                  for m in range(channels) for bit, f in enumerate(NARROW_BITS)]
        out.append(_msg(STATUS_BASE + bno, f"STATUS_{name}", channels, "Boards", status))
        if kind == "3ch":
            cur = [_sig(f"CUR{c}", 8 * b, 8, scale=1 / 250, unit="A", rx="Driver") for c, b in enumerate((0, 1, 3))]
            cur.append(_sig("TEMP", 16, 8, rx="Driver"))
            out.append(_msg(CURRENT_BASE + bno, f"CURRENT_{name}", 4, "Boards", cur))
        elif kind == "5ch":
            cur = [_sig(f"CUR{c}", 8 * b, 8, scale=0.001, unit="A", rx="Driver") for c, b in enumerate((0, 1, 2, 4, 5))]
            out.append(_msg(CURRENT_BASE + bno, f"CURRENT_{name}", 6, "Boards", cur))
        else:
            cur = [_sig(f"CUR_B{b}", 8 * b, 8, rx="Driver") for b in range(6)]
            out.append(_msg(CURRENT_BASE + bno, f"CURRENT_{name}", 6, "Boards", cur))
    out.append(_msg(info_id(bno), f"INFO_{name}", 2, "Boards",
                    [_sig("CHANNELS", 0, 8, rx="Driver"), _sig("CAN_RATE", 8, 8, unit="ms", rx="Driver")]))
    return out


def _sensor_messages(tables: list[HuboCanTable]) -> list[str]:
    out, seen = [], set()
    for sensor in (s for t in tables for s in t.sensors):
        if sensor.sbno in seen:
            continue
        seen.add(sensor.sbno)
        name = sensor.sensor.upper()
        if sensor.kind == "ft":
            sigs = [_sig("MX", 0, 16, True, 0.01, "N.m", rx="Driver"),
                    _sig("MY", 16, 16, True, 0.01, "N.m", rx="Driver"),
                    _sig("FZ", 32, 16, True, 0.1, "N", rx="Driver")]
            out.append(_msg(FT_BASE + sensor.sbno, f"FT_{name}", 6, "Boards", sigs))
            if name.endswith("FOOT"):
                out.append(_msg(IMU_BASE + sensor.sbno, f"TILT_{name}", 6, "Boards",
                                [_sig(f"T{i}", 16 * i, 16, True, rx="Driver") for i in range(3)]))
        else:
            sigs = [_sig(n, 16 * i, 16, True, 0.01, u, rx="Driver") for i, (n, u) in
                    enumerate((("ANGLE_X", "deg"), ("ANGLE_Y", "deg"), ("RATE_X", "deg/s"), ("RATE_Y", "deg/s")))]
            out.append(_msg(IMU_BASE + sensor.sbno, f"IMU_{name}", 8, "Boards", sigs))
        out.append(_msg(info_id(sensor.bno), f"INFO_{name}", 2, "Boards",
                        [_sig("CHANNELS", 0, 8, rx="Driver"), _sig("CAN_RATE", 8, 8, unit="ms", rx="Driver")]))
    return out


def dbc_text(tables: list[HuboCanTable] | None = None) -> str:
    """The DBC text for the boards of ``tables`` (default: Hubo2+ and DRC-Hubo)."""
    tables = list(TABLES.values()) if tables is None else tables
    kinds: dict[tuple[int, str], set[str]] = defaultdict(set)
    for table in tables:
        for board in table.boards:
            kinds[(board.bno, board.name)].add(board.kind)
    messages = [_command_message(),
                _msg(SENSOR_REQUEST_ID, "SensorRequest", 3, "Driver",
                     [_sig("SBNO", 0, 8), _sig("REQUEST", 8, 8), _sig("ARG", 16, 8)])]
    for (bno, name), board_kinds in sorted(kinds.items()):
        messages += _board_messages(name, bno, board_kinds)
    messages += _sensor_messages(tables)
    messages.append(_msg(POWER_REPLY_ID, "POWER", 4, "Boards",
                         [_sig("VOLTAGE", 0, 16, scale=0.01, unit="V", rx="Driver"),
                          _sig("CURRENT", 16, 16, scale=0.01, unit="A", rx="Driver")]))
    messages.append(_msg(info_id(POWER_BOARD_BNO), "INFO_POWER", 2, "Boards",
                         [_sig("CHANNELS", 0, 8, rx="Driver"), _sig("CAN_RATE", 8, 8, unit="ms", rx="Driver")]))
    comments = [
        f'CM_ BO_ {CMD_ID} "Board command: BNO, command code (multiplexor), arguments; '
        'short commands carry fewer bytes.";',
        'CM_ "Hubo motor-controller CAN protocol (hubo-ach). References: Mn_MAG with Mn_SIGN = 1 means -Mn_MAG counts. '
        '2-channel currents: ((CURn_HI << 2) | CURn_LO) * 0.01 A. 5-channel boards: the DLC-6 reference and encoder '
        'frames carry channels 0-2, a DLC-4 frame on the same id channels 3-4. EJMC4/5 current bytes: DRC-Hubo (3ch) '
        'B0, B1, B3 /250 A, B2 temperature; Hubo2+ (5ch) B0, B1, B2, B4, B5 /1000 A.";',
    ]
    return HEADER + "\n" + "\n".join(messages) + "\n" + "\n".join(comments) + "\n"


if __name__ == "__main__":
    sys.stdout.write(dbc_text())

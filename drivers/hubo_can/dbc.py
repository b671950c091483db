"""Generate ``hubo.dbc``, the DBC description of every Hubo CAN frame of both robots.

Run ``python -m conductor_drivers.hubo_can.dbc > drivers/hubo_can/hubo.dbc``
after changing a board table or a layout; a test checks the shipped file is
current, and decodes every frame of a recorded walk with cantools and with
:mod:`~conductor_drivers.hubo_can.codec`, signal by signal.

Every message has the real length of its frame, so one CAN id can carry
several messages, told apart by their length (DLC):

- board commands (id 0x01): ``BoardCommand2``, ``3``, ``7`` and ``8``, each
  multiplexed by the command code where it has arguments;
- sensor requests (id 0x02): ``SensorRequest2`` (F/T, tilt) and ``3`` (IMU);
- 5-channel boards: references and encoder replies of channels 0–2 (DLC 6)
  and of channels 3–4 (``…_CH3_4``, DLC 4) on one id;
- EJMC4/5, 5-channel on Hubo2+ and 3-channel on DRC-Hubo: status (DLC 5 / 3)
  and current replies (DLC 6 / 4) are separate messages (``…_5CH``,
  ``…_3CH``); their channel 0–2 references and encoders share one layout.

No two messages share an id *and* a length, which :func:`dbc_text` checks.
Tools that key messages by id alone (cantools' ``decode_message(id, ...)``,
``get_message_by_frame_id``) see only the last message of a shared id; pick
by id and length instead (``docs/full-size-tier.md``).

DBC cannot express two things of the protocol, so they are split into fields:
24-bit sign-magnitude references become ``Mn_MAG`` (23 bits) and ``Mn_SIGN``
(1 = negative), and 10-bit 2-channel currents become ``CURn_HI`` (bits 9–2 in
byte n) and ``CURn_LO`` (bits 1–0 in byte 3).
"""

from __future__ import annotations

import sys
from collections import defaultdict
from dataclasses import dataclass

from conductor_drivers.hubo_can.codec import CURRENT_BYTES, CURRENT_SCALE, PARTS_5CH
from conductor_drivers.hubo_can.commands import LIMIT_CHANNELS, Cmd, SensorRequest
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
from conductor_drivers.hubo_can.sensors import FT_FORCE_SCALE, FT_MOMENT_SCALE, IMU_SCALE, POWER_REPLY_ID, POWER_SCALE
from conductor_drivers.hubo_can.status import FLAG_NAMES, NARROW_BITS, WIDE_BITS
from conductor_platforms.hubo_can_boards import CHANNELS, POWER_BOARD_BNO, TABLES, HuboCanTable

HEADER = 'VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: Driver Boards\n'
#: Short signal names of the status flags.
SHORT = {**FLAG_NAMES, "driver_on": "HIP", "controller_on": "RUN", "current_mode": "MOD", "limit_switch": "LIM"}

#: Board commands by frame length: (code, argument signals) per code; signals are (name, start, bits, signed).
COMMANDS: dict[int, list[tuple[int, list[tuple[str, int, int, bool]]]]] = {
    2: [(c, []) for c in (Cmd.STATUS, Cmd.ENCODER, Cmd.CURRENT, Cmd.CONTROLLER_ON, Cmd.CONTROLLER_OFF,
                          Cmd.NULL_SENSOR, Cmd.POWER_READ, Cmd.INITIALIZE)],
    3: [(Cmd.BOARD_INFO, [("CAN_RATE", 16, 8, False)]), (Cmd.ENCODER, [("ENC_PART", 16, 8, False)]),
        (Cmd.ZERO_ENCODER, [("ZERO_CHANNEL", 16, 8, False)]), (Cmd.DRIVER, [("DRIVER_ON", 16, 8, False)]),
        (Cmd.CONTROL_MODE, [("CONTROL_MODE", 16, 8, False)]), (Cmd.NULL_SENSOR, [("NULL_TARGET", 16, 8, False)])],
    7: [(base + ch, [(f"{prefix}_FLAGS_{ch}", 16, 8, False), (f"{prefix}_{ch}", 24, 32, True)])
        for prefix, base in (("LLIM", Cmd.LOWER_LIMIT), ("ULIM", Cmd.UPPER_LIMIT)) for ch in range(LIMIT_CHANNELS)],
    8: [(code, [(f"{g}{ch}", 16 + 16 * i, 16, False) for i, g in enumerate(("KP", "KI", "KD"))])
        for ch, code in enumerate((Cmd.POS_GAIN_0, Cmd.POS_GAIN_1))]
       + [(Cmd.HOME, [("HOME_ARG", 16, 8, False)])],
}
#: Sensor requests by frame length: the request codes, and whether byte 2 is an argument.
SENSOR_REQUESTS = {2: (SensorRequest.FT, SensorRequest.TILT), 3: (SensorRequest.IMU,)}


@dataclass(frozen=True)
class Message:
    """One DBC message: a CAN id at one frame length.

    Attributes:
        can_id: 11-bit CAN id.
        name: message name, unique in the file.
        dlc: frame length [bytes].
        sender: ``Driver`` or ``Boards``.
        signals: ``SG_`` lines.
    """

    can_id: int
    name: str
    dlc: int
    sender: str
    signals: tuple[str, ...]

    def text(self) -> str:
        """The ``BO_`` block."""
        return "\n".join([f"BO_ {self.can_id} {self.name}: {self.dlc} {self.sender}", *self.signals]) + "\n"


def _sig(name: str, start: int, length: int, signed: bool = False, scale: float = 1, unit: str = "",
         mux: str = "", rx: str = "Boards") -> str:
    sign = "-" if signed else "+"
    lo, hi = (-(1 << (length - 1)), (1 << (length - 1)) - 1) if signed else (0, (1 << length) - 1)
    mux_part = f" {mux}" if mux else ""
    return (f' SG_ {name}{mux_part} : {start}|{length}@1{sign} ({_num(scale)},0) '
            f'[{_num(lo * scale)}|{_num(hi * scale)}] "{unit}" {rx}')


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:.10g}"


def _msg(can_id: int, name: str, dlc: int, sender: str, signals: list[str]) -> Message:
    return Message(can_id, name, dlc, sender, tuple(signals))


def _rx(name: str, start: int, length: int, signed: bool = False, scale: float = 1, unit: str = "") -> str:
    """A signal the boards send and the driver receives."""
    return _sig(name, start, length, signed, scale, unit, rx="Driver")


def _command_messages() -> list[Message]:
    out = []
    for dlc, codes in COMMANDS.items():
        muxed = any(args for _, args in codes)
        sigs = [_sig("BNO", 0, 8), _sig("CMD", 8, 8, mux="M" if muxed else "")]
        sigs += [_sig(n, start, bits, signed, mux=f"m{int(code)}") for code, args in codes
                 for n, start, bits, signed in args]
        out.append(_msg(CMD_ID, f"BoardCommand{dlc}", dlc, "Driver", sigs))
    for dlc in SENSOR_REQUESTS:
        sigs = [_sig("SBNO", 0, 8), _sig("REQUEST", 8, 8)] + ([_sig("ARG", 16, 8)] if dlc == 3 else [])
        out.append(_msg(SENSOR_REQUEST_ID, f"SensorRequest{dlc}", dlc, "Driver", sigs))
    return out


def _int16_parts(prefix: str, name: str, can_id: int, sender: str, kind: str) -> list[Message]:
    """Reference or encoder frames of a 3/5-channel board: int16 counts, one message per part."""
    rx = "Driver" if sender == "Boards" else "Boards"
    parts = PARTS_5CH if kind == "5ch" else ((0, 3),)
    out = []
    for first, n in parts:
        suffix = "" if first == 0 else f"_CH{first}_{first + n - 1}"
        sigs = [_sig(f"{prefix}{first + c}", 16 * c, 16, signed=True, rx=rx) for c in range(n)]
        out.append(_msg(can_id, f"{'REF' if prefix == 'R' else 'ENC'}_{name}{suffix}", 2 * n, sender, sigs))
    return out


def _kind_messages(name: str, bno: int, kind: str) -> list[Message]:
    """Every frame of one board of one kind, with its real length."""
    info = _msg(info_id(bno), f"INFO_{name}", 2, "Boards", [_rx("CHANNELS", 0, 8), _rx("CAN_RATE", 8, 8, unit="ms")])
    if kind == "2ch":
        ref = [s for m in range(2) for s in (_sig(f"M{m}_MAG", 24 * m, 23), _sig(f"M{m}_SIGN", 24 * m + 23, 1))]
        status = [_rx(f"M{m}_{SHORT[f]}", 32 * m + 8 * byte + bit, 1)
                  for m in range(2) for f, (byte, bit) in WIDE_BITS.items()]
        status += [_rx(f"M{m}_HME", 32 * m + 4, 4) for m in range(2)]
        cur = [_rx(f"CUR{m}_HI", 8 * m, 8) for m in range(2)]
        cur += [_rx("TEMP", 16, 8)] + [_rx(f"CUR{m}_LO", 24 + 2 * m, 2) for m in range(2)]
        return [_msg(REF_BASE + bno, f"REF_{name}", 6, "Driver", ref),
                _msg(ENC_BASE + bno, f"ENC_{name}", 8, "Boards", [_rx(f"ENC{m}", 32 * m, 32, True) for m in range(2)]),
                _msg(STATUS_BASE + bno, f"STATUS_{name}", 8, "Boards", status),
                _msg(CURRENT_BASE + bno, f"CURRENT_{name}", 4, "Boards", cur), info]
    channels = CHANNELS[kind]
    status = [_rx(f"M{m}_{SHORT[f]}", 8 * m + bit, 1) for m in range(channels) for bit, f in enumerate(NARROW_BITS)]
    layout = CURRENT_BYTES[kind]
    cur = [_rx(f"CUR{c}", 8 * b, 8, scale=CURRENT_SCALE[kind], unit="A") for c, b in enumerate(layout)]
    if kind == "3ch":
        cur.append(_rx("TEMP", 16, 8))
    return [*_int16_parts("R", name, REF_BASE + bno, "Driver", kind),
            *_int16_parts("ENC", name, ENC_BASE + bno, "Boards", kind),
            _msg(STATUS_BASE + bno, f"STATUS_{name}", channels, "Boards", status),
            _msg(CURRENT_BASE + bno, f"CURRENT_{name}", max(layout) + 1, "Boards", cur), info]


def _board_messages(name: str, bno: int, kinds: set[str]) -> list[Message]:
    """A board's messages over every kind it has on some robot.

    A message whose layout is the same for every kind is listed once; a name
    that would carry different layouts gets the kind as suffix (``STATUS_EJMC4_5CH``).
    """
    if len(kinds) > 1 and "2ch" in kinds:
        raise ValueError(f"board {name} is a 2-channel board on one robot and an EJMC on another")
    by_name: dict[str, dict[str, Message]] = defaultdict(dict)
    for kind in sorted(kinds):
        for message in _kind_messages(name, bno, kind):
            by_name[message.name][kind] = message
    out = []
    for base, variants in by_name.items():
        layouts = {(m.dlc, m.signals) for m in variants.values()}
        if len(layouts) == 1:
            out.append(next(iter(variants.values())))
        else:
            out += [Message(m.can_id, f"{base}_{kind.upper()}", m.dlc, m.sender, m.signals)
                    for kind, m in variants.items()]
    return sorted(out, key=lambda m: (m.can_id, -m.dlc))


def _sensor_messages(tables: list[HuboCanTable]) -> list[Message]:
    out, seen = [], set()
    for sensor in (s for t in tables for s in t.sensors):
        if sensor.sbno in seen:
            continue
        seen.add(sensor.sbno)
        name = sensor.sensor.upper()
        if sensor.kind == "ft":
            sigs = [_rx("MX", 0, 16, True, FT_MOMENT_SCALE, "N.m"), _rx("MY", 16, 16, True, FT_MOMENT_SCALE, "N.m"),
                    _rx("FZ", 32, 16, True, FT_FORCE_SCALE, "N")]
            out.append(_msg(FT_BASE + sensor.sbno, f"FT_{name}", 6, "Boards", sigs))
            out.append(_msg(IMU_BASE + sensor.sbno, f"TILT_{name}", 6, "Boards",
                            [_rx(f"T{i}", 16 * i, 16, True) for i in range(3)]))
        else:
            sigs = [_rx(n, 16 * i, 16, True, IMU_SCALE, u) for i, (n, u) in
                    enumerate((("ANGLE_X", "deg"), ("ANGLE_Y", "deg"), ("RATE_X", "deg/s"), ("RATE_Y", "deg/s")))]
            out.append(_msg(IMU_BASE + sensor.sbno, f"IMU_{name}", 8, "Boards", sigs))
        out.append(_msg(info_id(sensor.bno), f"INFO_{name}", 2, "Boards",
                        [_rx("CHANNELS", 0, 8), _rx("CAN_RATE", 8, 8, unit="ms")]))
    return out


def dbc_messages(tables: list[HuboCanTable] | None = None) -> list[Message]:
    """Every message of the boards of ``tables`` (default: Hubo2+ and DRC-Hubo).

    Raises:
        ValueError: two messages share a name, or a CAN id and a length.
    """
    tables = list(TABLES.values()) if tables is None else tables
    kinds: dict[tuple[int, str], set[str]] = defaultdict(set)
    for table in tables:
        for board in table.boards:
            kinds[(board.bno, board.name)].add(board.kind)
    messages = _command_messages()
    for (bno, name), board_kinds in sorted(kinds.items()):
        messages += _board_messages(name, bno, board_kinds)
    messages += _sensor_messages(tables)
    messages.append(_msg(POWER_REPLY_ID, "POWER", 4, "Boards",
                         [_rx("VOLTAGE", 0, 16, scale=POWER_SCALE, unit="V"),
                          _rx("CURRENT", 16, 16, scale=POWER_SCALE, unit="A")]))
    messages.append(_msg(info_id(POWER_BOARD_BNO), "INFO_POWER", 2, "Boards",
                         [_rx("CHANNELS", 0, 8), _rx("CAN_RATE", 8, 8, unit="ms")]))
    seen: dict[tuple[int, int] | str, str] = {}
    for m in messages:
        for key in ((m.can_id, m.dlc), m.name):
            if key in seen:
                raise ValueError(f"DBC messages {seen[key]} and {m.name} share {key!r}")
            seen[key] = m.name
    return messages


def _choices() -> list[str]:
    """Value tables naming the command and request codes."""
    codes = {int(c): c.name for c in Cmd}
    codes |= {int(Cmd.LOWER_LIMIT) + ch: f"LOWER_LIMIT_{ch}" for ch in range(LIMIT_CHANNELS)}
    codes |= {int(Cmd.UPPER_LIMIT) + ch: f"UPPER_LIMIT_{ch}" for ch in range(LIMIT_CHANNELS)}
    cmd = " ".join(f'{code} "{name}"' for code, name in sorted(codes.items()))
    req = " ".join(f'{int(r)} "{r.name}"' for r in sorted(SensorRequest))
    return [f"VAL_ {CMD_ID} CMD {cmd} ;", f"VAL_ {SENSOR_REQUEST_ID} REQUEST {req} ;"]


def dbc_text(tables: list[HuboCanTable] | None = None) -> str:
    """The DBC text for the boards of ``tables`` (default: Hubo2+ and DRC-Hubo)."""
    comments = [
        f'CM_ BO_ {CMD_ID} "Board command: BNO, command code (multiplexor where the command has arguments). '
        'One message per frame length (BoardCommand2, 3, 7, 8): pick the message by id and DLC.";',
        'CM_ "Hubo motor-controller CAN protocol (hubo-ach). Several messages share an id and differ in length: '
        'pick by id and DLC. References: Mn_MAG with Mn_SIGN = 1 means -Mn_MAG counts. 2-channel currents: '
        '((CURn_HI << 2) | CURn_LO) * 0.01 A. 5-channel boards: the DLC-6 reference and encoder frames carry '
        'channels 0-2, the DLC-4 frames (_CH3_4) channels 3-4. EJMC4/5 are 3-channel boards on DRC-Hubo (_3CH) '
        'and 5-channel boards on Hubo2+ (_5CH).";',
    ]
    blocks = [m.text() for m in dbc_messages(tables)]
    return HEADER + "\n" + "\n".join(blocks) + "\n" + "\n".join(comments) + "\n" + "\n".join(_choices()) + "\n"


if __name__ == "__main__":
    sys.stdout.write(dbc_text())

"""CAN frames of the Hubo protocol: the frame type, the ID map and the decode error.

Classic CAN, standard 11-bit IDs. The driver (master) sends on the ``TX`` IDs;
boards answer on the ``RX`` IDs, which are offsets from the board number
(BNO) or the sensor board number (SBNO = BNO - 0x2F).
"""

from __future__ import annotations

from dataclasses import dataclass

#: TX: board command, byte0 = BNO, byte1 = command code.
CMD_ID = 0x01
#: TX: sensor request, byte0 = SBNO, byte1 = request code.
SENSOR_REQUEST_ID = 0x02
#: TX: position reference, + BNO.
REF_BASE = 0x10
#: RX: F/T data, + SBNO.
FT_BASE = 0x40
#: RX: foot tilt / IMU data, + SBNO.
IMU_BASE = 0x50
#: RX: encoder reply, + BNO (0x6E is the power board's reply).
ENC_BASE = 0x60
#: RX: status, + BNO.
STATUS_BASE = 0x150
#: RX: board info, + BNO (+ 0x80 for sensor boards, BNO >= 0x30).
INFO_BASE = 0x190
#: RX: current and parameter replies, + BNO.
CURRENT_BASE = 0x1C0

#: SocketCAN error class of a bus-off error frame (``CAN_ERR_BUSOFF`` in linux/can/error.h).
CAN_ERR_BUSOFF = 0x040

#: Board numbers from here up are sensor boards (their info reply is shifted by 0x80).
SENSOR_BOARD_MIN_BNO = 0x30
MAX_ID = 0x7FF
MAX_DLC = 8


class FrameError(ValueError):
    """A frame that does not fit the protocol; the message names the CAN id and the board."""


@dataclass(frozen=True)
class Frame:
    """One classic CAN data frame.

    Attributes:
        can_id: 11-bit arbitration id.
        data: payload, 0 to 8 bytes (DLC = ``len(data)``).
    """

    can_id: int
    data: bytes

    def __post_init__(self) -> None:
        if not 0 <= self.can_id <= MAX_ID:
            raise FrameError(f"CAN id 0x{self.can_id:X} is not an 11-bit standard id")
        if len(self.data) > MAX_DLC:
            raise FrameError(f"CAN id 0x{self.can_id:03X}: {len(self.data)} data bytes exceed 8")

    @property
    def dlc(self) -> int:
        """Data length code (number of data bytes)."""
        return len(self.data)

    def __str__(self) -> str:
        return f"0x{self.can_id:03X} [{self.dlc}] {self.data.hex(' ')}"


def info_id(bno: int) -> int:
    """CAN id of the board-info reply of board ``bno``."""
    return INFO_BASE + bno + (0x80 if bno >= SENSOR_BOARD_MIN_BNO else 0)


def expect_dlc(frame: Frame, dlc: int, what: str) -> None:
    """Raise :class:`FrameError` unless ``frame`` carries exactly ``dlc`` bytes.

    ``what`` names the message and board, e.g. ``"encoder reply from JMC3"``.
    """
    if frame.dlc != dlc:
        raise FrameError(f"{what} (CAN id 0x{frame.can_id:03X}): DLC {frame.dlc}, expected {dlc}")


def expect_min_dlc(frame: Frame, dlc: int, what: str) -> None:
    """Raise :class:`FrameError` if ``frame`` carries fewer than ``dlc`` bytes."""
    if frame.dlc < dlc:
        raise FrameError(f"{what} (CAN id 0x{frame.can_id:03X}): DLC {frame.dlc}, needs at least {dlc}")

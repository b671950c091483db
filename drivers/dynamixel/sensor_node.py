"""Bus sensor nodes: ankle force/torque and pelvis IMU readable like servos.

Mini-Hubo walks with ankle F/T sensors and a pelvis IMU. Rather than a second
bus, each sensor sits behind a small microcontroller node on the same
Dynamixel bus (ids 100/101 for the left/right F/T, 102 for the IMU by
default). A node answers PING, READ, WRITE, SYNC_READ and BULK_READ in
either protocol, with an RX-style header so generic tools identify it:

=======  ====  ====================  ==========================================
address  size  register              notes
=======  ====  ====================  ==========================================
0        2     model_number (R)      0xF710 F/T node, 0xF720 IMU node
2        1     firmware_version (R)  1
3        1     id                    default 100 (F/T) / 102 (IMU)
4        1     baud_rate             X-series codes (3 = 1 Mbps)
5        1     return_delay_time     unit 2 µs, default 0
16       1     status_return_level   0 ping, 1 +read, 2 all (default)
36…      2×n   data (R)              int16 little-endian, saturating
=======  ====  ====================  ==========================================

F/T data (12 bytes from 36): fx fy fz [0.01 N], mx my mz [0.1 mN·m] — the
ground reaction on the foot at the sensor origin, in the foot frame, as the
``ft.<S>.*`` state variables define it. IMU data (20 bytes from 36): qw qx qy
qz [1/16384], wx wy wz [0.001 rad/s], ax ay az [0.01 m/s²]. Two F/T nodes share
address and length, so protocol 2.0 reads both with one SYNC_READ and all
three with one BULK_READ.
"""

from __future__ import annotations

import numpy as np

from .control_table import ControlTable, Register
from .models import RETURN_DELAY_UNIT

#: First data address of every node.
DATA_ADDRESS = 36
FT_MODEL_NUMBER = 0xF710
IMU_MODEL_NUMBER = 0xF720
FT_FIELDS = ("fx", "fy", "fz", "mx", "my", "mz")
IMU_FIELDS = ("qw", "qx", "qy", "qz", "wx", "wy", "wz", "ax", "ay", "az")
_FT_SCALES = (0.01, 0.01, 0.01, 1e-4, 1e-4, 1e-4)
_IMU_SCALES = (1 / 16384,) * 4 + (1e-3,) * 3 + (0.01,) * 3
_BAUD = {0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000, 6: 4_000_000, 7: 4_500_000}


def _node_table(model: str, number: int, default_id: int, fields, scales, units) -> ControlTable:
    header = (
        Register("model_number", 0, 2, "R", number),
        Register("firmware_version", 2, 1, "R", 1),
        Register("id", 3, 1, "RW", default_id, maximum=252, eeprom=True),
        Register("baud_rate", 4, 1, "RW", 3, maximum=7, eeprom=True),
        Register("return_delay_time", 5, 1, "RW", 0, scale=RETURN_DELAY_UNIT, unit="s", maximum=254, eeprom=True),
        Register("status_return_level", 16, 1, "RW", 2, maximum=2, eeprom=True),
    )
    data = tuple(
        Register(name, DATA_ADDRESS + 2 * k, 2, "R", 0, scale=s, unit=u, encoding="signed")
        for k, (name, s, u) in enumerate(zip(fields, scales, units))
    )
    return ControlTable(model, number, header + data, protocols=(1, 2), baud_rates=_BAUD, bulk_read=True)


FT_NODE = _node_table("conductor-ft-node", FT_MODEL_NUMBER, 100, FT_FIELDS, _FT_SCALES, ("N",) * 3 + ("N*m",) * 3)
IMU_NODE = _node_table(
    "conductor-imu-node", IMU_MODEL_NUMBER, 102, IMU_FIELDS, _IMU_SCALES, ("1",) * 4 + ("rad/s",) * 3 + ("m/s^2",) * 3
)
#: Sensor node tables by kind (``"ft"``, ``"imu"``).
NODE_TABLES: dict[str, ControlTable] = {"ft": FT_NODE, "imu": IMU_NODE}


class NodeData:
    """Vectorized conversion of a node's data block between SI and bytes.

    Args:
        table: :data:`FT_NODE` or :data:`IMU_NODE`.
    """

    def __init__(self, table: ControlTable):
        regs = [r for r in table.registers if r.address >= DATA_ADDRESS]
        self.fields = tuple(r.name for r in regs)
        self.scales = np.array([r.scale for r in regs])
        #: Bytes of the data block.
        self.size = 2 * len(regs)

    def encode(self, values: np.ndarray) -> bytes:
        """Data block bytes of SI ``values`` (saturated to int16)."""
        raw = np.clip(np.rint(np.asarray(values, dtype=float) / self.scales), -32768, 32767)
        return raw.astype("<i2").tobytes()

    def decode(self, data: bytes | bytearray | memoryview) -> np.ndarray:
        """SI values of a data block."""
        return np.frombuffer(data, dtype="<i2", count=len(self.fields)) * self.scales


FT_DATA = NodeData(FT_NODE)
IMU_DATA = NodeData(IMU_NODE)

"""Emulated bus sensor nodes: the ankle F/T and pelvis IMU nodes of :mod:`..sensor_node`, read like servos.

A node is an :class:`~.device.EmulatedDevice` (header registers, id, baud,
return delay, status return level) whose data block the chain fills from the
backend's F/T or IMU reading before each read.
"""

from __future__ import annotations

import numpy as np

from ..control_table import ControlTable
from ..sensor_node import DATA_ADDRESS, NodeData
from .device import EmulatedDevice


class EmulatedSensorNode(EmulatedDevice):
    """A sensor node whose data block the backend fills (see :mod:`..sensor_node`).

    Args:
        kind: ``"ft"`` or ``"imu"``.
    """

    def __init__(self, table: ControlTable, kind: str, device_id: int, protocol: int, baud: float, return_delay: float):
        super().__init__(table, device_id, protocol, baud, return_delay)
        self.kind = kind
        self.codec = NodeData(table)
        #: Latest SI reading, set by the emulator before reads.
        self.values = np.zeros(len(self.codec.fields))

    def refresh(self, address: int, size: int) -> None:
        """Encode :attr:`values` into the data block."""
        if address + size > DATA_ADDRESS:
            self.memory[DATA_ADDRESS : DATA_ADDRESS + self.codec.size] = self.codec.encode(self.values)

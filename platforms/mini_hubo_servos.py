"""Mini-Hubo's Dynamixel servo table: id, direction and zero offset per joint.

Ids, directions and zero angles are those of the Mini-Hubo joint file in
mini-hubo-ach (servo angle in degrees of the RX-28's 300° scale at joint zero;
its neck joint ``NK`` is ``NKY`` here). Two build variants:

- ``"rx28"``: RX-28 servos, protocol 1.0 (the robot as built);
- ``"xm430"``: XM430-W350 servos, protocol 2.0, same ids and directions, the
  zero angles carried over with the scales' centers aligned (RX 150° = X 180°).

Sensor nodes (see ``conductor_drivers.dynamixel.sensor_node``): ankle F/T at
ids 100/101, pelvis IMU at 102. Use as ``hardware={"dynamixel": DYNAMIXEL}``.
Joint angles beyond a servo's travel are unreachable: the driver narrows the
joint limits to it (the RX-28 covers 300°).
"""

from __future__ import annotations

from conductor_platforms.dynamixel_tables import DynamixelHardware, SensorNodeSpec, ServoSpec, ServoTable

#: (joint, id, zero angle on the RX-28 scale [deg], direction), from mini-hubo-ach.
JOINTS = (
    ("RAR", 1, 150.0, -1), ("RAP", 2, 145.8, 1), ("RKN", 3, 49.8, 1), ("RHP", 4, 145.6, -1),
    ("RHR", 5, 143.8, 1), ("RHY", 6, 147.1, -1), ("LHY", 7, 149.7, -1), ("LHR", 8, 147.7, 1),
    ("LHP", 9, 150.9, 1), ("LKN", 10, 245.2, -1), ("LAP", 11, 142.1, 1), ("LAR", 12, 150.0, -1),
    ("WST", 13, 165.2, -1), ("REB", 14, 94.3, -1), ("RSY", 15, 136.2, 1), ("RSR", 16, 87.9, 1),
    ("RSP", 17, 126.3, 1), ("LSP", 18, 170.8, -1), ("LSR", 19, 210.1, -1), ("LSY", 20, 191.0, 1),
    ("LEB", 21, 131.1, 1), ("NKY", 22, 150.0, 1),
)

SENSOR_NODES = (
    SensorNodeSpec(100, "ft", "lfoot"),
    SensorNodeSpec(101, "ft", "rfoot"),
    SensorNodeSpec(102, "imu", "pelvis"),
)


def _rx28(degrees: float) -> int:
    return round(degrees * 1024 / 300)


def _x_series(degrees: float) -> int:
    return round(2048 + (degrees - 150.0) * 4096 / 360)


RX28_TABLE = ServoTable(
    protocol=1,
    servos=tuple(ServoSpec(j, i, d, _rx28(z), "RX-28") for j, i, z, d in JOINTS),
    sensor_nodes=SENSOR_NODES,
)
XM430_TABLE = ServoTable(
    protocol=2,
    servos=tuple(ServoSpec(j, i, d, _x_series(z), "XM430-W350") for j, i, z, d in JOINTS),
    sensor_nodes=SENSOR_NODES,
)

#: ``Platform.hardware["dynamixel"]`` of Mini-Hubo.
DYNAMIXEL = DynamixelHardware({"rx28": RX28_TABLE, "xm430": XM430_TABLE})

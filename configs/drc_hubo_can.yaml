# drc_hubo on its CAN motor boards (full-size tier). Against the emulated boards, first start
#   conductor emulate hubo-can --config configs/drc_hubo_can.yaml --interface remote --ports 54701,54702 --physics mujoco
# then
#   conductor run configs/drc_hubo_can.yaml scripts/walk.py
# On the robot: interface socketcan, channels [can0, can1], loop.clock wall.
# Polling rates keep each bus at or below 60 % load at 200 Hz (measured: driver metrics and bench/can.py):
# F/T and IMU at 100 Hz, upper-body encoders at 100 Hz, one status per bus every 4 cycles.
platform: drc_hubo
driver:
  name: hubo_can
  options:
    interface: remote
    channels: ["ws://127.0.0.1:54701/", "ws://127.0.0.1:54702/"]
    ft_divider: 2
    imu_divider: 2
    encoder_divider: [1, 2]
    status_divider: 4
    current_divider: 100
loop:
  rate: 200
  clock: lockstep
safety:
  ramp_time: 0.5
  safe_mode: hold
record:
  parquet: true
  rerun: true
world:
  terrain:
    kind: flat

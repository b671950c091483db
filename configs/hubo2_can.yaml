# hubo2 on its CAN motor boards (full-size tier). Against the emulated boards, first start
#   conductor emulate hubo-can --config configs/hubo2_can.yaml --interface remote --ports 54711,54712 --physics mujoco
# then
#   conductor run configs/hubo2_can.yaml scripts/walk.py
# On the robot: interface socketcan, channels [can0, can1], loop.clock wall.
# The poll schedule keeps every 200 Hz cycle of each bus within 60 % of its bit times with worst-case stuffing
# (docs/full-size-tier.md, "Frame budget"): encoders, F/T and IMU at 100 Hz, staggered; one board's status
# per bus every cycle, so JAM, BIG or a controller that switched itself off shows within 9 cycles (45 ms);
# currents where a cycle has room, each board at most every 20 cycles.
platform: hubo2
driver:
  name: hubo_can
  options:
    interface: remote
    channels: ["ws://127.0.0.1:54711/", "ws://127.0.0.1:54712/"]
    ft_divider: 2
    imu_divider: 2
    encoder_divider: [2, 2]
    status_divider: 1
    current_divider: 20
    bus_budget: 0.6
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

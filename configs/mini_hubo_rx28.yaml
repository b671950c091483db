# mini_hubo on its Dynamixel RX-28 servos (mini tier): protocol 1.0, 1 Mbps, return delay 0.
# Only the driver section differs from configs/mini_hubo_mujoco.yaml, plus the rate: one
# tick's bus traffic (22 READs, a BULK_READ of the ankle F/T and pelvis IMU nodes, one
# SYNC_WRITE) is ≈5.9 ms of wire time; 50 Hz, the thesis's Mini-Hubo rate, in real time.
# Through a USB-serial adapter each READ also waits for its latency timer: set it to 1 ms
# (echo 1 > /sys/bus/usb-serial/devices/ttyUSB0/latency_timer); even then an FT232R holds
# about 22 Hz with 22 READs (docs/performance.md, "USB-serial adapter"), so on the robot
# lower loop.rate or use an FT232H.
#   Robot:    conductor run configs/mini_hubo_rx28.yaml scripts/stand.py
#   Emulated: conductor emulate dynamixel --config configs/mini_hubo_rx28.yaml --physics mujoco
#             then add --set driver.options.port=/dev/pts/N (the path it prints)
platform: mini_hubo
driver:
  name: dynamixel
  options:
    port: /dev/ttyUSB0
    variant: rx28
    baud: 1000000
    return_delay_us: 0
    retries: 2
    latency_ms: 20
    calibration: ""
loop:
  rate: 50
  clock: wall
safety:
  ramp_time: 0.5
  safe_mode: hold
record:
  parquet: true
  rerun: true
world:
  terrain:
    kind: flat

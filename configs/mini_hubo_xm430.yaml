# mini_hubo on its Dynamixel XM430-W350 servos (mini tier, X-series build): protocol 2.0, 1 Mbps, return delay 0.
# Only the driver section differs from configs/mini_hubo_mujoco.yaml, plus the rate: one
# tick's bus traffic (one SYNC_READ of 22 servos, a BULK_READ of the ankle F/T and pelvis IMU nodes, one
# SYNC_WRITE) is ≈7.2 ms of wire time. Through a USB-serial adapter the replies also wait for its latency
# timer: at 1 ms an FT232R allows about 91 Hz, an FT232H 111 Hz, the 16 ms default 24 Hz
# (docs/performance.md): on an FT232R lower loop.rate, or use an FT232H.
#   Robot:    conductor run configs/mini_hubo_xm430.yaml scripts/stand.py
#   Emulated: conductor emulate dynamixel --config configs/mini_hubo_xm430.yaml --physics mujoco
#             then add --set driver.options.port=/dev/pts/N (the path it prints)
platform: mini_hubo
driver:
  name: dynamixel
  options:
    port: /dev/ttyUSB0
    variant: xm430
    baud: 1000000
    return_delay_us: 0
    retries: 2
    latency_ms: 5
    calibration: ""
loop:
  rate: 100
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

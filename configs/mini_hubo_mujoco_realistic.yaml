# mini_hubo in mujoco with the real robot's imperfections (docs/balance.md): RX-28 servo compliance,
# self-collision, noisy and late sensors, seeded random pushes. Today's stabilizer is tuned for the
# ideal servos of mini_hubo_mujoco.yaml; this is the world the chapter-5 controllers are measured in.
# Run: conductor run configs/mini_hubo_mujoco_realistic.yaml scripts/walk.py
platform: mini_hubo
driver:
  name: mujoco
  options:
    physics_rate: 1000
    sensors:
      seed: 0
      imu: {tilt: {noise_std: 0.002}, gyro: {noise_std: 0.01}, accel: {noise_std: 0.05}, latency_ticks: 1}
      ft: {force: {noise_std: 0.2}, torque: {noise_std: 0.005}}
      encoders: {position: {resolution: 0.00511}, latency_ticks: 1}  # the RX-28's 300/1024 deg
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
  self_collision: true
  actuators: {model: realistic, variant: rx28}
  random_pushes: {count: 3, start: 4.0, interval: 4.0, jitter: 0.5, min_speed: 0.05, max_speed: 0.15,
                  directions: [0, 90, 180, 270], seed: 0}

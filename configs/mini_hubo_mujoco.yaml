# mini_hubo in mujoco (virtual tier). Run: conductor run configs/mini_hubo_mujoco.yaml scripts/walk.py
platform: mini_hubo
driver:
  name: mujoco
  options:
    physics_rate: 1000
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

# hubo2 in pybullet (virtual tier). Run: conductor run configs/hubo2_pybullet.yaml scripts/walk.py
platform: hubo2
driver:
  name: pybullet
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

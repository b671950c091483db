# hubo2 in mujoco with a peg in the right hand and a square hole ahead (thesis §6.7). Run:
#   conductor run configs/hubo2_peg.yaml scripts/peg_in_hole.py
# The boxes are conductor_algorithms.hole.Hole().boxes() (script.hole's defaults): four walls and the
# bottom of a 40 mm square opening whose rim is 0.62 m up; bench/posture.py moves both together per seed.
platform: hubo2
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
  self_collision: false  # the wrist F/T would carry the forearm-hand contact (arm_ik.require_no_self_collision)
  peg:
    hand: right
    length: 0.15
    radius: 0.012
    grip: 0.1
  terrain:
    kind: boxes
    boxes:
      - {x: 0.27, y: -0.2, length: 0.04, width: 0.12, height: 0.62}
      - {x: 0.19, y: -0.2, length: 0.04, width: 0.12, height: 0.62}
      - {x: 0.23, y: -0.16, length: 0.04, width: 0.04, height: 0.62}
      - {x: 0.23, y: -0.24, length: 0.04, width: 0.04, height: 0.62}
      - {x: 0.23, y: -0.2, length: 0.04, width: 0.04, height: 0.54}

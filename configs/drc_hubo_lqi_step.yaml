# The §5.1 step-response experiment (thesis Fig. 5.2): DRC-Hubo standing in MuJoCo, the LQI balance
# alone (the stabilizer only solves the legs: its own loops off), a 10 mm forward step of the ZMP
# reference at 5.0 s (after the 0.5 s safety ramp and the start-up sway, which fades by 4 s), 7.1 s to settle.
# Run: conductor run configs/drc_hubo_lqi_step.yaml scripts/walk.py   (docs/balance.md, LQI balance)
platform: drc_hubo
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
  rerun: false
world:
  terrain:
    kind: flat
script:
  steps: 0
  stand_after: 10.0
  balance: {dcm_gain: 0.0, ankle_gain: 0.0, force_gain: 0.0, com_gain: 0.0, placement: 0.0}
  controllers:
    lqi: {enabled: true, step_time: 5.0, step: [0.01, 0.0]}

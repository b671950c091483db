# Mini-Hubo on RX-28 servos (issue 9 item 4, docs/balance.md): 20 steps in the realistic world (RX-28
# servos, self-collision, noisy and late sensors, three seeded random pushes of 0.05-0.15 m/s), today's
# stabilizer alone and with the lower-body compliance, 20 seeds each. Success: no fall, completed, and
# as many F/T touchdowns as planned steps.
#
#   conductor campaign configs/campaigns/compliance_rx28.yaml
config: ../mini_hubo_mujoco_realistic.yaml
script: ../../scripts/walk.py
set:
  - script.steps=20
  - record.rerun=false
grid:
  script.controllers.compliance.landing.enabled: [false, true]
seeds: 20
seed: 28
seed_paths: [world.random_pushes.seed, driver.options.sensors.seed]
success:
  - {figure: script.fell, equals: false}
  - {figure: script.completed, equals: true}
  - {figure: script.truth_touchdowns, equals: 21}   # 20 steps and the closing one
plot:
  x: script.controllers.compliance.landing.enabled

# Largest survived sideways push on drc_hubo standing, today's stabilizer alone against it with the
# LQI balance (§5.1) on: success rate against the push's CoM velocity change, 20 draws of the push time
# in the first 0.5 s after the settle (paired: the same draws with and without). docs/balance.md.
#
#   conductor campaign configs/campaigns/ch5_lqi_push_stand_drc_hubo.yaml
config: ../drc_hubo_mujoco.yaml
script: ../../scripts/walk.py
set:
  - script.steps=0
  - script.stand_after=2.0
  - record.rerun=false
  - "world.pushes=[{time: 2.1, velocity_change: [0.0, 0.0, 0.0], duration: 0.1}]"
grid:
  script.controllers.lqi.enabled: [false, true]
  world.pushes[0].velocity_change[1]: [0.3, 0.45, 0.6, 0.75, 0.9]
random:
  world.pushes[0].time: {uniform: [2.1, 2.6], decimals: 3}
draws: 20
seed: 9
success:
  - {figure: script.survived, equals: true}
plot:
  x: world.pushes[0].velocity_change[1]
  lines: [script.controllers.lqi.enabled]

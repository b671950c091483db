# Largest survived sideways push on mini_hubo walking 4 steps, today's stabilizer alone and with the
# chapter-5 controllers of this branch (LQI balance §5.1, the plan's ZMP adjustment §5.2): success rate
# against the push's CoM velocity change, 20 draws of the push time within the second step's single
# support (paired draws). docs/balance.md.
#
#   conductor campaign configs/campaigns/ch5_lqi_push_walk_mini_hubo.yaml
config: ../mini_hubo_mujoco.yaml
script: ../../scripts/walk.py
set:
  - script.steps=4
  - record.rerun=false
  - "world.pushes=[{time: 3.06, velocity_change: [0.0, 0.0, 0.0], duration: 0.1}]"
grid:
  script.controllers.lqi.enabled: [false, true]
  script.controllers.zmp_adjust.enabled: [false, true]
  world.pushes[0].velocity_change[1]: [0.2, 0.275, 0.35, 0.45, 0.55]
random:
  world.pushes[0].time: {uniform: [3.06, 3.586], decimals: 3}
draws: 20
seed: 9
success:
  - {figure: script.survived, equals: true}
plot:
  x: world.pushes[0].velocity_change[1]
  lines: [script.controllers.lqi.enabled, script.controllers.zmp_adjust.enabled]

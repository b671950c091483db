# Robustness table (issue 9 item 4) for the lower-body compliance (docs/balance.md, chapter 5): the
# success rate of a 4-step drc_hubo walk in MuJoCo pushed once (forward, left, back or right) in the second step's
# single support (jitter spreads the push over it), against the largest push speed, with today's
# stabilizer alone and with the compliance on. 20 seeds per point (the lead runs it on a quiet machine):
#
#   conductor campaign configs/campaigns/compliance_walk_push_drc_hubo.yaml
config: ../drc_hubo_mujoco.yaml
script: ../../scripts/walk.py
set:
  - script.steps=4
  - world.random_pushes.count=1
  - world.random_pushes.start=3.94
  - world.random_pushes.jitter=0.22
  - world.random_pushes.min_speed=0.15
  - world.random_pushes.directions=[0, 90, 180, 270]
grid:
  script.controllers.compliance.landing.enabled: [false, true]
  world.random_pushes.max_speed: [0.2, 0.3, 0.4, 0.5, 0.6]
seeds: 20
seed: 9
seed_paths: [world.random_pushes.seed]
success:
  - {figure: script.fell, equals: false}
  - {figure: script.completed, equals: true}
plot:
  x: world.random_pushes.max_speed
  lines: [script.controllers.compliance.landing.enabled]

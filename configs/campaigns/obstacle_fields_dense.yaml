# Denser fields, to find where camera obstacle avoidance breaks: six boxes instead of four, with less room
# between them than the 0.25 m of the acceptance fields (obstacle_fields.yaml), Mini-Hubo in MuJoCo.
# Mini-Hubo's walking frame needs 2 x 0.114 m between two boxes to pass between them; closer boxes must be
# walked around. Measured so far: 0.15 m 10/10, 0.2 m 3/3 of seeds 0-2 (docs/vision.md).
#
#   conductor campaign configs/campaigns/obstacle_fields_dense.yaml
config: ../mini_hubo_mujoco.yaml
script: ../../scripts/avoid_obstacles.py
set:
  - world.terrain.kind=field
  - world.terrain.field.count=6
grid:
  world.terrain.field.gap: [0.2, 0.15]
  world.terrain.field.seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
seed: 47
timeout_s: 1800
success:
  - {figure: script.success, equals: true}
plot:
  x: world.terrain.field.seed
  lines: [world.terrain.field.gap]

# Thesis section 4.6 (Fig. 4.17-4.18): Mini-Hubo walks to the goal around coloured boxes it sees with
# its head camera, in ten seeded obstacle fields, in MuJoCo and in PyBullet. Success: the goal reached
# within script.goal_tolerance on simulator truth, no sole touching a box, no fall. docs/vision.md.
#
#   conductor campaign configs/campaigns/obstacle_fields.yaml
config: ../mini_hubo_mujoco.yaml
script: ../../scripts/avoid_obstacles.py
set:
  - world.terrain.kind=field
grid:
  driver.name: [mujoco, pybullet]
  world.terrain.field.seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
seed: 46
timeout_s: 1800
success:
  - {figure: script.success, equals: true}
plot:
  x: world.terrain.field.seed
  lines: [driver.name]

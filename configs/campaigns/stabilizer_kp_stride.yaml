# Success rate of a 6-step Mini-Hubo walk in MuJoCo against servo stiffness and stride, with and
# without the stabilizer: the shape of the chapter 5 robustness tables ("largest survived push vs
# magnitude, with and without a controller") over parameters that exist today. docs/campaigns.md.
#
#   conductor campaign configs/campaigns/stabilizer_kp_stride.yaml
config: ../mini_hubo_mujoco.yaml
script: ../../scripts/walk.py
set:
  - script.steps=6
grid:
  script.stabilize: [true, false]
  driver.options.kp_scale: [0.5, 1.0, 2.0, 4.0]
  script.stride: [0.03, 0.044, 0.06]
seed: 1
success:
  - {figure: script.fell, equals: false}
  - {figure: script.completed, equals: true}
plot:
  x: driver.options.kp_scale
  lines: [script.stabilize]

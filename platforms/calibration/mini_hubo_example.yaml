# Calibration of one Mini-Hubo (RX-28 build): zero trims in raw servo units
# (0.29 deg each) added to the zero offsets of platforms/mini_hubo_servos.py.
# This file describes the example robot the tests emulate (emulator option
# --calibration); measure and replace the values for a real robot.
platform: mini_hubo
variant: rx28
zero_trim:
  LHP: 3
  RHP: -2
  LKN: 4
  RAP: -3
  WST: 1

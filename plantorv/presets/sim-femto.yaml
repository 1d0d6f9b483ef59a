# The simulator camera (plantorv.sim.rig.default_rig()): the femto-mega calibration placed 0.85 m from the
# workspace centre, 50 deg above the table. Generated from the code; tests check they agree.
# plantorv rig file: p_color = R p_depth + t; T_base_camera maps camera into base.
name: sim-femto
color:
  width: 1920
  height: 1080
  fx: 1120.491
  fy: 1120.242
  cx: 963.202
  cy: 530.272
  distortion_model: plumb_bob
  distortion: [0.0767264, -0.104236, 0.000112286, -6.58385e-05, 0.0419684]
depth:
  width: 640
  height: 576
  fx: 504.676
  fy: 504.768
  cx: 324.94
  cy: 339.187
  distortion_model: rational_polynomial
  distortion: [20.449, 9.65474, 5.12616e-05, -8.77438e-06, 0.311488, 20.7575, 16.556,
    2.11015]
  unit_m: 0.001
depth_to_color:
  rotation:
  - [0.9999881201910796, -0.004454355483464657, 0.0019794428353652033]
  - [0.004223926346204427, 0.9945502406045772, 0.10417282447740114]
  - [-0.002432678140114383, -0.10416322590340828, 0.9945572404072387]
  translation_m: [-0.0326072, -0.000835282, 0.00199768]
T_base_camera:
  rotation:
  - [-0.2079116908177594, 0.7493045340922927, -0.6287411581963064]
  - [0.9781476007338056, 0.15926959541041566, -0.13364305876663438]
  - [0.0, -0.6427876096865394, -0.7660444431189781]
  translation_m: [0.8344299844668603, 0.11359659995163919, 0.6511377766511313]

# Orbbec Femto Mega, factory calibration as used by the paper's reference implementation:
# colour 1920x1080, depth NFOV unbinned 640x576 (see shared perception-and-evaluation notes, section 2).
name: femto-mega
color:
  width: 1920
  height: 1080
  # The factory colour intrinsics are given at 640x360; scaled x3 with c' = (c + 0.5) * 3 - 0.5.
  fx: 1120.491
  fy: 1120.242
  cx: 963.202
  cy: 530.272
  distortion_model: plumb_bob
  distortion: [0.0767264, -0.104236, 0.000112286, -6.58385e-05, 0.0419684]   # k1 k2 p1 p2 k3
depth:
  width: 640
  height: 576
  fx: 504.676
  fy: 504.768
  cx: 324.94
  cy: 339.187
  distortion_model: rational_polynomial
  # OpenCV order k1 k2 p1 p2 k3 k4 k5 k6 (the factory table lists k1..k6 then p1 p2).
  distortion: [20.449, 9.65474, 5.12616e-05, -8.77438e-06, 0.311488, 20.7575, 16.556, 2.11015]
  unit_m: 0.001
depth_to_color:
  # The factory R[0][0] reads 0.994558, which makes the first row and column norm 0.99457 and det(R)
  # 0.99457 (X scaled by ~0.5 %): a transcription slip. It is replaced by sqrt(1 - R01^2 - R02^2)
  # = 0.9999881, which leaves |R^T R - I| at 1e-6; the loader then snaps R to the nearest rotation (SVD).
  rotation:
    - [0.9999881, -0.00445435, 0.00197944]
    - [0.00422393, 0.99455, 0.104173]
    - [-0.00243268, -0.104163, 0.994557]
  translation_m: [-0.0326072, -0.000835282, 0.00199768]   # factory values are in mm

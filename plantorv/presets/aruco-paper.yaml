# The paper's ArUco reference set-up (reference implementation's aruco/config.yaml, generation 2):
# DICT_6X6_250 markers of 9.5 cm, world frame on marker 1, robot base on marker 2, one marker per object.
# Marker 3 (end effector) is configured there but never detected; object 30 stands for the end effector.
dictionary: DICT_6X6_250
marker_side_m: 0.095
world_id: 1
base_id: 2
base_name: robot base
base_is_object: true      # the paper matches "robot base" for recall but leaves it out of the pixel error
objects:
  4: Wide and large blue Lego block
  5: Small blue Lego block
  6: Yellow Lego block
  7: Wide red Lego Block with 4 studs
  8: Green Lego block
  9: 2x2 Blue and red Lego block
  10: Tall red Lego block
  11: White and red box
  12: Blue and white small box
  13: Big Black Bottle
  14: Big White bottle
  15: Metallic Wrench
  16: Orange Lego block
  17: Orange small box
  18: White and green box
  19: Blue meter
  20: Black wallet
  21: Voltimeter
  22: Calculator
  23: Blackberry purple and white box
  24: Ice tea peach white and orange box
  25: Passion fruit white purple yellow box
  26: Raspberry pink white box
  27: Green cup
  28: White ping-pong
  29: Orange ping-pong
  30: End-effector with grappler
# Tag normalisation of the paper's evaluation (matching.py, newest version).
tags:
  aliases:
    robotic arm: robot base
    full robotic arm: robot base
    partial robotic arm: robot base
  ignored: [unknown object]
  localization_excluded: [robot base]

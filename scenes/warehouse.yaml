# A ROS map_server map (antlink reads it: docs/scene-format.md, "ROS maps").
image: warehouse.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
mode: trinary
# antlink's extra keys (map_server ignores them)
name: warehouse
description: >-
  A 6 m x 5 m room from a ROS map_server occupancy grid (120 x 100 cells of 5 cm):
  three shelves, a slanted wall, a round pillar and an unknown corner (treated as an
  obstacle); the robot has a 0.1 m radius.
start: [0.4, 0.4]
target: [5.6, 3.0]
radius: 0.1

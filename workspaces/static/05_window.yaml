# Static benchmark workspace 5: a wall with a window between the robot and the far side. Units: m, rad, s.
name: static_05_window
description: a wall with a window between the robot and the far side
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: wall_left
  type: box
  size: [0.03, 0.5, 0.9]
  pose:
    xyz: [0.45, 0.45, 0.45]
    rpy: [0.0, 0.0, 0.0]
- name: wall_right
  type: box
  size: [0.03, 0.5, 0.9]
  pose:
    xyz: [0.45, -0.45, 0.45]
    rpy: [0.0, 0.0, 0.0]
- name: wall_bottom
  type: box
  size: [0.03, 0.4, 0.25]
  pose:
    xyz: [0.45, 0.0, 0.125]
    rpy: [0.0, 0.0, 0.0]
- name: wall_top
  type: box
  size: [0.03, 0.4, 0.2]
  pose:
    xyz: [0.45, 0.0, 0.8]
    rpy: [0.0, 0.0, 0.0]
task:
  start: [1.662, -0.979, -2.43, -3.046, 0.948, 2.67]
  goal: [-1.648, -1.902, 0.172, 2.952, 2.243, -1.593]
planning: {time_limit_s: 5.0, seed: 0}

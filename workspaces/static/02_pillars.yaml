# Static benchmark workspace 2: three vertical pillars around the robot. Units: m, rad, s.
name: static_02_pillars
description: three vertical pillars around the robot
robot: {model: ur5}
obstacles:
- name: workstation
  type: box
  size: [1.8, 1.6, 0.04]
  pose:
    xyz: [0.3, 0.0, -0.02]
    rpy: [0.0, 0.0, 0.0]
- name: pillar_1
  type: cylinder
  size: [0.05, 1.0]
  pose:
    xyz: [0.45, 0.35, 0.5]
    rpy: [0.0, 0.0, 0.0]
- name: pillar_2
  type: cylinder
  size: [0.05, 1.0]
  pose:
    xyz: [0.5, -0.3, 0.5]
    rpy: [0.0, 0.0, 0.0]
- name: pillar_3
  type: cylinder
  size: [0.05, 1.0]
  pose:
    xyz: [-0.35, 0.4, 0.5]
    rpy: [0.0, 0.0, 0.0]
task:
  start: [2.569, -0.072, -2.319, 2.908, -3.047, -2.156]
  goal: [1.972, -2.872, 1.116, 3.066, -2.605, 1.547]
planning: {time_limit_s: 5.0, seed: 0}

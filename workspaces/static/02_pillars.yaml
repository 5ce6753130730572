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
  start: [1.97, -1.484, -2.248, 0.653, 1.199, -2.049]
  goal: [-2.777, -2.112, -1.657, -0.871, 0.392, 2.597]
planning: {time_limit_s: 5.0, seed: 0}

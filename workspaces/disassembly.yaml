# The paper's collaborative disassembly scene (Fig. 5): a UR5 on the workstation carries a
# disassembled part from one side of it to the other, above the workstation, while a person
# across the workstation works at the table (a), reaches to the tool box (b) for a screwdriver
# (motion A) or to the desktop (c) for a component (motion B). World frame: robot base at the
# origin, workstation top at z = 0, the person faces -x. Units: m, rad, s.
name: disassembly
description: UR5 and a person sharing a disassembly workstation (paper Fig. 5)
robot:
  model: ur5
  base: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
obstacles:
  - {name: workstation, type: box, size: [1.8, 1.6, 0.04], pose: {xyz: [0.55, 0.0, -0.02]}}
  - {name: table_a, type: box, size: [0.30, 0.25, 0.06], pose: {xyz: [0.68, -0.05, 0.03]}}
  - {name: toolbox_b, type: box, size: [0.25, 0.18, 0.14], pose: {xyz: [0.75, 0.35, 0.07]}}
  - {name: desktop_c, type: box, size: [0.30, 0.20, 0.30], pose: {xyz: [0.62, -0.40, 0.15]}}
human:
  shoulder: [0.95, 0.0, 0.45]
  upper_arm_length: 0.30
  forearm_length: 0.27
  upper_arm_radius: 0.05
  forearm_radius: 0.04
  safety_margin: 0.05
  motion: {synthetic: A, seed: 0, at_s: 2.0}
task:
  start: [0.431, -1.26, 1.549, -1.859, -1.571, -1.14]    # tool above (0.50, 0.35, 0.30)
  goal: [-0.791, -1.26, 1.549, -1.859, -1.571, -2.361]   # tool above (0.50, -0.35, 0.30)
planning:
  time_limit_s: 5.0
  seed: 0

# The paper's collaborative disassembly scene (Fig. 5): a UR5 on the workstation carries a
# disassembled part from beyond the desktop (c) to beside the tool box (b), above the workstation,
# while a person across it works at the table (a), reaches to the tool box for a screwdriver
# (motion A) or to the desktop for a component (motion B): both reaches cross the carry. World
# frame: workstation top at z = 0, the person faces -x, the robot base 0.2 m toward the person.
# The straight start -> goal motion passes the arm at its working pose with about 0.12 m to spare
# (0.11 m at the least over randomised placements), so every case starts on the same carry; the
# reaches cross it: reach B where the carry starts, above the desktop, reach A where it ends,
# above the tool box.
# At 3 s the reach to the tool box has begun. Units: m, rad, s.
name: disassembly
description: UR5 and a person sharing a disassembly workstation, the reaches crossing the carry (paper Fig. 5)
robot:
  model: ur5
  base: {xyz: [0.2, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
obstacles:
  - {name: workstation, type: box, size: [1.8, 1.6, 0.04], pose: {xyz: [0.55, 0.0, -0.02]}}
  - {name: table_a, type: box, size: [0.30, 0.25, 0.06], pose: {xyz: [0.68, -0.05, 0.03]}}
  - {name: toolbox_b, type: box, size: [0.25, 0.18, 0.14], pose: {xyz: [0.75, 0.35, 0.07]}}
  - {name: desktop_c, type: box, size: [0.30, 0.20, 0.30], pose: {xyz: [0.62, -0.40, 0.15]}}
human:
  shoulder: [1.11, 0.0, 0.45]
  upper_arm_length: 0.30
  forearm_length: 0.27
  upper_arm_radius: 0.05
  forearm_radius: 0.04
  safety_margin: 0.05
  motion: {synthetic: A, seed: 0, at_s: 3.0}
task:
  start: [-1.026, -1.32, 1.367, -1.618, -1.571, -2.597]    # tool at (0.60, -0.45, 0.40), above the desktop
  goal: [0.399, -1.128, 1.496, -1.938, -1.571, -1.172]     # tool at (0.75, 0.35, 0.25), above the tool box
planning:
  time_limit_s: 5.0
  seed: 0

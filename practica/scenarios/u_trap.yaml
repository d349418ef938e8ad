name: u_trap
description: >
  A U open towards the robot, the goal behind its bottom: the classic local minimum. The textbook
  field parks the robot inside the U; escaping needs memory of the stall (here: boundary following).
world: worlds/u_trap.world.xml
start: [0.0, 0.0, 0.0]
goal: [10.0, 0.0]
timeout: 90
tolerance: 0.3

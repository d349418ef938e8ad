name: mvsim_slam
description: >
  The lab's own world (MVSim's mvsim_slam: a 80 m x 50 m occupancy grid) with the robot at its
  init pose and a goal 25 m away near the southern wall.
world: ../worlds/mvsim/mvsim_tutorial/mvsim_slam.world.xml
start: [22.0, 22.0, 0.0]
goal: [46.0, 14.0]
timeout: 80
tolerance: 0.3

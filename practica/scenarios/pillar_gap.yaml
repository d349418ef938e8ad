name: pillar_gap
description: >
  Two pillars 1.4 m apart, straight ahead. The gap is narrower than the robot's comfort
  (2 x (radius + influence)), so the repulsions cancel sideways and add up backwards: a local minimum.
world: worlds/pillar_gap.world.xml
start: [0.0, 0.0, 0.0]
goal: [10.0, 0.0]
timeout: 60
tolerance: 0.3

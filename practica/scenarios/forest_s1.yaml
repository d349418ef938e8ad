name: forest_s1
description: >
  A random forest of 16 pillars (seed 1): a jittered staggered lattice with every gap at least
  1.6 m wide, so a path always exists; which gaps look comfortable depends on the seed.
world: worlds/forest.world.xml
start: [0.0, 0.0, 0.0]
goal: [16.5, 1.0]
timeout: 60
tolerance: 0.3
seed: 1

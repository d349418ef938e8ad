name: pillar_offset
description: A pillar 0.8 m off the straight line. The textbook field bends around it.
world: worlds/pillar_offset.world.xml
start: [0.0, 0.0, 0.0]
goal: [10.0, 0.0]
timeout: 40
tolerance: 0.3

name: funnel_corridor
description: >
  A funnel into a 2 m corridor, entered off-axis. Walls on both sides within the influence
  distance make an undamped field weave; the count of omega sign changes shows it.
world: worlds/funnel_corridor.world.xml
start: [0.0, 1.5, 0.0]
goal: [15.0, 0.0]
timeout: 60
tolerance: 0.3

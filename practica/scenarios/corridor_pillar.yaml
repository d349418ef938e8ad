name: corridor_pillar
description: A 4 m corridor with a pillar 0.6 m off its axis; only the wide side is passable.
world: worlds/corridor_pillar.world.xml
start: [0.0, 0.0, 0.0]
goal: [12.0, 0.0]
timeout: 60
tolerance: 0.3

name: door_centred
description: A 2.4 m door in a wall, centred on the line to the goal. The side pushes cancel.
world: worlds/door_centred.world.xml
start: [0.0, 0.0, 0.0]
goal: [10.0, 0.0]
timeout: 40
tolerance: 0.3

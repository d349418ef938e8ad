name: open_field
description: Nothing in the way. Any working controller gets here; a path ratio near 1 is expected.
world: worlds/open_field.world.xml
start: [0.0, 0.0, 0.0]
goal: [10.0, 3.0]
timeout: 40
tolerance: 0.3

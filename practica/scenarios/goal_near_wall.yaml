name: goal_near_wall
description: The goal is 0.85 m from a wall, within its influence (GNRON again, with a long obstacle).
world: worlds/goal_near_wall.world.xml
start: [0.0, 0.0, 0.0]
goal: [8.0, 0.0]
timeout: 40
tolerance: 0.3

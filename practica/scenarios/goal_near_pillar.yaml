name: goal_near_pillar
description: >
  The goal is 1.15 m from a pillar's centre, within its influence: with plain FIRAS the repulsion
  balances the attraction short of the goal (GNRON, goals non-reachable with obstacles nearby).
world: worlds/goal_near_pillar.world.xml
start: [0.0, 0.0, 0.0]
goal: [8.0, 0.0]
timeout: 40
tolerance: 0.3

"""MVSim world-file loader: ``load_world(path) -> WorldSpec``.

Modules, one job each: ``expressions`` ($f{} maths), ``substitution`` (${var}, $env{}, $(), $f{}),
``xml_tree`` (XML with source lines), ``grids`` (occupancy grids), ``includes`` (include/if/class
resolution), ``sensors``, ``bodies`` (blocks, walls), ``vehicles``, and ``loader`` (the walk).
"""

from .grids import GridMapError, load_grid
from .loader import load_world

__all__ = ["GridMapError", "load_grid", "load_world"]

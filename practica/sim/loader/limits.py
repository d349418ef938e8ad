"""Every size a world file can ask for, bounded: the numbers, and the per-load budget that counts.

World files come from anywhere (students share them, download them, write them by hand), and
MVSim's format can multiply work: includes include includes, ``<for>`` loops nest, classes are
instantiated many times, ``${var}`` values grow as they are substituted, one ``<nrays>`` value
sizes an array. A hostile or mistaken file must end quickly with a clear error, never a hang or a
MemoryError, so each of those has a limit here, in one place.

Two kinds of limits:

* **per item** (one laser's rays, one grid's cells, one file's size, one loop's iterations, one
  include chain's depth): checked where the item is read, reported at its element as
  "<what>=<value> exceeds the limit of N";
* **per load** (totals over everything a world expands to): counted by one :class:`Budget` that
  the whole load shares. Substitution, parsing and the element walk charge it as they go, so the
  work done before a refusal is bounded by the limit, whatever the shape of the file.

The limits are generous for real worlds and tight enough for hostile ones: every bundled MVSim
world stays 10x or more below each limit (most 50x; tests/test_world_bundled.py loads them all,
bench/hostile_worlds.py prints the margins) except map size (the largest bundled map, 5.2 M
cells, is a third of MAX_GRID_CELLS), and a file that hits one is refused in well under a
second (the per-load totals are sized so that reaching them takes about 0.1 to 0.4 s here).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import BinaryIO

# ---------------------------------------------------------------- per item
MAX_XML_FILE_BYTES = 2 * 1024 * 1024
"""Size of one world or included XML file (bundled largest: 20 kB)."""
MAX_XML_DEPTH = 100
"""Nesting depth of elements in one file (bundled deepest: 6, with an included file's wrapper)."""
MAX_NESTING = 200
"""Nesting depth of elements once includes are expanded (a file's depth plus its includers');
keeps the loader's recursion far from Python's limit."""
MAX_INCLUDE_DEPTH = 32
"""Length of one include chain (a file including a file including ...; bundled: 1)."""
MAX_FOR_ITERATIONS = 10_000
"""Iterations of one ``<for>`` loop (bundled largest: 25)."""
MAX_LASER_RAYS = 10_000
"""Rays of one 2D laser (bundled largest: 800; real 2D lidars have at most a few thousand)."""
MIN_TIMESTEP_S = 1e-4
"""Smallest ``simul_timestep`` and laser ``sensor_period`` (s) other than 0 (= automatic / every
step): the physics step is the smaller of the two, and 1e-12 would make one simulated second
take forever (bundled smallest: 2e-3 s)."""
MAX_GRID_CELLS = 4096 * 4096
"""Cells (pixels) of one occupancy grid (bundled largest: 2738 x 1888 = 5.2 M)."""
MAX_MAP_FILE_BYTES = 64 * 1024 * 1024
"""Size of one map file on disk (bundled largest: uma_campus.gridmap.gz, 0.8 MB)."""
MAX_YAML_FILE_BYTES = 1024 * 1024
"""Size of a ROS map YAML (a few hundred bytes in practice)."""
MAX_TEXT_LENGTH = 4_000_000
"""Characters of one substituted value or included text (bundled longest: 20 kB)."""
MAX_REPLACEMENTS = 10_000
"""``${...}`` / ``$env{}`` / ``$()`` / ``$f{}`` replacements in one text (bundled: < 100)."""
MAX_REFERENCE_LENGTH = 10_000
"""Characters between ``${`` and its closing ``}`` (a variable name with its default)."""
MAX_EXPRESSION_LENGTH = 2000
"""Characters of one ``$f{}`` expression (bundled longest: about 60)."""
MAX_EXPRESSION_TERMS = 500
"""Syntax-tree nodes of one expression."""
MAX_EXPRESSION_DEPTH = 60
"""Nesting of one expression (each operator, call or parenthesised group is a level)."""
MAX_WARNINGS = 200
"""Distinct warnings kept per load; more would bury the useful ones."""
MAX_MESSAGE_CHARS = 600
"""Length of the message of one error; quoted values are shortened to fit one line."""
MAX_INT_DIGITS = 18
"""Digits of an integer read with C's strtoll (``<for>`` bounds): beyond this it overflows."""

# ---------------------------------------------------------------- per load (Budget kinds)
ELEMENTS = "elements"
PARSED_ELEMENTS = "parsed elements"
XML_CHARS = "XML characters"
INCLUDES = "includes"
LOOP_ITERATIONS = "loop iterations"
SUBSTITUTION_WORK = "substitution work"
EXPRESSION_CHARS = "expression characters"
LASER_RAYS = "laser rays"
VEHICLES = "vehicles"
BLOCKS = "blocks"
GRID_CELLS = "grid cells"

LOAD_LIMITS: dict[str, tuple[int, str]] = {
    # kind: (limit, what is counted; the error says "more than <limit> <this>")
    ELEMENTS: (50_000, "XML elements after expanding includes, loops and classes"),
    PARSED_ELEMENTS: (50_000, "XML elements parsed (all files, all includes)"),
    XML_CHARS: (16_000_000, "characters of XML parsed (all files, all includes)"),
    INCLUDES: (2_000, "files included"),
    LOOP_ITERATIONS: (50_000, "<for> loop iterations in total (nested loops multiply)"),
    SUBSTITUTION_WORK: (
        100_000_000,
        "characters of text produced by ${...}/$f{...} substitution (a value that grows each "
        "time it is used?)",
    ),
    EXPRESSION_CHARS: (200_000, "characters of $f{} expressions evaluated"),
    LASER_RAYS: (200_000, "laser rays over all vehicles"),
    VEHICLES: (2_000, "vehicles"),
    BLOCKS: (10_000, "blocks"),
    GRID_CELLS: (2 * MAX_GRID_CELLS, "occupancy-grid cells over all maps"),
}
"""Per-load limits. Bundled worlds use at most: 2 925 elements after expansion, 539 parsed,
85 k XML characters, 26 includes, 211 loop iterations, 1.2 M characters of substitution work,
16 k characters of expressions, 2 500 laser rays, 25 vehicles, 262 blocks, 5.2 M grid cells."""


class LimitExceeded(ValueError):
    """A size or a per-load total over its limit; the loader turns it into a located error."""


@dataclass
class Budget:
    """What one ``load_world`` has used so far of each per-load limit (see LOAD_LIMITS)."""

    used: dict[str, int] = field(default_factory=dict)

    def charge(self, kind: str, amount: int = 1) -> None:
        """Count ``amount`` of ``kind``; raise LimitExceeded as soon as the total is over."""
        total = self.used.get(kind, 0) + amount
        self.used[kind] = total
        limit, what = LOAD_LIMITS[kind]
        if total > limit:
            raise LimitExceeded(f"more than {limit} {what} in this world")


def fresh_budget(budget: Budget | None) -> Budget:
    """``budget``, or a new one for a call made outside a load (tests, direct library use)."""
    return budget if budget is not None else Budget()


READ_CHUNK_BYTES = 1 << 20


def read_at_most(stream: BinaryIO, max_bytes: int) -> bytes:
    """Up to ``max_bytes + 1`` bytes of ``stream`` (one more than allowed tells "too large"),
    read in chunks so that memory follows the file's real size, not the limit."""
    chunks: list[bytes] = []
    total = 0
    while total <= max_bytes:
        chunk = stream.read(min(READ_CHUNK_BYTES, max_bytes + 1 - total))
        if not chunk:
            break
        chunks.append(chunk)
        total += len(chunk)
    return b"".join(chunks)

"""Hostile or absurd MVSim world files, each with the clear error it must end in.

Shared by tests/test_world_hostile.py (which checks each error) and bench/hostile_worlds.py
(which times how long each takes to be refused). Every builder writes its files under a given
folder and returns the world to load; building is cheap (no file is larger than a few MB), and
each case is bounded by construction on the loader side (practica.sim.loader.limits).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from practica.worlds import BUNDLED_DIR

LIDAR = BUNDLED_DIR / "definitions" / "lidar2d.sensor.xml"

BOT_CLASS = """<vehicle:class name="bot">
  <dynamics class="differential">
    <l_wheel pos="0 0.2" diameter="0.1"/><r_wheel pos="0 -0.2" diameter="0.1"/>
  </dynamics>
</vehicle:class>
"""


@dataclass(frozen=True)
class HostileCase:
    """One hostile world: how to write it, and what its error must say.

    ``file`` and ``line`` locate the error (the file's name; the line of the offending element,
    or None when the whole file is at fault); ``message`` is a regular expression the message
    must match (``re.search``), include chain included. ``line`` ANY_LINE skips the line check
    (where the limit is reached depends on the limit's value).
    """

    name: str
    build: Callable[[Path], Path]
    file: str
    line: int | None
    message: str


ANY_LINE = -1


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _world(folder: Path, body: str, prolog: str = "") -> Path:
    return _write(folder, "w.world.xml", f'{prolog}<mvsim_world version="1.0">\n{body}\n</mvsim_world>\n')


# ---------------------------------------------------------------- XML entities and DTDs

_LAUGHS = "".join(
    f'  <!ENTITY lol{i} "{f"&lol{i - 1};" * 10}">\n' for i in range(1, 10)
)
BILLION_LAUGHS_DTD = f'<!DOCTYPE lolz [\n  <!ENTITY lol0 "lol">\n{_LAUGHS}]>\n'


def billion_laughs(folder: Path) -> Path:
    return _world(folder, "<gui>&lol9;</gui>", '<?xml version="1.0"?>\n' + BILLION_LAUGHS_DTD)


def quadratic_blowup(folder: Path) -> Path:
    big = "x" * 100_000
    uses = "&big;" * 100_000
    return _world(folder, f"<gui>{uses}</gui>", f'<!DOCTYPE w [<!ENTITY big "{big}">]>\n')


def external_entity(folder: Path) -> Path:
    dtd = '<!DOCTYPE w [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>\n'
    return _world(folder, "<vehicle name='&xxe;'/>", dtd)


def external_dtd(folder: Path) -> Path:
    return _world(folder, "<gui/>", '<!DOCTYPE mvsim_world SYSTEM "http://example.com/x.dtd">\n')


def parameter_entity(folder: Path) -> Path:
    dtd = '<!DOCTYPE w [<!ENTITY % ext SYSTEM "file:///etc/passwd"> %ext;]>\n'
    return _world(folder, "<gui/>", dtd)


def included_billion_laughs(folder: Path) -> Path:
    _write(folder, "defs/laughs.xml", BILLION_LAUGHS_DTD + "<gui>&lol9;</gui>\n")
    return _world(folder, '<include file="defs/laughs.xml"/>')


# ---------------------------------------------------------------- sizes


def huge_nrays(folder: Path) -> Path:
    return _world(
        folder,
        BOT_CLASS
        + '<vehicle name="r1" class="bot"><init_pose>0 0 0</init_pose>\n'
        f'<include file="{LIDAR}" sensor_nrays="2000000000"/>\n</vehicle>',
    )


def _png_header_only(path: Path, width: int, height: int) -> None:
    """A PNG whose header claims width x height 8-bit grey pixels (the data is not there)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    idat = zlib.compress(b"\0" * 64)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")
    )


def huge_image(folder: Path) -> Path:
    _png_header_only(folder / "huge.png", 100_000, 100_000)
    return _world(folder, '<element class="occupancy_grid">\n<file>huge.png</file></element>')


def large_image(folder: Path) -> Path:
    """Over practica's limit but under PIL's own decompression-bomb threshold."""
    _png_header_only(folder / "large.png", 5000, 5000)
    return _world(folder, '<element class="occupancy_grid">\n<file>large.png</file></element>')


def huge_ros_map_image(folder: Path) -> Path:
    _png_header_only(folder / "huge.png", 60_000, 60_000)
    _write(folder, "map.yaml", "image: huge.png\nresolution: 0.05\norigin: [0, 0, 0]\n")
    return _world(folder, '<element class="occupancy_grid">\n<file>map.yaml</file></element>')


def _gridmap_header(size_x: int, size_y: int) -> bytes:
    name = b"COccupancyGridMap2D"
    return (
        bytes([0x80 | len(name)])
        + name
        + bytes([6, 8])
        + struct.pack("<II5f", size_x, size_y, 0.0, size_x * 0.1, 0.0, size_y * 0.1, 0.1)
    )


def huge_gridmap(folder: Path) -> Path:
    (folder / "huge.gridmap").write_bytes(_gridmap_header(100_000, 100_000) + b"\0" * 1000)
    return _world(folder, '<element class="occupancy_grid">\n<file>huge.gridmap</file></element>')


def gzip_bomb_gridmap(folder: Path) -> Path:
    """A 5000 x 5000 gridmap.gz (too many cells) padded with 256 MB of zeros (about 250 kB)."""
    packer = zlib.compressobj(9, zlib.DEFLATED, 16 + zlib.MAX_WBITS)
    parts = [packer.compress(_gridmap_header(5000, 5000))]
    block = b"\0" * (1 << 20)
    parts.extend(packer.compress(block) for _ in range(256))
    parts.append(packer.flush())
    (folder / "bomb.gridmap.gz").write_bytes(b"".join(parts))
    return _world(folder, '<element class="occupancy_grid">\n<file>bomb.gridmap.gz</file></element>')


def huge_file(folder: Path) -> Path:
    return _world(folder, "<!-- " + "x" * 3_000_000 + " -->")


def too_many_elements(folder: Path) -> Path:
    return _world(folder, "<gui/>" * 250_000)


def deep_nesting(folder: Path) -> Path:
    return _world(folder, '<if condition="1">' * 5000 + "</if>" * 5000)


# ---------------------------------------------------------------- includes


def deep_nesting_across_includes(folder: Path) -> Path:
    """Each file nests 90 <if> deep and includes the next one innermost: 2700 levels in all."""
    for i in range(30):
        inner = f'<include file="n{i + 1}.xml"/>' if i < 29 else "<gui/>"
        _write(folder, f"nest/n{i}.xml", '<if condition="1">' * 90 + inner + "</if>" * 90)
    return _world(folder, '<include file="nest/n0.xml"/>')


def deep_nesting_across_includes_in_a_class(folder: Path) -> Path:
    for i in range(30):
        inner = f'<include file="c{i + 1}.xml"/>' if i < 29 else "<gui/>"
        _write(folder, f"nest/c{i}.xml", '<if condition="1">' * 90 + inner + "</if>" * 90)
    return _world(folder, '<block:class name="b">\n<include file="nest/c0.xml"/></block:class>')


def deep_includes(folder: Path) -> Path:
    for i in range(40):
        _write(folder, f"inc/f{i}.xml", f'<include file="f{i + 1}.xml"/>\n')
    _write(folder, "inc/f40.xml", "<gui/>\n")
    return _world(folder, '<include file="inc/f0.xml"/>')


def include_fan_out(folder: Path) -> Path:
    """Each level includes the next ten times: 10^6 includes if nothing stops it."""
    for i in range(6):
        _write(folder, f"fan/l{i}.xml", f'<include file="l{i + 1}.xml"/>\n' * 10)
    _write(folder, "fan/l6.xml", "<gui/>\n")
    return _world(folder, '<include file="fan/l0.xml"/>')


def self_include_via_other_path(folder: Path) -> Path:
    _write(folder, "sub/a.xml", '<include file="../sub/./a.xml"/>\n')
    return _world(folder, '<include file="sub/a.xml"/>')


# ---------------------------------------------------------------- loops


def huge_for(folder: Path) -> Path:
    return _world(folder, '<for var="i" from="0" to="2000000000">\n<gui/></for>')


def nested_for(folder: Path) -> Path:
    return _world(
        folder,
        '<for var="i" from="1" to="10000">\n<for var="j" from="1" to="10000">\n'
        '<for var="k" from="1" to="10000">\n<gui/></for></for></for>',
    )


def for_bound_of_many_digits(folder: Path) -> Path:
    return _world(folder, f'<for var="i" from="0" to="{"9" * 5000}">\n<gui/></for>')


def many_vehicles(folder: Path) -> Path:
    return _world(
        folder,
        BOT_CLASS
        + '<for var="i" from="1" to="10000">\n'
        '<vehicle name="r${i}" class="bot"><init_pose>${i} 0 0</init_pose></vehicle></for>',
    )


# ---------------------------------------------------------------- substitution and expressions


def doubling_variable(folder: Path) -> Path:
    lines = ['<variable name="a" value="xx"/>']
    lines += ['<variable name="a" value="${a}${a}"/>'] * 40
    return _world(folder, "\n".join(lines))


def self_growing_include_attribute(folder: Path) -> Path:
    """An include attribute that refers to itself twice: grows at every replacement."""
    _write(folder, "defs/grow.xml", "<gui>${v}</gui>\n")
    return _world(folder, '<include file="defs/grow.xml" v="${v}${v}"/>')


def big_value_used_many_times(folder: Path) -> Path:
    lines = ['<variable name="a" value="xxxxxxxx"/>']
    lines += ['<variable name="a" value="${a}${a}"/>'] * 17  # 1 M characters, within limits
    lines.append('<for var="i" from="1" to="10000">\n<variable name="b" value="${a}"/></for>')
    return _world(folder, "\n".join(lines))


def power_tower(folder: Path) -> Path:
    return _world(folder, "<simul_timestep>$f{9**9**9}</simul_timestep>")


def exprtk_power_tower(folder: Path) -> Path:
    return _world(folder, "<gravity>$f{9^9^9}</gravity>")


def long_expression(folder: Path) -> Path:
    return _world(folder, "<gravity>$f{" + "1+" * 50_000 + "1}</gravity>")


def many_expressions(folder: Path) -> Path:
    expr = "max(" + ",".join(["1"] * 160) + ")"  # within the per-expression limits, 10 000 times
    return _world(
        folder, f'<for var="i" from="1" to="10000">\n<variable name="x" value="$f{{{expr}}}"/></for>'
    )


def huge_integer_literal(folder: Path) -> Path:
    return _world(folder, "<gravity>$f{" + "9" * 1500 + "}</gravity>")


def huge_condition_integer(folder: Path) -> Path:
    return _world(folder, f'<if condition="{"7" * 100_000}">\n<gravity>abc</gravity></if>')


def tiny_timestep(folder: Path) -> Path:
    return _world(folder, "<simul_timestep>1e-12</simul_timestep>")


def tiny_sensor_period(folder: Path) -> Path:
    return _world(
        folder,
        BOT_CLASS
        + '<vehicle name="r1" class="bot"><init_pose>0 0 0</init_pose>\n'
        f'<include file="{LIDAR}" sensor_period_sec="1e-12"/>\n</vehicle>',
    )


def not_a_number_pose(folder: Path) -> Path:
    return _world(folder, "<block>\n<init_pose>$f{0/0} 0 0</init_pose></block>")


def infinite_gravity(folder: Path) -> Path:
    return _world(folder, "<gravity>$f{1/0}</gravity>")


# ---------------------------------------------------------------- bad values in included files


def bad_value_in_included_sensor(folder: Path) -> Path:
    return _world(
        folder,
        BOT_CLASS
        + '<vehicle name="r1" class="bot"><init_pose>0 0 0</init_pose>\n'
        f'<include file="{LIDAR}" max_range="far"/>\n</vehicle>',
    )


def bad_value_two_includes_deep(folder: Path) -> Path:
    _write(
        folder,
        "defs/laser.sensor.xml",
        '<sensor class="laser" name="front">\n  <fov_degrees>wide</fov_degrees>\n</sensor>\n',
    )
    _write(
        folder,
        "defs/bot.vehicle.xml",
        '<vehicle:class name="bot">\n'
        '  <dynamics class="differential"/>\n'
        '  <include file="laser.sensor.xml"/>\n'
        "</vehicle:class>\n",
    )
    return _world(
        folder,
        '<include file="defs/bot.vehicle.xml"/>\n'
        '<vehicle name="r1" class="bot"><init_pose>0 0 0</init_pose></vehicle>',
    )


CASES: list[HostileCase] = [
    HostileCase("billion_laughs", billion_laughs, "w.world.xml", 2, "DOCTYPE"),
    HostileCase("quadratic_blowup", quadratic_blowup, "w.world.xml", 1, "DOCTYPE"),
    HostileCase("external_entity", external_entity, "w.world.xml", 1, "DOCTYPE"),
    HostileCase("external_dtd", external_dtd, "w.world.xml", 1, "DOCTYPE"),
    HostileCase("parameter_entity", parameter_entity, "w.world.xml", 1, "DOCTYPE"),
    HostileCase(
        "included_billion_laughs",
        included_billion_laughs,
        "laughs.xml",
        1,
        r"DOCTYPE.*, included from w\.world\.xml:2$",
    ),
    HostileCase(
        "huge_nrays",
        huge_nrays,
        "lidar2d.sensor.xml",
        5,
        r"<nrays> nrays=2000000000 exceeds the limit of \d+ rays per laser, "
        r"included from w\.world\.xml:8$",
    ),
    HostileCase(
        "huge_image", huge_image, "w.world.xml", 3, r"huge\.png.* exceeds the limit of \d+ cells"
    ),
    HostileCase(
        "large_image",
        large_image,
        "w.world.xml",
        3,
        r"large\.png.* 5000 x 5000 = 25000000 pixels exceeds the limit of \d+ cells",
    ),
    HostileCase(
        "huge_ros_map_image",
        huge_ros_map_image,
        "w.world.xml",
        3,
        r"huge\.png.*map image exceeds the limit of \d+ cells",
    ),
    HostileCase(
        "huge_gridmap", huge_gridmap, "w.world.xml", 3, r"100000 x 100000 .* exceeds the limit"
    ),
    HostileCase(
        "gzip_bomb_gridmap", gzip_bomb_gridmap, "w.world.xml", 3, r"5000 x 5000 .* exceeds"
    ),
    HostileCase("huge_file", huge_file, "w.world.xml", None, "larger than the limit"),
    HostileCase(
        "too_many_elements", too_many_elements, "w.world.xml", 2, "XML elements parsed"
    ),
    HostileCase("deep_nesting", deep_nesting, "w.world.xml", 2, "nested deeper than the limit"),
    HostileCase(
        "deep_nesting_across_includes",
        deep_nesting_across_includes,
        "n2.xml",
        1,
        r"nested deeper than the limit of 200 levels, counting includers, included from",
    ),
    HostileCase(
        "deep_nesting_across_includes_in_a_class",
        deep_nesting_across_includes_in_a_class,
        "c2.xml",
        1,
        r"nested deeper than the limit of 200 levels, counting includers, included from",
    ),
    HostileCase(
        "deep_includes",
        deep_includes,
        "f30.xml",
        1,
        r"includes nested deeper than the limit of 32 levels, included from inc/f29\.xml:1, "
        r".*\(\d+ more\).*, included from w\.world\.xml:2$",
    ),
    HostileCase(
        "include_fan_out",
        include_fan_out,
        "l5.xml",
        ANY_LINE,
        r"more than 2000 files included in this world, included from fan/l4\.xml:\d+, ",
    ),
    HostileCase(
        "self_include_via_other_path",
        self_include_via_other_path,
        "a.xml",
        1,
        r"include cycle.*, included from w\.world\.xml:2$",
    ),
    HostileCase("huge_for", huge_for, "w.world.xml", 2, r"2000000001 iterations exceeds the limit"),
    HostileCase("nested_for", nested_for, "w.world.xml", 4, "loop iterations in total"),
    HostileCase(
        "for_bound_of_many_digits",
        for_bound_of_many_digits,
        "w.world.xml",
        2,
        "is not a 64-bit integer",
    ),
    HostileCase("many_vehicles", many_vehicles, "w.world.xml", 8, "more than 2000 vehicles"),
    HostileCase(
        "doubling_variable", doubling_variable, "w.world.xml", ANY_LINE, "grew beyond the limit"
    ),
    HostileCase(
        "self_growing_include_attribute",
        self_growing_include_attribute,
        "w.world.xml",
        2,
        r"while including .*grow\.xml.*characters of text produced by .*substitution",
    ),
    HostileCase(
        "big_value_used_many_times",
        big_value_used_many_times,
        "w.world.xml",
        21,
        "characters of text produced by",
    ),
    HostileCase("power_tower", power_tower, "w.world.xml", 2, "too large"),
    HostileCase("exprtk_power_tower", exprtk_power_tower, "w.world.xml", 2, "too large"),
    HostileCase("long_expression", long_expression, "w.world.xml", 2, "longer than 2000"),
    HostileCase(
        "many_expressions", many_expressions, "w.world.xml", 3, r"characters of \$f\{\} expressions"
    ),
    HostileCase("huge_integer_literal", huge_integer_literal, "w.world.xml", 2, "cannot evaluate"),
    HostileCase(
        "huge_condition_integer", huge_condition_integer, "w.world.xml", 3, "expected a number"
    ),
    HostileCase(
        "tiny_timestep", tiny_timestep, "w.world.xml", 2, r"simul_timestep=1e-12 s is below"
    ),
    HostileCase(
        "tiny_sensor_period",
        tiny_sensor_period,
        "lidar2d.sensor.xml",
        1,
        r"sensor_period=1e-12 s is below the limit.*, included from w\.world\.xml:8$",
    ),
    HostileCase(
        "not_a_number_pose", not_a_number_pose, "w.world.xml", 3, "expected finite numbers"
    ),
    HostileCase("infinite_gravity", infinite_gravity, "w.world.xml", 2, "expected a finite number"),
    HostileCase(
        "bad_value_in_included_sensor",
        bad_value_in_included_sensor,
        "lidar2d.sensor.xml",
        9,
        r"<max_range> max_range: expected a number, got 'far', included from w\.world\.xml:8$",
    ),
    HostileCase(
        "bad_value_two_includes_deep",
        bad_value_two_includes_deep,
        "laser.sensor.xml",
        2,
        r"<fov_degrees> fov_degrees: expected a number, got 'wide', "
        r"included from defs/bot\.vehicle\.xml:3, included from w\.world\.xml:2, "
        r"building vehicle 'r1' \(w\.world\.xml:3\)$",
    ),
]

"""World-file features and failures on small synthetic worlds: includes, classes, loops, errors.

Every problem must be a WorldFileError naming the file where the element lives, its line and tag.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from practica.sim import WorldFileError, WorldWarning, load_world
from practica.worlds import BUNDLED_DIR

ROBOT_CLASS = """
<vehicle:class name="bot">
  <dynamics class="differential">
    <l_wheel pos="0 0.2" diameter="0.1"/>
    <r_wheel pos="0 -0.2" diameter="0.1"/>
    <controller class="twist_ideal"/>
  </dynamics>
</vehicle:class>
"""


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def world(tmp_path: Path, body: str, name: str = "w.world.xml") -> Path:
    return write(tmp_path, name, f'<mvsim_world version="1.0">\n{body}\n</mvsim_world>\n')


def load_quiet(path: Path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WorldWarning)
        return load_world(path, **kw)


# ---------------------------------------------------------------- features


def test_include_attributes_become_variables_of_the_included_text(tmp_path: Path) -> None:
    write(tmp_path, "defs/bot.xml", ROBOT_CLASS)
    write(
        tmp_path,
        "defs/laser.xml",
        '<sensor class="laser" name="${sensor_name|laser1}">'
        "<nrays>${n|11}</nrays><pose>${x|0} 0 ${yaw|0}</pose>"
        "<fov_degrees>$f{${fov|90}*2}</fov_degrees></sensor>",
    )
    path = world(
        tmp_path,
        """
      <include file="defs/bot.xml"/>
      <vehicle name="a" class="bot">
        <init_pose>1 2 90</init_pose>
        <include file="defs/laser.xml" n="33" x="0.25" yaw="180"/>
        <include file="defs/laser.xml" sensor_name="front" fov="45"/>
      </vehicle>""",
    )
    (veh,) = load_quiet(path).vehicles
    assert veh.init_pose.yaw == pytest.approx(math.pi / 2)
    a, b = veh.lasers
    assert (a.name, a.nrays, a.pose.x, a.pose.yaw) == ("laser1", 33, 0.25, pytest.approx(math.pi))
    assert (b.name, b.nrays, b.fov) == ("front", 11, pytest.approx(math.pi / 2))
    assert a.z == 0.0  # a 2D <pose> means z = 0


def test_current_file_directory_variable_points_at_the_included_file(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    Image.fromarray(np.full((2, 3), 255, np.uint8)).save(tmp_path / "sub" / "m.png")
    write(
        tmp_path,
        "sub/map.xml",
        """<element class="occupancy_grid">
        <file>${MVSIM_CURRENT_FILE_DIRECTORY}/m.png</file><resolution>1</resolution></element>""",
    )
    path = world(tmp_path, '<include file="sub/map.xml"/>')
    (grid,) = load_quiet(path).grids
    assert (grid.width, grid.height) == (3, 2)


def test_variables_for_loops_and_ifs(tmp_path: Path) -> None:
    path = world(
        tmp_path,
        ROBOT_CLASS
        + """
      <variable name="N" value="3"/>
      <variable name="STEP" value="$f{N/2}"/>
      <for var="i" from="1" to="${N}">
        <if condition="$f{i != 2}">
          <vehicle name="r${i}" class="bot"><init_pose>$f{i*STEP} 0 0</init_pose></vehicle>
        </if>
      </for>
      <if condition="no"><vehicle name="never" class="bot"><init_pose>0 0 0</init_pose></vehicle></if>
      <if condition="yes"><simul_timestep>0.01</simul_timestep></if>""",
    )
    spec = load_quiet(path)
    assert [(v.name, v.init_pose.x) for v in spec.vehicles] == [("r1", 1.5), ("r3", 4.5)]
    assert spec.simul_timestep == 0.01


def test_user_variables_passed_to_load_world(tmp_path: Path) -> None:
    path = world(
        tmp_path,
        ROBOT_CLASS + '<vehicle name="${NAME_OF_BOT}" class="bot">'
        "<init_pose>${X} 0 0</init_pose></vehicle>",
    )
    spec = load_quiet(path, variables={"NAME_OF_BOT": "bob", "X": "4"})
    assert spec.vehicles[0].name == "bob" and spec.vehicles[0].init_pose.x == 4.0


def test_instance_elements_override_class_elements(tmp_path: Path) -> None:
    path = world(
        tmp_path,
        ROBOT_CLASS
        + """
      <vehicle name="a" class="bot">
        <init_pose>0 0 0</init_pose>
        <dynamics class="differential_3_wheels"><chassis mass="3">
          <shape><pt>-0.1 -0.1</pt><pt>-0.1 0.1</pt><pt>0.2 0</pt></shape></chassis></dynamics>
        <friction class="default"><mu>0.3</mu></friction>
      </vehicle>
      <vehicle name="b" class="bot"><init_pose>1 0 0</init_pose></vehicle>""",
    )
    a, b = load_quiet(path).vehicles
    assert a.dynamics.kind == "differential_3_wheels" and len(a.dynamics.wheels) == 3
    assert a.dynamics.chassis.mass == 3.0 and len(a.dynamics.chassis.footprint) == 3
    assert a.dynamics.controller.kind == "raw"  # the class's <dynamics> is replaced entirely
    assert (a.friction.mu, a.friction.C_damping) == (0.3, 0.01)
    assert b.dynamics.controller.kind == "twist_ideal" and b.dynamics.wheels[0].diameter == 0.1


def test_blocks_shapes_geometry_and_defaults(tmp_path: Path) -> None:
    path = world(
        tmp_path,
        """
      <block:class name="col"><static>true</static><shape_from_visual/>
        <geometry type="cylinder" radius="0.5" length="2"/></block:class>
      <block class="col"><init_pose>1 1 0</init_pose></block>
      <block name="visual_only"><init_pose>0 0 0</init_pose>
        <geometry type="cylinder" radius="3" length="1"/></block>
      <block><init_pose>0 0 0</init_pose><mass>5</mass><zmin>0.1</zmin><zmax>0.4</zmax></block>
      <block><init_pose>0 0 0</init_pose><geometry type="box" lx="2" ly="1" lz="1"/>
        <shape_from_visual/></block>""",
    )
    col, vis, plain, boxed = load_quiet(path).blocks
    assert col.static and col.footprint == [(-0.5, -0.5), (-0.5, 0.5), (0.5, 0.5), (0.5, -0.5)]
    assert (col.zmin, col.zmax) == (0.0, 2.0)
    assert vis.footprint == [
        (-0.5, -0.5),
        (-0.5, 0.5),
        (0.5, 0.5),
        (0.5, -0.5),
    ]  # geometry = visual
    assert (plain.name, plain.mass, plain.zmin, plain.zmax) == (
        "block002",
        5.0,
        0.1,
        0.4,
    )  # named blocks take no number
    assert boxed.footprint == [(0.0, 0.0), (0.0, 1.0), (2.0, 1.0), (2.0, 0.0)]


def test_walls_shape_pairs_with_pushed_out_joints(tmp_path: Path) -> None:
    path = world(
        tmp_path,
        """<walls><wallThickness>0.2</wallThickness>
      <shape><pt>0 0</pt><pt>4 0</pt><pt>4 0</pt><pt>4 3</pt></shape></walls>
      <element class="vertical_plane"><x0>0</x0><y0>5</y0><x1>10</x1><y1>5</y1>
        <door position="0.5" width="2"/><window position="0.2" width="1"/></element>""",
    )
    w1, w2, left, right = load_quiet(path).walls
    assert (w1.x0, w1.y0, w1.x1, w1.y1, w1.thickness, w1.zmax) == (0, 0, 4, 0, 0.2, 2.0)
    assert (w2.x0, w2.y0, w2.y1) == pytest.approx((4, -0.1, 3))  # joint end pushed back
    assert (left.x0, left.x1, right.x0, right.x1) == pytest.approx((0, 4, 6, 10))
    assert left.thickness == 0.02 and left.zmax == 3.0


def test_unsupported_things_warn_once_by_name(tmp_path: Path) -> None:
    path = world(
        tmp_path,
        ROBOT_CLASS
        + """
      <vehicle name="a" class="bot"><init_pose>0 0 0</init_pose>
        <sensor class="camera" name="c1"/><sensor class="camera" name="c2"/></vehicle>
      <element class="property_region"/><element class="property_region"/>
      <gui><ortho>false</ortho></gui><element class="ground_grid"/><lights/>
      <joystick_enabled>true</joystick_enabled><mystery_tag/>""",
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = load_world(path)
    messages = [str(w.message) for w in caught if issubclass(w.category, WorldWarning)]
    assert messages == spec.warnings
    assert sum("camera" in m for m in messages) == 1
    assert sum("property_region" in m for m in messages) == 1
    assert sum("mystery_tag" in m for m in messages) == 1
    assert not any("gui" in m or "ground_grid" in m or "joystick" in m for m in messages)


def test_bundled_definitions_can_be_included_from_anywhere(tmp_path: Path) -> None:
    defs = BUNDLED_DIR / "definitions"
    path = world(
        tmp_path,
        f"""<include file="{defs}/small_robot.vehicle.xml"/>
      <vehicle class="small_robot"><init_pose>0 0 0</init_pose>
        <include file="{defs}/lidar2d.sensor.xml"/></vehicle>""",
    )
    (veh,) = load_quiet(path).vehicles
    assert veh.name == "veh1" and veh.lasers[0].max_range == 30.0


# ---------------------------------------------------------------- errors


def assert_located(
    err: pytest.ExceptionInfo[WorldFileError], file: Path, line: int | None, element: str | None
) -> None:
    e = err.value
    assert Path(e.file).name == file.name
    assert e.line == line
    assert e.element == element
    assert file.name in str(e)


def test_missing_world_file(tmp_path: Path) -> None:
    with pytest.raises(WorldFileError):
        load_world(tmp_path / "nope.world.xml")


def test_malformed_xml_names_file_line_and_element(tmp_path: Path) -> None:
    path = world(tmp_path, '<vehicle name="a">\n  <init_pose>0 0 0</init_pose\n</vehicle>')
    with pytest.raises(WorldFileError, match="malformed XML") as err:
        load_world(path)
    assert err.value.line == 4 and err.value.element == "init_pose"


def test_bad_number_names_the_element(tmp_path: Path) -> None:
    path = world(
        tmp_path,
        ROBOT_CLASS + '<vehicle name="a" class="bot">\n<init_pose>abc 0 0</init_pose></vehicle>',
    )
    with pytest.raises(WorldFileError, match="abc") as err:
        load_world(path)
    assert_located(err, path, 11, "init_pose")


def test_missing_init_pose_is_an_error(tmp_path: Path) -> None:
    path = world(tmp_path, ROBOT_CLASS + '<vehicle name="a" class="bot"/>')
    with pytest.raises(WorldFileError, match="init_pose") as err:
        load_world(path)
    assert err.value.element == "vehicle"


def test_shape_with_fewer_than_three_points(tmp_path: Path) -> None:
    path = world(
        tmp_path,
        "<block><init_pose>0 0 0</init_pose>\n<shape><pt>0 0</pt><pt>1 1</pt></shape></block>",
    )
    with pytest.raises(WorldFileError, match="3 or more") as err:
        load_world(path)
    assert_located(err, path, 3, "shape")


def test_polygon_with_more_than_eight_vertices(tmp_path: Path) -> None:
    pts = "".join(f"<pt>{math.cos(a):.3f} {math.sin(a):.3f}</pt>" for a in np.linspace(0, 6, 9))
    path = world(tmp_path, f"<block><init_pose>0 0 0</init_pose><shape>{pts}</shape></block>")
    with pytest.raises(WorldFileError, match="at most 8"):
        load_world(path)


def test_unknown_class_reference(tmp_path: Path) -> None:
    path = world(tmp_path, '<vehicle name="a" class="ghost"><init_pose>0 0 0</init_pose></vehicle>')
    with pytest.raises(WorldFileError, match="ghost"):
        load_world(path)
    path = world(
        tmp_path, '<block class="ghost"><init_pose>0 0 0</init_pose></block>', "b.world.xml"
    )
    with pytest.raises(WorldFileError, match="ghost"):
        load_world(path)


def test_include_cycle_is_detected(tmp_path: Path) -> None:
    write(tmp_path, "a.xml", '<include file="b.xml"/>')
    write(tmp_path, "b.xml", '<variable name="x" value="1"/>\n<include file="a.xml"/>')
    path = world(tmp_path, '<include file="a.xml"/>')
    with pytest.raises(WorldFileError, match="cycle") as err:
        load_world(path)
    assert_located(err, tmp_path / "b.xml", 2, "include")


def test_world_including_itself_is_a_cycle(tmp_path: Path) -> None:
    path = world(tmp_path, '<include file="w.world.xml"/>')
    with pytest.raises(WorldFileError, match="cycle"):
        load_world(path)


def test_errors_in_included_files_name_the_included_file(tmp_path: Path) -> None:
    write(tmp_path, "inc/blocks.xml", "<block>\n  <init_pose>1 two 3</init_pose>\n</block>")
    path = world(tmp_path, '<include file="inc/blocks.xml"/>')
    with pytest.raises(WorldFileError, match="two") as err:
        load_world(path)
    assert_located(err, tmp_path / "inc" / "blocks.xml", 2, "init_pose")


def test_missing_include_and_missing_image(tmp_path: Path) -> None:
    path = world(tmp_path, '<include file="nothere.xml"/>')
    with pytest.raises(WorldFileError, match="nothere.xml") as err:
        load_world(path)
    assert err.value.element == "include"
    path = world(
        tmp_path,
        '<element class="occupancy_grid">\n<file>missing.png</file></element>',
        "m.world.xml",
    )
    with pytest.raises(WorldFileError, match="missing.png") as err:
        load_world(path)
    assert_located(err, path, 3, "file")


def test_corrupt_gridmap_in_a_world(tmp_path: Path) -> None:
    (tmp_path / "bad.gridmap.gz").write_bytes(b"\x1f\x8b\x08garbage")
    path = world(tmp_path, '<element class="occupancy_grid"><file>bad.gridmap.gz</file></element>')
    with pytest.raises(WorldFileError, match="gzip"):
        load_world(path)


def test_unknown_variable_is_an_error_naming_it(tmp_path: Path) -> None:
    path = world(tmp_path, "<simul_timestep>${UNDEFINED_STEP}</simul_timestep>")
    with pytest.raises(WorldFileError, match="UNDEFINED_STEP"):
        load_world(path)


def test_shell_substitution_is_refused_by_default(tmp_path: Path) -> None:
    path = world(tmp_path, "<simul_timestep>$(echo 0.01)</simul_timestep>")
    with pytest.raises(WorldFileError, match="allow_shell"):
        load_world(path)
    assert load_world(path, allow_shell=True).simul_timestep == 0.01


def test_wrong_root_and_unknown_dynamics(tmp_path: Path) -> None:
    path = write(tmp_path, "x.xml", "<world/>")
    with pytest.raises(WorldFileError, match="mvsim_world"):
        load_world(path)
    path = world(
        tmp_path,
        '<vehicle name="a"><init_pose>0 0 0</init_pose><dynamics class="hovercraft"/></vehicle>',
    )
    with pytest.raises(WorldFileError, match="hovercraft"):
        load_world(path)


def test_duplicated_vehicle_names(tmp_path: Path) -> None:
    path = world(
        tmp_path,
        ROBOT_CLASS + '<vehicle name="a" class="bot"><init_pose>0 0 0</init_pose>'
        '</vehicle><vehicle name="a" class="bot"><init_pose>1 0 0</init_pose></vehicle>',
    )
    with pytest.raises(WorldFileError, match="duplicated"):
        load_world(path)


def test_rapidxml_tolerated_quirks_still_load(tmp_path: Path) -> None:
    # MVSim's parser accepts '<' in attribute values and mismatched closing tag names.
    path = world(
        tmp_path,
        ROBOT_CLASS
        + """<variable name="k" value="2"/>
      <if condition="$f{k<3}"><vehicle name="a" class="bot">
        <init_pose>0 0 0</init_pose><visual><model_offset_x>0</model_offset_z></visual>
      </vehicle></if>""",
    )
    assert [v.name for v in load_quiet(path).vehicles] == ["a"]

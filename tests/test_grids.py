"""Occupancy grids: image grey levels and origins, MRPT gridmaps, ROS map_server YAMLs."""

from __future__ import annotations

import gzip
import struct
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from practica.sim.loader.grids import (
    GridMapError,
    clear_cache,
    grid_from_mrpt_gridmap,
    load_grid,
    logodds_to_p_free,
)
from practica.worlds import TUTORIAL_DIR

UMA = TUTORIAL_DIR / "uma_campus.gridmap.gz"


def _png(tmp_path: Path, rows: list[list[int]], name: str = "map.png") -> Path:
    path = tmp_path / name
    Image.fromarray(np.array(rows, dtype=np.uint8), mode="L").save(path)
    return path


def test_grey_128_is_exactly_unknown_white_free_black_occupied(tmp_path: Path) -> None:
    g = load_grid(_png(tmp_path, [[0, 128, 255]]), resolution=1.0)
    p = g.p_free[0]
    assert p[1] == 0.5
    assert p[0] < 0.5 < p[2]
    assert g.unknown()[0].tolist() == [False, True, False]
    assert g.occupied()[0].tolist() == [True, False, False]
    assert g.to_ros_data().tolist() == [99, -1, 2]


def test_colour_images_use_mvsim_grey_weights(tmp_path: Path) -> None:
    # 0.3 R + 0.59 G + 0.11 B: pure green (0.59) is free, pure red (0.3) occupied.
    img = np.zeros((1, 2, 3), dtype=np.uint8)
    img[0, 0] = (255, 0, 0)
    img[0, 1] = (0, 255, 0)
    path = tmp_path / "rgb.png"
    Image.fromarray(img, mode="RGB").save(path)
    p = load_grid(path, resolution=1.0).p_free[0]
    assert p[0] < 0.5 < p[1]


def test_image_row_zero_is_the_top_of_the_map(tmp_path: Path) -> None:
    g = load_grid(_png(tmp_path, [[0, 0], [255, 255], [255, 255]]), resolution=0.5)
    assert g.height == 3 and g.width == 2
    assert g.occupied()[2].all()  # top image row -> highest y (last grid row)
    assert not g.occupied()[0].any()


def test_origin_without_centerpixel_starts_one_cell_off_zero(tmp_path: Path) -> None:
    g = load_grid(_png(tmp_path, [[255] * 4] * 2), resolution=0.25)
    assert (g.x_min, g.x_max) == pytest.approx((0.25, 1.25))
    assert (g.y_min, g.y_max) == pytest.approx((0.25, 0.75))


def test_centerpixel_counted_from_bottom_is_the_origin(tmp_path: Path) -> None:
    g = load_grid(
        _png(tmp_path, [[255] * 10] * 4), resolution=0.5, centerpixel_x=2, centerpixel_y=1
    )
    assert (g.x_min, g.y_min) == pytest.approx((-1.0, -0.5))
    assert (g.x_max, g.y_max) == pytest.approx((4.0, 1.5))


def test_mvsim_slam_map_extents() -> None:
    g = load_grid(TUTORIAL_DIR / "demo_world1.png", resolution=0.25)
    assert (g.x_min, g.x_max, g.y_min, g.y_max) == pytest.approx((0.25, 80.25, 0.25, 50.25))


def test_uma_campus_gridmap_decodes_to_mvsim_figures() -> None:
    g = load_grid(UMA)
    assert (g.width, g.height) == (1888, 2738)
    assert g.resolution == pytest.approx(0.08)
    assert (g.x_min, g.x_max) == pytest.approx((-10.0, 141.04))
    assert (g.y_min, g.y_max) == pytest.approx((-127.04, 92.0))
    assert g.p_free.dtype == np.float32
    assert g.occupied().any() and g.unknown().any() and (g.p_free > 0.5).any()


def test_grid_cache_returns_shared_read_only_arrays() -> None:
    a = load_grid(UMA)
    b = load_grid(UMA)
    assert a is not b and a.p_free is b.p_free
    with pytest.raises(ValueError):
        a.p_free[0, 0] = 0.0


def test_logodds_zero_is_exactly_unknown_and_sign_gives_free() -> None:
    p = logodds_to_p_free(np.array([-128, -127, -1, 0, 1, 127], dtype=np.int8))
    assert p[3] == 0.5
    assert p[0] == p[1]
    assert p[2] < 0.5 < p[4]
    assert p[5] == pytest.approx(1 / (1 + np.exp(-127 / 16)))


def _gridmap_bytes(cells: np.ndarray, x0: float, y0: float, res: float) -> bytes:
    h, w = cells.shape
    name = b"COccupancyGridMap2D"
    head = bytes([0x80 | len(name)]) + name + bytes([3, 8]) + struct.pack("<II", w, h)
    lims = struct.pack("<5f", x0, x0 + w * res, y0, y0 + h * res, res)
    return head + lims + cells.astype(np.int8).tobytes() + b"\x88"


def test_synthetic_gridmap_round_trip(tmp_path: Path) -> None:
    cells = np.array([[0, 50], [-50, 0], [10, 10]], dtype=np.int8)
    path = tmp_path / "tiny.gridmap.gz"
    path.write_bytes(gzip.compress(_gridmap_bytes(cells, -1.0, 2.0, 0.5)))
    g = grid_from_mrpt_gridmap(path)
    assert (g.width, g.height, g.x_min, g.y_min, g.resolution) == (2, 3, -1.0, 2.0, 0.5)
    assert g.p_free[0, 0] == 0.5 and g.p_free[1, 0] < 0.5 < g.p_free[0, 1]


def test_corrupt_gridmaps_are_errors_naming_the_file(tmp_path: Path) -> None:
    cells = np.zeros((4, 4), dtype=np.int8)
    bad = tmp_path / "truncated.gridmap"
    bad.write_bytes(_gridmap_bytes(cells, 0, 0, 1)[:-10])
    with pytest.raises(GridMapError, match="truncated"):
        grid_from_mrpt_gridmap(bad)
    junk = tmp_path / "junk.gridmap.gz"
    junk.write_bytes(b"\x1f\x8bnot gzip at all")
    with pytest.raises(GridMapError) as err:
        load_grid(junk)
    assert err.value.file.endswith("junk.gridmap.gz")
    with pytest.raises(GridMapError, match="not found"):
        load_grid(tmp_path / "missing.png")


def _ros_map(tmp_path: Path, mode: str = "trinary", negate: int = 0) -> Path:
    _png(tmp_path, [[0, 205, 254], [100, 60, 180]], "ros.pgm.png")
    yaml_path = tmp_path / f"map_{mode}_{negate}.yaml"
    yaml_path.write_text(
        "image: ros.pgm.png\nresolution: 0.05\norigin: [-1.0, -2.0, 0.0]\n"
        f"negate: {negate}\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: {mode}\n"
    )
    return yaml_path


def test_ros_yaml_trinary_map(tmp_path: Path) -> None:
    g = load_grid(_ros_map(tmp_path))
    assert (g.x_min, g.y_min, g.resolution) == (-1.0, -2.0, 0.05)
    top = g.p_free[1]  # first image row is the top: grid row 1
    assert top[0] < 0.5  # black: occupied
    assert top[1] == 0.5  # 205: occ = 0.196..., between thresholds -> unknown
    assert top[2] > 0.5  # 254: free
    assert g.p_free[0, 0] == 0.5  # 100: occ 0.61 -> unknown


def test_ros_yaml_negate_and_raw(tmp_path: Path) -> None:
    g = load_grid(_ros_map(tmp_path, negate=1))
    assert g.p_free[1, 0] > 0.5 and g.p_free[1, 2] < 0.5
    raw = load_grid(_ros_map(tmp_path, mode="raw"))
    assert raw.p_free[1, 0] > 0.5  # 0 % occupied
    assert raw.p_free[1, 1] == 0.5  # 205 > 100 -> unknown
    assert raw.p_free[0, 1] < 0.5  # 60 % occupied


def test_ros_yaml_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: nothere.png\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(GridMapError, match="not found"):
        load_grid(bad)
    bad.write_text("resolution: 0.1\n")
    clear_cache()
    with pytest.raises(GridMapError, match="image"):
        load_grid(bad)

"""The elevation map and the height histogram: valid PNGs, robust to odd input, outlines drawn."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from manholescan.report.figures import Outline, write_elevation_map, write_height_histogram
from manholescan.report.figures import _colour_limit_cm, _fill_holes, _grid_cell, _rasterise

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _sunk_disk(n: int = 20_000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Road noise ~1 mm over 1.6 m x 1.2 m with a disk of radius 0.32 m sunk by 4 cm."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1.0, 1.0, (n, 2)) * [0.8, 0.6]
    h = rng.normal(0.0, 0.001, n)
    h[np.hypot(xy[:, 0], xy[:, 1]) < 0.32] -= 0.04
    return xy, h


def _check_png(path, min_side: int = 300, max_side: int = 2500) -> np.ndarray:
    assert path.read_bytes()[:8] == PNG_MAGIC
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        assert im.format == "PNG"
        w, h = im.size
        assert min_side <= w <= max_side and min_side <= h <= max_side, im.size
        return np.asarray(im.convert("RGB")).astype(int)


# ------------------------------------------------------------------------------------------ map


def test_map_writes_png_and_returns_path(tmp_path):
    xy, h = _sunk_disk()
    target = tmp_path / "sub" / "map.png"
    out = write_elevation_map(str(target), xy, h, title="sunk cover", outlines=[Outline("circle", (0, 0), 0.32)])
    assert out == target
    _check_png(out)
    assert 5_000 < out.stat().st_size < 2_000_000


@pytest.mark.parametrize(
    "xy, h",
    [
        (np.empty((0, 2)), np.empty(0)),  # empty
        ([], []),  # empty, plain lists
        (np.zeros((5, 2)), np.full(5, np.nan)),  # only NaN heights
        (np.full((3, 2), np.nan), np.zeros(3)),  # only NaN coordinates
        (np.array([[0.1, 0.2]]), np.array([-0.01])),  # a single point
        (np.array([0.1, 0.2]), np.array([0.01])),  # a single point given as (2,)
        (np.random.default_rng(1).uniform(0, 1, (200, 2)), np.full(200, 0.02)),  # all equal
        (np.zeros((50, 2)), np.linspace(-0.01, 0.01, 50)),  # all at one spot
    ],
)
def test_map_odd_input_does_not_crash(tmp_path, xy, h):
    out = write_elevation_map(tmp_path / "m.png", xy, h, title="odd", outlines=[Outline("circle", (0.0, 0.0), 0.1, label="x")])
    _check_png(out, min_side=150)


def test_map_ignores_nan_rows(tmp_path):
    xy, h = _sunk_disk(5_000)
    h_nan = h.copy()
    h_nan[::7] = np.nan
    xy_nan = xy.copy()
    xy_nan[3::11, 0] = np.nan
    _check_png(write_elevation_map(tmp_path / "m.png", xy_nan, h_nan, limit_cm=5.0))


def test_map_rejects_bad_shapes(tmp_path):
    with pytest.raises(ValueError):
        write_elevation_map(tmp_path / "m.png", np.zeros((4, 2)), np.zeros(3))
    with pytest.raises(ValueError):
        write_elevation_map(tmp_path / "m.png", np.zeros((4, 3)), np.zeros(4))
    with pytest.raises(ValueError):
        Outline("square", (0.0, 0.0))


def test_outline_and_label_are_drawn(tmp_path):
    xy, h = _sunk_disk()
    plain = _check_png(write_elevation_map(tmp_path / "a.png", xy, h, limit_cm=5.0))
    circle = _check_png(
        write_elevation_map(tmp_path / "b.png", xy, h, limit_cm=5.0, outlines=[Outline("circle", (0.0, 0.0), 0.32)])
    )
    labelled = _check_png(
        write_elevation_map(
            tmp_path / "c.png", xy, h, limit_cm=5.0, outlines=[Outline("circle", (0.0, 0.0), 0.32, label="cover  -4.0 cm")]
        )
    )
    assert plain.shape == circle.shape == labelled.shape

    def dark(img):
        return int((img.max(axis=2) < 60).sum())

    changed = np.abs(circle - plain).max(axis=2) > 40
    # a 0.32 m circle on a ~1.6 m wide map is > 1000 px of black line (+ white halo)
    assert changed.sum() > 1_000
    assert dark(circle) > dark(plain) + 500
    assert (np.abs(labelled - circle).max(axis=2) > 40).sum() > 200

    square = np.array([[0.4, 0.3], [0.7, 0.3], [0.7, 0.55], [0.4, 0.55]])
    poly = _check_png(
        write_elevation_map(
            tmp_path / "d.png", xy, h, limit_cm=5.0, outlines=[Outline("polygon", (0.55, 0.42), vertices_m=square, label="patch")]
        )
    )
    assert dark(poly) > dark(plain) + 500


def test_sunk_is_red_and_raised_is_blue(tmp_path):
    rng = np.random.default_rng(2)
    xy = rng.uniform(0, 1, (20_000, 2))

    def reddish_bluish(img):
        r, b = img[..., 0], img[..., 2]
        return int((r > b + 60).sum()), int((b > r + 60).sum())

    red, blue = reddish_bluish(_check_png(write_elevation_map(tmp_path / "s.png", xy, np.full(len(xy), -0.04))))
    assert red > 50_000 and red > 20 * blue
    red, blue = reddish_bluish(_check_png(write_elevation_map(tmp_path / "r.png", xy, np.full(len(xy), 0.04))))
    assert blue > 50_000 and blue > 20 * red


def test_map_of_100k_points_is_written(tmp_path):
    xy, h = _sunk_disk(100_000)
    _check_png(write_elevation_map(tmp_path / "big.png", xy, h, outlines=[Outline("circle", (0, 0), 0.32, label="cover")]))


def test_rasterise_means_per_cell():
    xy = np.array([[0.0, 0.0], [0.004, 0.001], [0.012, 0.0], [0.0, 0.011]])
    h = np.array([1.0, 3.0, 5.0, 7.0])
    grid, extent = _rasterise(xy, h, 0.005)
    assert grid.shape == (3, 3)  # rows = y
    assert grid[0, 0] == pytest.approx(2.0)
    assert grid[0, 2] == pytest.approx(5.0)
    assert grid[2, 0] == pytest.approx(7.0)
    assert np.isnan(grid[1, 1])
    assert extent == pytest.approx((0.0, 0.015, 0.0, 0.015))


def test_grid_cell_choice():
    dense = np.random.default_rng(0).uniform(0, 1, (400_000, 2))
    assert _grid_cell(dense, None) == pytest.approx(0.005)  # 5 mm when dense enough
    wide = np.array([[0.0, 0.0], [30.0, 0.0]])
    assert _grid_cell(wide, None) == pytest.approx(30.0 / 600)  # <= ~600 cells across
    sparse = np.random.default_rng(0).uniform(0, 1, (10_000, 2))
    assert 0.012 < _grid_cell(sparse, None) < 0.016  # ~2 points per cell
    assert _grid_cell(sparse, 0.002) == 0.002


def test_fill_holes_closes_pinholes_only():
    grid = np.ones((5, 5))
    grid[2, 2] = np.nan  # a pinhole
    grid[:, 4] = np.nan  # a gap along the border
    out = _fill_holes(grid)
    assert out[2, 2] == pytest.approx(1.0)
    assert np.isnan(out[:, 4]).all()


def test_colour_limit():
    assert _colour_limit_cm(np.zeros(100), None) == 3.0  # at least 3 cm
    h = np.concatenate([np.zeros(900), np.full(100, -4.1)])
    assert _colour_limit_cm(h, None) == 4.5  # p99.5 of |h| rounded up to 0.5 cm
    assert _colour_limit_cm(h, 2.0) == 2.0
    assert _colour_limit_cm(np.empty(0), None) == 3.0


# ------------------------------------------------------------------------------------ histogram


def test_histogram_writes_png(tmp_path):
    _, h = _sunk_disk()
    out = write_height_histogram(
        tmp_path / "h.png", h, title="sunk cover", marks={"highest": float(h.max()), "lowest": float(h.min())}
    )
    img = _check_png(out)
    assert 5_000 < out.stat().st_size < 1_000_000
    assert img.shape[1] > img.shape[0]  # landscape


@pytest.mark.parametrize(
    "h",
    [np.empty(0), [], np.full(10, np.nan), np.array([0.01]), np.full(1000, -0.02), np.array([np.nan, 0.0, np.inf])],
)
def test_histogram_odd_input_does_not_crash(tmp_path, h):
    _check_png(write_height_histogram(tmp_path / "h.png", h, marks={"lowest": -0.04, "nan": float("nan")}))


def test_histogram_gate_marks_and_bins(tmp_path):
    _, h = _sunk_disk(5_000)
    base = _check_png(write_height_histogram(tmp_path / "a.png", h, gate_cm=0.0))
    gated = _check_png(write_height_histogram(tmp_path / "b.png", h))
    marked = _check_png(write_height_histogram(tmp_path / "c.png", h, marks={"cover": -0.04}, bins=64))
    assert (np.abs(gated - base).max(axis=2) > 40).sum() > 300
    assert (np.abs(marked - gated).max(axis=2) > 40).sum() > 300
    with pytest.raises(ValueError):
        write_height_histogram(tmp_path / "d.png", h, bins=0)


def test_no_pyplot_and_no_backend_change(tmp_path):
    code = (
        "import sys, numpy as np, matplotlib\n"
        "before = matplotlib.get_backend() if 'matplotlib.pyplot' in sys.modules else None\n"
        "from manholescan.report.figures import write_elevation_map, write_height_histogram\n"
        f"write_elevation_map(r'{tmp_path / 'm.png'}', np.zeros((3, 2)), np.zeros(3))\n"
        f"write_height_histogram(r'{tmp_path / 'h.png'}', np.zeros(3))\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_labels_stay_inside_the_map(tmp_path):
    """A label near the map's top-right corner is flipped inside: the tight-cropped image keeps its size."""
    xy, h = _sunk_disk(5_000)
    edge = Outline("circle", (0.7, 0.5), 0.08)
    plain = _check_png(write_elevation_map(tmp_path / "a.png", xy, h, limit_cm=5.0, outlines=[edge]))
    labelled = _check_png(
        write_elevation_map(
            tmp_path / "b.png", xy, h, limit_cm=5.0,
            outlines=[Outline("circle", (0.7, 0.5), 0.08, label="a rather long label  -4.1 cm")],
        )
    )
    assert labelled.shape == plain.shape


def test_an_outline_is_drawn_solid_or_dashed_only():
    assert Outline("circle", (0.0, 0.0), 0.1, style="dashed").style == "dashed"
    with pytest.raises(ValueError, match="style"):
        Outline("circle", (0.0, 0.0), 0.1, style="dotted")

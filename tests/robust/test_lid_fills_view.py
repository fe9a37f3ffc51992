"""A lid that fills a low camera's view: the road is then only strips beside it and slivers of ring.

Before: the largest plane (the lid) was taken for the road, the border refit chose the lid too, and the
road ring held a corner patch plus a few stray cells beyond the view's edge, whose plane was tilted by
2-46 % (a 7.9 cm square read 39 cm on the generalisation set; on our own simulator 7.6-8.4 cm squares
read normal with nothing found, or 39-40 cm).
"""

import numpy as np
import pytest

from manholescan.config import Config
from manholescan.measure.planes import fit_height_plane
from manholescan.methods.robust import road_plane, run_robust, stray_cells
from manholescan.simulate import Camera, simulate_points
from manholescan.simulate.catalogue import make_scene

CFG = Config()


def grid_points(x_range, y_range, z, spacing=0.005):
    gx, gy = np.meshgrid(np.arange(*x_range, spacing), np.arange(*y_range, spacing))
    return np.c_[gx.ravel(), gy.ravel(), np.full(gx.size, z)]


def test_the_road_is_the_plane_around_a_lid_that_holds_more_points():
    lid = grid_points((-0.30, 0.30), (-0.35, 0.35), -0.08)  # 8 cm sunk, 72 % of the points
    road = np.vstack([grid_points((-0.40, -0.32), (-0.35, 0.35), 0.0), grid_points((0.32, 0.40), (-0.35, 0.35), 0.0)])
    sample = np.vstack([lid, road]) + np.random.default_rng(0).normal(0, 0.001, (len(lid) + len(road), 3))
    plane, inliers, around_lid = road_plane(sample, CFG, np.random.default_rng(0))
    assert around_lid
    assert inliers[len(lid):].mean() > 0.95 and inliers[:len(lid)].mean() < 0.01
    assert abs(plane.signed_distance(np.zeros((1, 3)))[0]) < 0.003  # through the road, not 8 cm below it


def test_a_bump_across_the_whole_view_is_not_taken_for_a_lid():
    top = grid_points((-0.30, 0.30), (-0.70, 0.70), 0.06)  # wider than the largest lid
    road = np.vstack([grid_points((-0.70, -0.32), (-0.70, 0.70), 0.0), grid_points((0.32, 0.70), (-0.70, 0.70), 0.0)])
    sample = np.vstack([top, road]) + np.random.default_rng(1).normal(0, 0.001, (len(top) + len(road), 3))
    _, _, around_lid = road_plane(sample, CFG, np.random.default_rng(1))
    assert not around_lid


def test_slope_error_is_large_for_a_line_of_cells_and_small_for_a_patch():
    rng = np.random.default_rng(2)
    line = np.c_[np.linspace(0, 0.3, 40), np.full(40, 0.5) + rng.normal(0, 0.002, 40)]
    gx, gy = np.meshgrid(np.linspace(0, 0.3, 20), np.linspace(0, 0.3, 20))
    patch = np.c_[gx.ravel(), gy.ravel()]
    for xy, small in ((line, False), (patch, True)):
        h = rng.normal(0, 0.001, len(xy))
        plane = fit_height_plane(xy, h, np.ones(len(xy)))
        assert (plane.slope_error < 0.01) == small, plane.slope_error


def test_stray_cells_are_small_patches_apart_from_the_view():
    valid = np.zeros((60, 60), dtype=bool)
    valid[5:50, 5:50] = True  # the view
    valid[55, 55] = valid[57, 10:12] = True  # outliers beyond its edge
    stray = stray_cells(valid, 0.01)
    assert stray[55, 55] and stray[57, 10:12].all()
    assert not stray[5:50, 5:50].any()


def cover_and_error(scene, points):
    """The robust result, its first cover (which must exist) and that cover's relative height error."""
    result = run_robust(points, CFG)
    covers = [o for o in result.objects if o.type == "manhole_cover"]
    assert covers, [(o.type, o.shape, o.height_m) for o in result.objects]
    truth = scene.obj.true_height_m(scene)
    return result, covers[0], abs(covers[0].height_m - truth) / truth


def simulated(kind, seed, camera, **overrides):
    """A scene of our simulator and its points, both drawn from ``seed``."""
    scene = make_scene(kind, np.random.default_rng(seed), camera=camera, **overrides)
    points, _ = simulate_points(scene, camera, np.random.default_rng(seed))
    return scene, points


def square_filling_view(seed):
    camera = Camera(height_m=0.62, pitch_deg=78.0)  # a 0.70 x 0.55 m view at the lid
    return simulated("square_cover", seed, camera, side_m=0.56, offset_m=-0.078, frame_width_m=0.11,
                     gap_width_m=0.018)


@pytest.mark.parametrize("seed", [0, 2, 4])
def test_a_sunk_square_filling_a_low_view_is_measured_against_the_road(seed):
    scene, points = square_filling_view(seed)  # 7.6-7.7 cm: no object, 40.1 cm, no object before
    _result, cover, error = cover_and_error(scene, points)
    assert cover.shape == "square"
    assert error < 0.08, (cover.height_m, error)


def raised_lid_holding_the_road(seed):
    """A lid 4.5 cm up filling a low camera's view, the road seen beyond its rim on one side only."""
    return simulated("cover_raised", seed, Camera(height_m=0.65, pitch_deg=83.0), radius_m=0.33, offset_m=0.045,
                     centre_xy=(0.0, 0.08), frame_width_m=0.05, gap_width_m=0.01)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_raised_lid_that_holds_the_road_plane_is_measured_against_the_road_beyond_its_rim(seed):
    scene, points = raised_lid_holding_the_road(seed)  # before: normal, a cover 0.01 cm (against its own plane)
    result, cover, error = cover_and_error(scene, points)
    assert result.status == "abnormal"
    assert error < 0.08, (cover.height_m, error)


@pytest.mark.parametrize(("seed", "index", "partial", "bound"), [
    (321, 87, False, 0.05),  # a square lid sunk 7.9 cm from 0.62 m, road in strips at the sides (17 % of the
                             # points): read 39.3 cm
    (2026, 100, True, 0.08),  # a lid 4.4 cm up from 0.65 m, 28 % of it out of view, the road and frame beyond
                              # its rim on one side: read 0.03 cm, normal
])
def test_the_generalisation_sets_lids_filling_a_low_view(generalisation, seed, index, partial, bound):
    _kind, camera, scene, s = generalisation.scene_setup(index, seed)
    points, _ = generalisation.render(scene, camera, s)
    result, cover, error = cover_and_error(scene, points)
    assert result.status == "abnormal" and cover.partial == partial
    assert error < bound, (cover.height_m, error)


def test_degenerate_planes_do_not_break_the_road_choice():
    from manholescan.methods.robust import hull_share, road_around_lid, span_m

    line = np.c_[np.linspace(0.0, 0.5, 50), np.zeros(50)]
    square = np.c_[np.repeat([-1.0, 1.0], 2), np.tile([-1.0, 1.0], 2)]
    assert span_m(line) == pytest.approx(0.5)
    assert span_m(line[:2]) == 0.0
    assert hull_share(line, square) == 0.0  # a line encloses nothing
    assert hull_share(square, line) == 1.0
    assert not road_around_lid(line, square, CFG)
    assert road_around_lid(2.0 * square, 0.3 * square, CFG)

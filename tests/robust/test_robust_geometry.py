"""The robust method on exact geometry: a tilted lid's tilt, a square lid's side, heights from planes."""

import numpy as np
import pytest

from manholescan.config import Config
from manholescan.methods.result import FoundObject
from manholescan.methods.robust import decide_robust, run_robust

CFG = Config(method="robust")


def road(spacing=0.004, half=0.7, noise=0.0005, seed=0):
    """A z-up road patch (heights in z), sampled on a grid with a little noise."""
    g = np.arange(-half, half, spacing)
    x, y = np.meshgrid(g, g)
    z = np.random.default_rng(seed).normal(0, noise, x.shape)
    return x.ravel(), y.ravel(), z.ravel()


def cloud(x, y, z):
    return np.c_[x, y, z]


def test_tilted_lid_tilt_within_0_2_degree_and_height_from_the_plane():
    x, y, z = road()
    centre, radius, tilt = np.array([0.05, -0.03]), 0.32, 3.0
    inside = np.hypot(x - centre[0], y - centre[1]) <= radius
    z = z.copy()
    z[inside] += -0.01 + np.tan(np.radians(tilt)) * (x[inside] - centre[0])  # lower towards -x
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    cover = [o for o in result.objects if o.type == "manhole_cover"]
    assert cover, [o.type for o in result.objects]
    c = cover[0]
    assert abs(c.tilt_deg - tilt) < 0.2
    rise = np.tan(np.radians(tilt)) * radius
    truth = max(0.0, -0.01 + rise) + max(0.0, 0.01 + rise)
    assert abs(c.height_m - truth) < 0.002
    assert abs(c.radius_m - radius) / radius < 0.01
    # the lid goes down towards -x: azimuth 180 degrees in the plane frame (x kept, z up)
    assert abs(((c.tilt_azimuth_deg - 180.0) + 180) % 360 - 180) < 5.0


def test_square_lid_side_within_1_percent():
    x, y, z = road()
    side = 0.6
    inside = (np.abs(x - 0.02) <= side / 2) & (np.abs(y + 0.04) <= side / 2)
    z = z.copy()
    z[inside] -= 0.04
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    cover = [o for o in result.objects if o.type == "manhole_cover"]
    assert cover and cover[0].shape == "square"
    assert abs(cover[0].side_m - side) / side < 0.01
    assert abs(cover[0].height_m - 0.04) < 0.001
    assert result.status == "abnormal"


def test_sunk_circle_measured_from_fitted_planes_not_extremes():
    x, y, z = road(noise=0.002, seed=3)
    inside = np.hypot(x, y) <= 0.3
    z = z.copy()
    z[inside] -= 0.035
    z[np.flatnonzero(inside)[:3]] -= 0.05  # three deep pixels: an extremes-based height would jump
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    assert (result.status, result.anomaly_type) == ("abnormal", "manhole_cover")
    assert abs(result.height_m - 0.035) < 0.0007
    c = result.objects[0]
    assert c.uncertainty_m is not None and 0 < c.uncertainty_m < 0.003
    np.testing.assert_allclose(c.centre[:2], [0.0, 0.0], atol=0.01)


def test_irregular_pit_is_other():
    x, y, z = road(seed=4)
    angle = np.arctan2(y - 0.1, x)
    r = np.hypot(x, y - 0.1)
    edge = 0.18 * (1 + 0.35 * np.sin(3 * angle) + 0.2 * np.cos(7 * angle))
    z = z.copy()
    z[r <= edge] -= 0.05
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    assert (result.status, result.anomaly_type) == ("abnormal", "other")


@pytest.mark.parametrize(("sag_m", "kind"), [(0.014, "other"), (0.0, "manhole_cover")])
def test_a_round_pit_whose_floor_bowls_is_not_a_lid(sag_m, kind):
    # a pit of a lid's size and outline, 4 cm deep at its centre: with its floor 1.4 cm higher at the edge (a
    # bowl) it is no rigid lid (the covers of seven sets dish by at most 4.4 mm) and is measured on its floor;
    # flat, it is a sunk lid's shape. Before, the bowl read a cover 3.4 cm (a plane through it)
    x, y, z = road(seed=6)
    r = np.hypot(x, y - 0.1)
    z = z.copy()
    z[r <= 0.25] += -0.04 + sag_m * (r[r <= 0.25] / 0.25) ** 2
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    assert (result.status, result.anomaly_type) == ("abnormal", kind)
    assert abs(result.height_m - 0.04) < 0.003, result.height_m


def test_flat_road_is_normal_none():
    x, y, z = road(noise=0.002, seed=5)
    result = run_robust(cloud(x, y, z + 0.01 * x), CFG, z_up=True)  # 1 % cross slope
    assert (result.status, result.anomaly_type) == ("normal", "none")


@pytest.mark.parametrize("offset", [-0.02, 0.02])
def test_sign_of_the_offset(offset):
    x, y, z = road(seed=6)
    inside = np.hypot(x, y) <= 0.3
    z = z.copy()
    z[inside] += offset
    c = run_robust(cloud(x, y, z), CFG, z_up=True).objects[0]
    assert np.sign(c.mean_offset_m) == np.sign(offset)
    assert abs(c.mean_offset_m - offset) < 0.0005


@pytest.mark.parametrize(("kind", "offset_m", "undulation_m"),
                         [("cover", -0.035, 0.0), ("cover", 0.02, 0.0), ("cover", -0.035, 0.004), ("cover", 0.02, 0.004),
                          ("square_cover", -0.035, 0.004), ("square_cover", 0.02, 0.0)])
def test_one_cover_seen_from_two_mounts_gives_heights_within_2_mm(kind, offset_m, undulation_m):
    from dataclasses import replace

    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene
    from manholescan.simulate.scene import aim_point

    low, high = Camera(height_m=0.9, pitch_deg=65.0, roll_deg=1.0), Camera(height_m=1.25, pitch_deg=85.0, roll_deg=-2.0)
    size = {"radius_m": 0.31} if kind == "cover" else {"side_m": 0.62}
    scene_a = make_scene(kind, np.random.default_rng(5), camera=low, offset_m=offset_m,
                         undulation_amplitude_m=undulation_m, **size)
    (ax, ay), (bx, by) = aim_point(low, scene_a), aim_point(high, scene_a)
    # the cover and the road's undulation move together, under the second camera's aim
    ox, oy = scene_a.undulation_origin_xy
    scene_b = replace(scene_a, obj=scene_a.obj.moved(bx - ax, by - ay), camera=high,
                      undulation_origin_xy=(ox + bx - ax, oy + by - ay))
    assert scene_a.truth()["true_height_cm"] == pytest.approx(scene_b.truth()["true_height_cm"], abs=1e-6)
    heights = []
    for scene in (scene_a, scene_b):
        points, _ = simulate_points(scene, rng=np.random.default_rng(1))
        result = run_robust(points, CFG)
        assert result.anomaly_type == "manhole_cover"
        heights.append(result.height_m)
    assert abs(heights[0] - heights[1]) < 0.002, heights
    assert abs(heights[0] - scene_a.truth()["true_height_cm"] / 100) < 0.002


def test_a_lid_whose_road_ring_the_view_cuts_reports_that_in_its_uncertainty():
    """A low mount sees a square's road ring on 290 degrees only: on a 4 mm undulating road its height reads
    2.9 mm low (the ring's tilt from the part seen), which the uncertainty must cover (it was 0.6 mm)."""
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    low = Camera(height_m=0.9, pitch_deg=65.0, roll_deg=1.0)
    scene = make_scene("square_cover", np.random.default_rng(5), camera=low, offset_m=0.02, side_m=0.62,
                       undulation_amplitude_m=0.004)
    result = run_robust(simulate_points(scene, rng=np.random.default_rng(1))[0], CFG)
    cover = next(o for o in result.objects if o.type == "manhole_cover")
    assert not cover.partial  # the lid itself is in view
    error = abs(cover.height_m - scene.truth()["true_height_cm"] / 100)
    assert error > 0.002  # the case this is about
    assert error <= cover.uncertainty_m < 2 * error


@pytest.mark.parametrize("offset_m", [-0.02, -0.003, 0.015])
def test_noisy_rim_gives_diameter_within_1_percent_and_centre_within_1_cm(offset_m):
    """Depth noise pushes lid points outwards along slanted rays; the rim must not grow with it."""
    from manholescan.io import Cloud
    from manholescan.pipeline import inspect_cloud
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    camera = Camera(height_m=1.1, pitch_deg=62.0)
    scene = make_scene("cover", np.random.default_rng(11), camera=camera, offset_m=offset_m, radius_m=0.32,
                       undulation_amplitude_m=0.0)
    points, _ = simulate_points(scene, rng=np.random.default_rng(2))
    report = inspect_cloud(Cloud(points), CFG).report
    covers = [o for o in report.objects if o.type == "manhole_cover"]
    assert covers and covers[0].shape == "circle", [o.type for o in report.objects]
    truth = scene.truth()
    assert abs(covers[0].radius_m - truth["radius_m"]) / truth["radius_m"] < 0.01
    centre = np.array([truth["cover_cx_m"], truth["cover_cy_m"], truth["cover_cz_m"]])
    assert np.linalg.norm(np.array(covers[0].centre_m) - centre) < 0.01


def test_outline_cells_of_a_rotated_square_and_a_circle():
    from manholescan.methods.result import FoundObject
    from manholescan.methods.robust import outline_cells
    from manholescan.segment.grid import HeightGrid

    grid = HeightGrid(np.zeros(2), 0.01, np.zeros((100, 100)), np.ones((100, 100), dtype=np.int64),
                      np.zeros(0, dtype=np.int64))
    centre, a = np.array([0.5, 0.5]), np.radians(20.0)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    corners = centre + (np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * 0.2) @ rot.T

    def cover(**kw):
        return FoundObject(index=np.zeros(0, dtype=np.int64), type="manhole_cover", height_m=0.0, highest_m=0.0,
                           lowest_m=0.0, centre=np.r_[centre, 0.0], **kw)

    square = outline_cells(grid, cover(radius_m=0.2, polygon=corners))
    assert abs(square.sum() - 1600) <= 16  # 0.4 m x 0.4 m in 1 cm cells, to a cell along the edges
    assert square[50, 50] and square[50, 69] and not square[50, 74]  # along y: inside at 0.19 m, out at 0.24 m
    circle = outline_cells(grid, cover(radius_m=0.3))
    assert abs(circle.sum() - np.pi * 30**2) <= 30


def test_a_low_resolution_frame_gets_larger_cells_and_still_finds_the_cover():
    """160 x 120 pixels put ~2 points in a 1 cm cell: the cells grow until a mean has a few points."""
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    camera = Camera(width=160, height=120, fx=142.5, fy=142.5, cx=79.5, cy=59.5)
    scene = make_scene("cover_sunk", np.random.default_rng(3), camera=camera)
    points, _ = simulate_points(scene, camera, np.random.default_rng(1))
    result = run_robust(points, CFG)
    truth = scene.truth(camera)
    assert result.anomaly_type == "manhole_cover"
    assert abs(result.height_m - truth["true_height_cm"] / 100) < 0.002
    assert len(points) / result.counts["cells"] >= 0.75 * CFG.robust_min_points_per_cell  # ~2 in 1 cm cells


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_near_flush_lid_seen_from_above_is_found_by_its_gap_walls(seed, monkeypatch):
    """Straight down, the camera looks outwards across the gap: only its walls show, within cells."""
    from dataclasses import replace

    from manholescan.methods import robust

    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    camera = Camera(height_m=0.85, pitch_deg=90.0, roll_deg=0.5)
    scene = make_scene("cover_flush", np.random.default_rng(seed), camera=camera, offset_m=-0.004,
                       gap_width_m=0.007, radius_m=0.33)
    points, _ = simulate_points(scene, camera, np.random.default_rng(seed))
    truth = scene.truth(camera)
    result = run_robust(points, CFG)
    assert result.anomaly_type == "manhole_cover", [o.type for o in result.objects]
    assert abs(result.height_m - truth["true_height_cm"] / 100) < 0.0015
    cover = next(o for o in result.objects if o.type == "manhole_cover")
    assert abs(cover.radius_m - truth["radius_m"]) / truth["radius_m"] < 0.02
    # without the gap walls the map's trough ring still shows this lid; without it, the trough's depth
    # summed along the ring; without that, the step at its edge (the last search); without all four, nothing does
    no_walls = replace(CFG, robust_gap_sigmas=1e6)
    assert run_robust(points, no_walls).anomaly_type == "manhole_cover"
    monkeypatch.setattr(robust, "_cover_from_gap_ring", lambda *args, **kwargs: None)
    faint = run_robust(points, no_walls)
    assert faint.anomaly_type == "manhole_cover"
    assert abs(faint.height_m - truth["true_height_cm"] / 100) < 0.0015
    # its circle is the trough's: the gap's (seeds 0, 2: radius 0.330) or the frame's outer edge (seed 1: 0.400);
    # either way its centre is within 1 cm of the lid's (seed 1: 9.9 mm)
    found = next(o for o in faint.objects if o.type == "manhole_cover")
    lid_centre = np.array([truth["cover_cx_m"], truth["cover_cy_m"], truth["cover_cz_m"]])
    assert np.hypot(*(found.centre[:2] - (faint.rotation @ lid_centre + faint.translation)[:2])) < 0.01
    assert np.hypot(*(cover.centre[:2] - (result.rotation @ lid_centre + result.translation)[:2])) < 0.002
    monkeypatch.setattr(robust, "_cover_from_trough_ring", lambda *args, **kwargs: None)
    # the step at the lid's edge (4 mm down) still shows it
    assert run_robust(points, no_walls).anomaly_type == "manhole_cover"
    monkeypatch.setattr(robust, "_cover_from_step_ring", lambda *args, **kwargs: None)
    assert run_robust(points, no_walls).anomaly_type != "manhole_cover"


def test_deep_point_cells_marks_a_wall_inside_cells_not_the_noise():
    from manholescan.segment.grid import cell_std, deep_point_cells, height_grid, local_noise

    rng = np.random.default_rng(4)
    x, y = rng.uniform(0, 0.4, 40_000), rng.uniform(0, 0.4, 40_000)
    h = rng.normal(0.0, 0.002, len(x))
    wall = (x > 0.2) & (x < 0.204)  # a 4 mm wide strip whose points run 3 cm down
    h[wall] = -rng.uniform(0.0, 0.03, wall.sum())
    grid = height_grid(x, y, h, cell_m=0.01)
    member = np.ones(len(x), dtype=bool)
    std = cell_std(grid, h, member)
    noise = local_noise(std)
    assert 0.0015 < np.median(noise) < 0.0025
    deep = deep_point_cells(grid, h, member, np.maximum(0.008, 4.0 * noise), std)
    assert deep[20].all()  # the column of cells holding the wall
    assert deep.sum() - deep[20].sum() <= 2  # noise at 4 sigma: (almost) nothing else


@pytest.mark.parametrize("seed", [1, 3])
def test_cover_centre_is_on_the_lid_when_the_lid_fills_a_low_view(seed):
    """The centre's height is the lid's over the global road refit, not its offset over the local ring."""
    from manholescan.io import Cloud
    from manholescan.pipeline import inspect_cloud
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    camera = Camera(width=320, height=240, fx=285.0, fy=285.0, cx=159.5, cy=119.5, height_m=0.63, pitch_deg=59.0)
    scene = make_scene("cover_sunk", np.random.default_rng(seed), camera=camera, offset_m=-0.021, radius_m=0.32,
                       gap_width_m=0.0, frame_width_m=0.03)
    # (the seed: a road whose border refit and ring plane differ by ~1 cm under the lid)
    points, _ = simulate_points(scene, camera, np.random.default_rng(3))
    report = inspect_cloud(Cloud(points), CFG).report
    cover = next(o for o in report.objects if o.type == "manhole_cover")
    truth = scene.truth(camera)
    centre = np.array([truth["cover_cx_m"], truth["cover_cy_m"], truth["cover_cz_m"]])
    assert np.linalg.norm(np.array(cover.centre_m) - centre) < 0.005  # was 9-13 mm off along the normal


def correlated_road(sigma_m, corr_m, seed, spacing=0.004, half=0.7):
    """A z-up road patch whose depth noise is correlated over corr_m (a far, noisier sensor's cell means)."""
    from scipy import ndimage

    x, y, _ = road(spacing=spacing, half=half, noise=0.0, seed=seed)
    n = int(round(2 * half / spacing))
    field = ndimage.gaussian_filter(np.random.default_rng(seed).normal(size=(n, n)), corr_m / spacing)
    field *= sigma_m / field.std()
    return x, y, field.ravel()


def test_noise_that_does_not_average_out_raises_the_thresholds():
    """Correlated noise (6 mm, over 2 cm) on a bare road is not an object; a 5 cm sunk lid on it is still a cover."""
    from dataclasses import replace

    x, y, z = correlated_road(0.006, 0.02, seed=1)
    fixed = replace(CFG, robust_noise_sigmas=1e-6)  # the fixed 8 mm / 6 mm thresholds alone
    assert run_robust(cloud(x, y, z), fixed, z_up=True).status == "abnormal"  # noise blobs read over 3 cm
    bare = run_robust(cloud(x, y, z), CFG, z_up=True)
    assert bare.status == "normal" and bare.anomaly_type == "none", [(o.type, o.height_m) for o in bare.objects]
    lid = np.hypot(x - 0.03, y + 0.02) <= 0.3
    z = z.copy()
    z[lid] -= 0.05
    sunk = run_robust(cloud(x, y, z), CFG, z_up=True)
    assert sunk.anomaly_type == "manhole_cover", [(o.type, o.height_m) for o in sunk.objects]
    assert abs(sunk.height_m - 0.05) < 0.003
    assert run_robust(cloud(x, y, z), fixed, z_up=True).anomaly_type != "manhole_cover"


def test_a_lid_under_the_noise_scaled_threshold_is_found_against_the_cells_own_noise():
    """Slow unevenness (4 mm over 15 cm) raises the border noise, not the cells' own: a 1.1 cm square lid is still a cover."""
    x, y, z = correlated_road(0.004, 0.15, seed=0)
    z = z + np.random.default_rng(100).normal(0, 0.001, z.shape)
    lid = (np.abs(x - 0.03) <= 0.3) & (np.abs(y + 0.02) <= 0.3)
    z[lid] = 0.011 + np.random.default_rng(200).normal(0, 0.001, lid.sum())
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    others = [o for o in result.objects if o.type == "other"]
    # the border noise puts the off-road threshold above the lid (old code: `none`, the lid in pieces)
    assert others and all(CFG.robust_noise_sigmas * o.noise_m > 0.011 for o in others)
    cover = [o for o in result.objects if o.type == "manhole_cover"]
    assert cover and cover[0].shape == "square", [(o.type, o.shape, o.height_m) for o in result.objects]
    assert abs(cover[0].side_m - 0.6) / 0.6 < 0.02
    assert abs(cover[0].height_m - 0.011) < 0.003  # the road ring's own unevenness is +-4 mm
    assert result.anomaly_type == "manhole_cover" and result.status == "normal"


def test_cell_scatter_leaves_out_the_slow_shape_of_the_surface():
    from manholescan.segment.grid import cell_scatter

    rng = np.random.default_rng(3)
    i, j = np.meshgrid(np.arange(120), np.arange(100), indexing="ij")
    noise = rng.normal(0, 0.001, i.shape)
    wave = 0.006 * np.sin(2 * np.pi * i / 150.0) + 0.004 * np.cos(2 * np.pi * j / 110.0)  # metre waves, 1 cm cells
    valid = rng.random(i.shape) > 0.1
    everywhere = np.ones_like(valid)
    assert cell_scatter(noise + wave, valid, everywhere) == pytest.approx(0.001, rel=0.1)
    assert cell_scatter(noise, valid, everywhere) == pytest.approx(0.001, rel=0.1)
    assert np.std(noise + wave) > 0.004  # what one plane's residuals would give
    assert cell_scatter(noise, valid, np.zeros_like(valid)) == 0.0


def test_a_small_lid_of_440_mm_is_a_cover():
    x, y, z = road(noise=0.001, seed=2)
    inside = np.hypot(x, y) <= 0.22
    z = z.copy()
    z[inside] -= 0.03
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    assert result.anomaly_type == "manhole_cover"
    assert abs(result.objects[0].radius_m - 0.22) / 0.22 < 0.01


def test_noise_blobs_of_a_far_road_are_within_its_noise_and_do_not_decide():
    """Blobs a few road sigmas high and a few cells across are noise; a 4 cm box on the same road is not."""
    from dataclasses import replace

    x, y, z = correlated_road(0.009, 0.03, seed=5)
    no_test = replace(CFG, robust_other_sigmas=1e-6)
    blobs = run_robust(cloud(x, y, z), no_test, z_up=True)
    assert blobs.status == "abnormal" and blobs.anomaly_type == "other"
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    assert result.status == "normal", [(o.type, o.height_m, o.noise_m) for o in result.objects]
    assert result.objects and all(o.within_noise for o in result.objects)
    box = (np.abs(x - 0.1) < 0.15) & (np.abs(y + 0.1) < 0.12)
    z = z.copy()
    z[box] += 0.08
    with_box = run_robust(cloud(x, y, z), CFG, z_up=True)
    assert with_box.status == "abnormal" and with_box.anomaly_type == "other"
    assert abs(with_box.height_m - 0.08) < 0.03  # its top and the road each carry 9 mm of noise


def test_a_pothole_a_third_of_a_lid_under_five_road_sigmas_is_not_noise():
    """Noise blobs are a few cells across; a pit of 0.049 m^2 (a quarter of the smallest lid is 0.031) 4 cm
    deep on the far road of the test above is real, though under 5 of its sigmas (it was within the noise:
    smaller than a lid)."""
    x, y, z = correlated_road(0.009, 0.03, seed=5)
    pit = np.hypot(x - 0.1, y + 0.1) <= 0.125
    z = z.copy()
    z[pit] -= 0.04
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    found = max((o for o in result.objects if o.type == "other"), key=lambda o: len(o.index))
    assert found.height_m < CFG.robust_other_sigmas * found.noise_m  # under the sigma test, yet not noise
    assert not found.within_noise and result.status == "abnormal" and result.anomaly_type == "other"
    assert abs(result.height_m - 0.04) < 0.015  # its floor and the road each carry 9 mm of correlated noise


@pytest.mark.parametrize(("rise_m", "searched"), [(0.015, True), (0.045, False)])
def test_the_gap_ring_search_runs_beside_objects_under_3_cm_only(monkeypatch, rise_m, searched):
    """An object that would decide (over 3 cm, not within the noise) stops the search for a lid by its gap ring
    alone (its outline is a trough too); one under 3 cm does not (a low lid's own region, read as other)."""
    from manholescan.methods import robust

    x, y, z = road(noise=0.001, seed=3)
    box = (np.abs(x - 0.1) < 0.06) & (np.abs(y + 0.1) < 0.06)
    z = z.copy()
    z[box] += rise_m
    calls = []
    ring = robust._cover_from_gap_ring
    monkeypatch.setattr(robust, "_cover_from_gap_ring", lambda *a, **k: calls.append(1) or ring(*a, **k))
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    assert [o.type for o in result.objects] == ["other"] and not result.objects[0].within_noise
    assert bool(calls) is searched


def test_square_lid_with_a_patch_of_no_data_at_its_edge_is_still_a_square():
    """A dark or specular patch where the camera saw nothing is not a hole in the lid."""
    x, y, z = road(noise=0.001, seed=6)
    side = 0.6
    inside = (np.abs(x) <= side / 2) & (np.abs(y) <= side / 2)
    z = z.copy()
    z[inside] -= 0.04
    # two 24 cm patches of no data across two edges: an eighth of the lid unseen
    seen = (np.hypot(x - side / 2, y - 0.05) > 0.12) & (np.hypot(x + 0.08, y + side / 2) > 0.12)
    result = run_robust(cloud(x[seen], y[seen], z[seen]), CFG, z_up=True)
    cover = [o for o in result.objects if o.type == "manhole_cover"]
    assert cover and cover[0].shape == "square", [(o.type, o.shape) for o in result.objects]
    assert abs(cover[0].height_m - 0.04) < 0.001


def test_an_object_within_the_noise_is_reported_as_such():
    import json
    from dataclasses import replace

    from manholescan.io import Cloud
    from manholescan.pipeline import inspect_cloud
    from manholescan.report.write import report_json, summary_text

    x, y, z = correlated_road(0.009, 0.03, seed=5)
    inspection = inspect_cloud(Cloud(cloud(x, y, z)), replace(CFG, up="z"))
    objects = json.loads(report_json(inspection))["objects"]
    assert objects and all(o["within_noise"] is True and o["road_noise_cm"] > 0.5 for o in objects)
    assert inspection.report.status == "normal"
    assert "within the noise of the road around it" in summary_text(inspection)


@pytest.mark.parametrize("seed", [0, 3])
def test_deep_sunk_lid_seen_obliquely_keeps_its_diameter(seed):
    """The road's near edge hides a band of a 7 cm sunk lid: that side's visible edge is not the rim."""
    from manholescan.io import Cloud
    from manholescan.pipeline import inspect_cloud
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    camera = Camera(height_m=1.1, pitch_deg=58.0)
    scene = make_scene("cover_sunk", np.random.default_rng(seed), camera=camera, offset_m=-0.07, radius_m=0.32,
                       gap_width_m=0.006, undulation_amplitude_m=0.0)
    points, _ = simulate_points(scene, camera, np.random.default_rng(seed))
    cover = next(o for o in inspect_cloud(Cloud(points), CFG).report.objects if o.type == "manhole_cover")
    truth = scene.truth(camera)
    assert abs(cover.radius_m / truth["radius_m"] - 1) < 0.005  # was 0.85-0.95 % small


def _rim_sectors():
    """The middles of a 0.3 m lid's 72 rim sectors about the origin (as ``refine_circle_on_points`` reads them),
    with their outward normals and angles."""
    from manholescan.detect.rim import _sector_rim

    rim, outward = _sector_rim(np.zeros(2), 0.3, 72)
    return rim, outward, np.arctan2(outward[:, 1], outward[:, 0])


def test_occluded_sectors_face_the_camera_on_a_sunk_lid_only():
    from manholescan.detect.rim import occluded_rim

    camera = np.array([0.0, -1.0, 1.0])  # 1 m behind the lid's centre along -y, 1 m above the road
    rim, outward, angle = _rim_sectors()

    def flat(xy):
        return np.zeros(len(xy))

    sunk = occluded_rim(camera, rim, outward, lambda xy: np.full(len(xy), 0.05), flat)
    assert sunk.any() and np.all(np.sin(angle[sunk]) < 0)  # only the rim's half towards the camera
    raised = occluded_rim(camera, rim, outward, lambda xy: np.full(len(xy), -0.05), flat)
    assert not raised.any()


def test_shadowed_sectors_face_away_from_the_camera_on_a_raised_lid_only():
    from manholescan.detect.rim import shadowed_rim

    camera = np.array([0.0, -1.0, 1.0])  # 1 m behind the lid's centre along -y, 1 m above the road
    rim, outward, angle = _rim_sectors()

    def flat(xy):
        return np.zeros(len(xy))

    def shadowed(lift_m, reach_m):
        return shadowed_rim(camera, rim, outward, lambda xy: np.full(len(xy), lift_m), flat, reach_m=reach_m)

    raised = shadowed(0.05, 0.01)
    away = np.einsum("ij,ij->i", outward, camera[:2] - rim) < 0
    assert raised.any() and np.all(away[raised])  # only where the rim faces away from the camera
    # the shadow beyond the far rim: 5 cm lift x 1.3 m out / 0.95 m above the lid = 6.8 cm
    assert raised[np.argmin(np.abs(angle - np.pi / 2))]
    assert not shadowed(0.05, 0.07).any()
    assert not shadowed(-0.05, 0.01).any()


@pytest.mark.parametrize("seed", [5, 6])
def test_raised_square_lid_keeps_its_side_where_its_far_sides_end_in_their_shadow(seed):
    """A lid 7 cm up hides the road beyond its far sides: where its points end there is the rim (was +1.3 %)."""
    from manholescan.io import Cloud
    from manholescan.pipeline import inspect_cloud
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    camera = Camera(height_m=1.0, pitch_deg=65.0)
    scene = make_scene("square_cover", np.random.default_rng(seed), camera=camera, offset_m=0.07, side_m=0.55,
                       tilt_deg=0.0, undulation_amplitude_m=0.0)
    points, _ = simulate_points(scene, rng=np.random.default_rng(8))
    covers = [o for o in inspect_cloud(Cloud(points), CFG).report.objects if o.type == "manhole_cover"]
    assert covers and covers[0].shape == "square", [(o.type, o.shape) for o in covers]
    truth = scene.truth()
    assert abs(covers[0].side_m - truth["side_m"]) / truth["side_m"] < 0.005
    centre = np.array([truth["cover_cx_m"], truth["cover_cy_m"], truth["cover_cz_m"]])
    assert np.linalg.norm(np.array(covers[0].centre_m) - centre) < 0.005


def test_a_crack_in_a_pits_floor_is_bridged():
    """A 1 cm wide, 5 cm deep crack across a 2 cm deep pit is not the pit's depth: a tyre bridges it."""
    x, y, z = road(noise=0.001, seed=7)
    pit = (np.abs(x - 0.05) < 0.15) & (np.abs(y) < 0.12)
    z = z.copy()
    z[pit] -= 0.02
    z[pit & (np.abs(y - 0.01) < 0.005)] -= 0.03
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    assert result.anomaly_type == "other" and result.status == "normal", [(o.type, o.height_m) for o in result.objects]
    pits = [o for o in result.objects if o.type == "other"]
    assert pits and abs(max(o.height_m for o in pits) - 0.02) < 0.002


@pytest.mark.parametrize(("height_m", "within_noise", "shape", "decision"), [
    (0.04, False, "irregular", ("abnormal", "other")),
    (0.02, False, "irregular", ("normal", "other")),  # a 2 cm pothole: normal, and a pothole
    (0.006, False, "irregular", ("normal", "none")),  # under 1 cm: a road's texture or a rut
    (0.02, True, "irregular", ("normal", "none")),  # no taller than the road's noise
    (0.12, False, "kerb", ("normal", "none")),  # the step to the footway
])
def test_an_other_object_types_a_normal_frame_from_1_cm(height_m, within_noise, shape, decision):
    obj = FoundObject(index=np.zeros(0, dtype=np.int64), type="other", height_m=height_m, highest_m=height_m,
                      lowest_m=0.0, centre=np.zeros(3), shape=shape, within_noise=within_noise)
    status, kind, value = decide_robust([obj], CFG)
    assert (status, kind) == decision
    counted = not within_noise and shape != "kerb"  # the frame's height: the object's, where it counts
    assert value == pytest.approx(height_m if counted else 0.0)
    assert decide_robust([], CFG) == ("normal", "none", 0.0)


@pytest.mark.parametrize("seed", [0, 1])
def test_near_flush_lid_with_its_frame_at_lid_level_keeps_its_diameter(seed):
    """Where a sector shows no end of the lid (an unseen gap), the frame at lid level is not counted as lid."""
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    camera = Camera(height_m=1.0, pitch_deg=70.0)
    scene = make_scene("cover_flush", np.random.default_rng(seed), camera=camera, offset_m=-0.003, gap_width_m=0.006,
                       radius_m=0.31, frame_offset_m=0.0, undulation_amplitude_m=0.0)
    points, _ = simulate_points(scene, camera, np.random.default_rng(seed))
    result = run_robust(points, CFG)
    cover = next(o for o in result.objects if o.type == "manhole_cover")
    assert abs(cover.radius_m / scene.truth(camera)["radius_m"] - 1) < 0.01  # was 2.4-2.5 % large


@pytest.mark.parametrize("sigma_m", [0.002, 0.007, 0.009])
def test_rim_keeps_its_diameter_under_depth_noise_of_several_millimetres(sigma_m):
    """Per-point noise of 7-9 mm (a far road, grazing incidence) ended rim sectors inside the lid: 2-3 % small."""
    g = np.arange(-0.7, 0.7, 0.003)
    x, y = (v.ravel() for v in np.meshgrid(g, g))
    z = np.random.default_rng(11).normal(0, sigma_m, x.size)
    r = np.hypot(x - 0.02, y + 0.01)
    z[r <= 0.30] -= 0.02  # a lid sunk 2 cm in a 1 cm gap 5 cm deep
    z[(r > 0.30) & (r <= 0.31)] -= 0.05
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    circle = [o for o in result.objects if o.type == "manhole_cover" and o.shape == "circle"]
    assert circle, [(o.type, o.shape) for o in result.objects]
    assert abs(circle[0].radius_m - 0.30) / 0.30 < 0.005  # old code: -1.9 % at 7 mm, -2.8 % at 9 mm
    centre = result.rotation @ np.array([0.02, -0.01, -0.02]) + result.translation  # in the plane frame
    np.testing.assert_allclose(circle[0].centre[:2], centre[:2], atol=0.003)


@pytest.mark.parametrize("shape", ["circle", "square"])
def test_raised_lid_whose_edge_the_sensor_blurs_keeps_its_size(shape):
    """A lid 2 cm up whose edge is a ramp (a Gaussian blur of 4 mm: a matching window, mixed pixels): its rim is
    the ramp's half height, not where the points fall 3 mm below its top (old code: -1.4 % and -1.5 %)."""
    from scipy.special import erf

    rng = np.random.default_rng(0)
    x, y = rng.uniform(-0.7, 0.7, (2, 220_000))
    if shape == "circle":
        beyond, size = np.hypot(x - 0.02, y + 0.01) - 0.30, 0.30
    else:
        beyond, size = np.maximum(np.abs(x - 0.02), np.abs(y + 0.01)) - 0.28, 0.56
    z = 0.01 * (1 - erf(beyond / (np.sqrt(2) * 0.004))) + rng.normal(0, 0.0015, x.size)
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    lid = [o for o in result.objects if o.type == "manhole_cover" and o.shape == shape]
    assert lid, [(o.type, o.shape) for o in result.objects]
    measured = lid[0].radius_m if shape == "circle" else lid[0].side_m
    assert abs(measured / size - 1) < 0.005


@pytest.mark.parametrize("seed", [0, 6])
def test_slightly_raised_lid_seen_obliquely_keeps_its_diameter(seed):
    """Beyond the far rim of a lid 5 mm up, seen at 56 degrees, the gap is hidden and the frame lies within the
    lid's tolerance: a sector ended there by noise alone, with the lid's level after it, is not an edge."""
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    camera = Camera(height_m=0.9, pitch_deg=56.0).with_noise(sigma_at_1m_m=0.0025)
    scene = make_scene("cover_flush", np.random.default_rng(seed), camera=camera, offset_m=0.005, gap_width_m=0.0075,
                       relief_m=0.002, frame_width_m=0.065, radius_m=0.30, frame_offset_m=0.0)
    points, _ = simulate_points(scene, camera, np.random.default_rng(seed))
    result = run_robust(points, CFG)
    circle = [o for o in result.objects if o.type == "manhole_cover" and o.shape == "circle"]
    assert circle, [(o.type, o.shape) for o in result.objects]
    assert abs(circle[0].radius_m / scene.truth(camera)["radius_m"] - 1) < 0.01  # old code: +1.54 / +1.50 %


def test_frame_at_the_road_level_is_not_the_lid_beyond_a_hidden_gap():
    """A lid 8 mm down in a 5 mm gap, seen at 57.5 deg from 1.07 m (the standard benchmark's scene_0068):
    beyond its far rim the gap is hidden and the frame, at the road's level, lies within the lid's 1 cm
    tolerance. Points nearer the road's level than the lid's are not the lid's (old code: seed 1 +1.13 %)."""
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    errors = []
    for seed in range(6):
        camera = Camera(height_m=1.07, pitch_deg=57.5).with_noise(sigma_at_1m_m=0.00175)
        scene = make_scene("cover_sunk", np.random.default_rng(seed), camera=camera, offset_m=-0.008, tilt_deg=0.0,
                           gap_width_m=0.0053, gap_depth_m=0.033, relief_m=0.0013, frame_width_m=0.052,
                           radius_m=0.32, frame_offset_m=0.0)
        points, _ = simulate_points(scene, camera, np.random.default_rng(seed))
        circle = [o for o in run_robust(points, CFG).objects if o.type == "manhole_cover" and o.shape == "circle"]
        assert circle, seed
        errors.append(circle[0].radius_m / scene.truth(camera)["radius_m"] - 1)
    assert max(np.abs(errors)) < 0.01, np.round(100 * np.array(errors), 2)


def test_rim_ends_at_the_lid_not_at_the_frame_wall_beyond_an_unseen_gap():
    """Seen from above, a deep 8 mm gap returns nothing and the frame's wall beyond it passes through the lid's
    level: the lid's extent is counted up to its last points, not up to that wall (old code: +0.6-0.7 %)."""
    rng = np.random.default_rng(0)
    x, y, z = road(spacing=0.003, noise=0.0015)
    r = np.hypot(x - 0.02, y + 0.01)
    z[r <= 0.33] -= 0.02
    seen = ~((r > 0.33) & (r <= 0.338))
    t = rng.uniform(0, 2 * np.pi, 4000)
    wall = np.c_[0.02 + 0.338 * np.cos(t), -0.01 + 0.338 * np.sin(t), rng.uniform(-0.045, 0.0, t.size)]
    result = run_robust(np.vstack([cloud(x, y, z)[seen], wall]), CFG, z_up=True)
    circle = [o for o in result.objects if o.type == "manhole_cover" and o.shape == "circle"]
    assert circle, [(o.type, o.shape) for o in result.objects]
    assert abs(circle[0].radius_m / 0.33 - 1) < 0.003


def _correlated_noise_patch(seed, *, lid, sigma_m=0.011):
    """A z-up road whose depth noise is correlated over ~5 mm (sigma_m of it, plus 3 mm white), optionally
    with a lid 1.2 cm sunk in an 8 mm gap: a cell mean keeps most of that noise."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    g = np.arange(-0.75, 0.75, 0.003)
    x, y = np.meshgrid(g, g)
    field = ndimage.gaussian_filter(rng.normal(0, 1, x.shape), 1.5)
    z = field * sigma_m / field.std() + rng.normal(0, 0.003, x.shape)
    x, y, z = x.ravel(), y.ravel(), z.ravel()
    if lid:
        r = np.hypot(x - 0.03, y + 0.02)
        z[r <= 0.30] -= 0.012
        z[(r > 0.30) & (r <= 0.308)] -= 0.03
    return cloud(x, y, z)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_lid_under_its_cells_own_noise_is_found_on_the_smoothed_map(seed):
    """Cell noise of ~1 cm, correlated over pixels: no cell shows a 1.2 cm lid, its 5 cm mean does (old code: none)."""
    result = run_robust(_correlated_noise_patch(seed, lid=True), CFG, z_up=True)
    circle = [o for o in result.objects if o.type == "manhole_cover" and o.shape == "circle"]
    assert result.anomaly_type == "manhole_cover" and circle, [(o.type, o.shape) for o in result.objects]
    assert abs(result.height_m - 0.012) < 0.002
    assert abs(circle[0].radius_m / 0.30 - 1) < 0.1


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_same_noise_without_a_lid_gives_no_cover(seed):
    result = run_robust(_correlated_noise_patch(seed, lid=False), CFG, z_up=True)
    assert result.anomaly_type == "none" and result.status == "normal", [(o.type, o.height_m) for o in result.objects]


def test_box_mean_averages_the_seen_cells_and_marks_the_squares_mostly_seen():
    from manholescan.segment.grid import box_mean

    values = np.arange(25, dtype=float).reshape(5, 5)
    valid = np.ones((5, 5), dtype=bool)
    valid[0, :] = False
    mean, averaged = box_mean(values, valid, 3, min_share=0.5)
    assert mean[2, 2] == pytest.approx(values[1:4, 1:4].mean())
    assert mean[1, 1] == pytest.approx(values[1:3, 0:3].mean())  # the unseen row is left out, not read as 0
    assert not averaged[0].any() and averaged[2].all()
    assert not averaged[1, 0] and mean[1, 0] == values[1, 0]  # 4 of 9 seen: the cell keeps its own value


def test_trough_cells_marks_a_thin_trough_under_noise_and_only_where_judged():
    from manholescan.segment.grid import trough_cells, trough_depth

    rng = np.random.default_rng(0)
    values = rng.normal(0, 0.002, (80, 80))
    values[:, 40] -= 0.012  # a trough one cell wide, 6 noise sigmas deep
    valid = np.ones(values.shape, dtype=bool)
    allowed = np.zeros(values.shape, dtype=bool)
    allowed[10:70, 10:70] = True
    below, judged = trough_depth(values, valid, allowed, 5)
    marked = trough_cells(below, judged, 3.0)
    assert not (marked & ~judged).any() and not judged[:10].any()
    assert marked[10:70, 40].mean() > 0.9  # the trough, where judged
    assert (marked[10:70, 10:70].sum() - marked[10:70, 40].sum()) < 0.01 * 60 * 60  # noise: a 3 sigma tail
    valid[:, 60:] = False  # a square at the edge of what is seen keeps too few cells: not judged
    _, judged = trough_depth(values, valid, allowed, 5)
    assert not judged[:, 59].any() and judged[20, 50]


def test_a_lid_found_on_the_smoothed_map_has_an_uncertainty_that_covers_its_error():
    """The smoothed cells of a window share their noise; the height's uncertainty still covers its error."""
    errors, uncertainties = [], []
    for seed in range(3):
        result = run_robust(_correlated_noise_patch(seed, lid=True), CFG, z_up=True)
        cover = next(o for o in result.objects if o.type == "manhole_cover")
        errors.append(abs(cover.height_m - 0.012))
        uncertainties.append(cover.uncertainty_m)
    assert all(e <= u for e, u in zip(errors, uncertainties)), (errors, uncertainties)


@pytest.mark.parametrize("seed", [0, 1])
def test_a_lid_at_the_largest_radius_is_a_cover_when_its_cell_circle_reads_a_cell_over(seed):
    """A 0.448 m lid sampled every 8 mm (a low-resolution sensor): its cells grow, and the circle through their
    edges can read over the 0.45 m limit by under a cell; the limit allows that cell (old code: `none` on seed 1)."""
    x, y, z = road(spacing=0.008, half=0.8, noise=0.003, seed=seed)
    r = np.hypot(x - 0.01, y + 0.02)
    z[r <= 0.448] -= 0.028
    z[(r > 0.448) & (r <= 0.466)] -= 0.046
    result = run_robust(cloud(x, y, z), CFG, z_up=True)
    cover = [o for o in result.objects if o.type == "manhole_cover"]
    assert result.anomaly_type == "manhole_cover" and cover, [(o.type, o.shape) for o in result.objects]
    assert abs(cover[0].radius_m / 0.448 - 1) < 0.01


def _trough_noise_road(seed):
    """A z-up road patch under ~1 cm of depth noise correlated over ~5 mm (x, y, z, 3 mm spacing)."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    g = np.arange(-0.75, 0.75, 0.003)
    x, y = np.meshgrid(g, g)
    field = ndimage.gaussian_filter(rng.normal(0, 1, x.shape), 1.5)
    z = field * 0.010 / field.std() + rng.normal(0, 0.002, x.shape)
    return x.ravel(), y.ravel(), z.ravel()


def _trough_ring_patch(seed, *, lid=True, box=False):
    """A z-up road under ~1 cm of depth noise correlated over ~5 mm, with a flush 0.30 m lid whose 10 mm gap
    is seen 3 cm deep over 200 degrees and not at all beyond (the camera does not look into it there); no cell,
    and no run of points, is off the noise. ``box``: a 6 cm block on the road beside it as well."""
    x, y, z = _trough_noise_road(seed)
    keep = np.ones(len(x), dtype=bool)
    if lid:
        r = np.hypot(x - 0.03, y + 0.02)
        seen = np.degrees(np.arctan2(y + 0.02, x - 0.03)) % 360 < 200
        gap = (r > 0.30) & (r <= 0.31)
        z[gap & seen] -= 0.03
        keep &= ~(gap & ~seen)
    if box:
        z[(np.abs(x + 0.55) < 0.08) & (np.abs(y - 0.55) < 0.08)] += 0.06
    return cloud(x[keep], y[keep], z[keep])


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_flush_lid_whose_gap_is_only_a_trough_under_the_noise_is_found_by_its_ring(seed):
    """The lid-sized circle through the cells below their 5 cm neighbourhood (old code: `none` on seeds 0-3)."""
    result = run_robust(_trough_ring_patch(seed), CFG, z_up=True)
    cover = [o for o in result.objects if o.type == "manhole_cover" and o.shape == "circle"]
    assert result.anomaly_type == "manhole_cover" and cover, [(o.type, o.shape) for o in result.objects]
    assert abs(cover[0].radius_m / 0.30 - 1) < 0.03
    assert np.hypot(*(cover[0].centre[:2] - (0.03, -0.02))) < 0.015  # a 200 degree rim under 1 cm of noise
    assert result.status == "normal" and result.height_m < 0.004


def _square_trough_patch(seed, *, half=0.30, angle_deg=20.0):
    """The road of ``_trough_ring_patch`` with a flush 0.60 m square lid turned by 20 degrees, whose 10 mm
    gap is seen 3 cm deep all round: a square trough, no cell and no run of points off the noise."""
    x, y, z = _trough_noise_road(seed)
    c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    u, v = (x - 0.03) * c + (y + 0.02) * s, -(x - 0.03) * s + (y + 0.02) * c
    edge = np.maximum(np.abs(u), np.abs(v))
    z[(edge > half) & (edge <= half + 0.01)] -= 0.03
    return cloud(x, y, z)


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_a_flush_square_lid_found_by_its_gap_ring_is_reported_as_a_square(seed):
    """The circle vote finds a square trough as the circle through its sides' middles; a square vote over
    the same trough cells stands well above it, and the lid is measured as a square (old code: a circle of
    0.31 m radius on seeds 1-4; on seed 0 neither is found)."""
    result = run_robust(_square_trough_patch(seed), CFG, z_up=True)
    cover = [o for o in result.objects if o.type == "manhole_cover"]
    assert cover and cover[0].shape == "square", [(o.type, o.shape) for o in result.objects]
    assert abs(cover[0].side_m / 0.60 - 1) < 0.03  # the gap's middle, 5 mm beyond the lid, on 2 cm blocks
    assert np.hypot(*(cover[0].centre[:2] - (0.03, -0.02))) < 0.015
    assert result.status == "normal" and result.height_m < 0.004


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_same_noise_without_the_trough_ring_gives_no_cover(seed):
    result = run_robust(_trough_ring_patch(seed, lid=False), CFG, z_up=True)
    assert result.anomaly_type == "none" and result.status == "normal", [(o.type, o.height_m) for o in result.objects]


def test_a_real_object_in_the_frame_keeps_the_ring_proposal_out_and_decides():
    """The ring is weak evidence: beside a 6 cm block the frame is the block's (abnormal), not a flush cover's."""
    result = run_robust(_trough_ring_patch(0, box=True), CFG, z_up=True)
    assert result.status == "abnormal" and result.anomaly_type == "other", [(o.type, o.height_m) for o in result.objects]


@pytest.mark.parametrize("offset_m", [-0.03, 0.012])
def test_square_lid_seen_by_the_camera_keeps_its_side_within_1_percent_and_its_centre(offset_m):
    """A square's outline is fitted through its sides' edges, then refined on the points, not drawn around its cells."""
    from manholescan.io import Cloud
    from manholescan.pipeline import inspect_cloud
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    camera = Camera(height_m=1.0, pitch_deg=70.0)
    scene = make_scene("square_cover", np.random.default_rng(5), camera=camera, offset_m=offset_m, side_m=0.6,
                       tilt_deg=0.0, gap_width_m=0.012, undulation_amplitude_m=0.0)
    points, _ = simulate_points(scene, rng=np.random.default_rng(8))
    report = inspect_cloud(Cloud(points), CFG).report
    covers = [o for o in report.objects if o.type == "manhole_cover"]
    assert covers and covers[0].shape == "square", [(o.type, o.shape) for o in report.objects]
    truth = scene.truth()
    assert abs(covers[0].side_m - truth["side_m"]) / truth["side_m"] < 0.01
    centre = np.array([truth["cover_cx_m"], truth["cover_cy_m"], truth["cover_cz_m"]])
    assert np.linalg.norm(np.array(covers[0].centre_m) - centre) < 0.01


def test_square_lid_with_a_large_unseen_patch_inside_is_still_a_square():
    """A wet or specular lid returns no depth over part of it: the seen rest still fills its rectangle."""
    from manholescan.io import Cloud
    from manholescan.pipeline import inspect_cloud
    from manholescan.simulate import Camera, simulate_points
    from manholescan.simulate.catalogue import make_scene

    camera = Camera(height_m=1.0, pitch_deg=75.0)
    scene = make_scene("square_cover", np.random.default_rng(23), camera=camera, offset_m=-0.016, side_m=0.64,
                       tilt_deg=0.0, gap_width_m=0.0145, undulation_amplitude_m=0.0)
    points, _ = simulate_points(scene, rng=np.random.default_rng(3))
    truth = scene.truth()
    centre = np.array([truth["cover_cx_m"], truth["cover_cy_m"], truth["cover_cz_m"]])
    # a disc of no depth over half the lid, off its centre (camera frame, metres)
    patch = centre + np.array([-0.1, 0.04, 0.0])
    seen = np.linalg.norm(points - patch, axis=1) > np.sqrt(0.5 / np.pi) * truth["side_m"]
    report = inspect_cloud(Cloud(points[seen]), CFG).report
    covers = [o for o in report.objects if o.type == "manhole_cover"]
    assert covers and covers[0].shape == "square", [(o.type, o.shape) for o in report.objects]
    assert abs(covers[0].side_m - truth["side_m"]) / truth["side_m"] < 0.01

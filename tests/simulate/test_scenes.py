"""Scenes of the catalogue: exact ray casting, and ground truth checked on noise-free renders."""

from __future__ import annotations

import math

import numpy as np
import pytest

from manholescan.simulate import Camera, backproject, make_scene, raycast_depth
from manholescan.simulate.camera import camera_pose, camera_to_world
from manholescan.simulate.catalogue import KINDS
from manholescan.simulate.scene import Cover, Scene

IDEAL = Camera().ideal()
LOW_STEEP = Camera(height_m=0.8, pitch_deg=90.0, roll_deg=-3.0)
HIGH_OBLIQUE = Camera(height_m=1.3, pitch_deg=55.0, roll_deg=3.0)


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def world_points(scene: Scene, camera: Camera = IDEAL) -> np.ndarray:
    """Noise-free points of ``scene`` in world coordinates."""
    return camera_to_world(backproject(raycast_depth(scene, camera.ideal()), camera), camera)


def above_road(scene: Scene, p: np.ndarray) -> np.ndarray:
    """Height above the road's tangent plane at the object (the truth's reference; the road plane
    itself when there is no object)."""
    if scene.obj is None:
        return p[:, 2] - scene.road_plane(p[:, 0], p[:, 1])
    z0, sx, sy = scene.local_road(scene.obj.centre_xy)
    return p[:, 2] - (z0 + sx * p[:, 0] + sy * p[:, 1])


# -- ray casting ----------------------------------------------------------------------------------
@pytest.mark.parametrize(("kind", "camera"), [
    ("cover_sunk", IDEAL), ("cover_raised", HIGH_OBLIQUE), ("cover_tilted", LOW_STEEP),
    ("square_cover", IDEAL), ("pothole", HIGH_OBLIQUE), ("debris", IDEAL),
    ("speed_bump", HIGH_OBLIQUE), ("box", LOW_STEEP)])
def test_raycast_is_the_first_hit_of_a_brute_force_march(kind, camera):
    scene = make_scene(kind, rng(5), camera=camera)
    rot, _ = camera_pose(camera)
    dirs = camera.pixel_rays() @ rot
    origin = camera.centre_world
    t = scene.intersect(origin, dirs)
    assert np.isfinite(t).all()
    hit = origin + t[:, None] * dirs
    names = scene.layer_name(hit[:, 0], hit[:, 1])
    edge = np.zeros(len(t), bool)  # rays hitting near a change of the top layer
    for dx, dy in ((0.02, 0.0), (0.0, 0.02)):
        edge |= (scene.layer_name(hit[:, 0] + dx, hit[:, 1] + dy)
                 != scene.layer_name(hit[:, 0] - dx, hit[:, 1] - dy))
    assert edge.sum() > 1000 and len(set(names)) >= 2
    pick = rng(6)
    idx = np.concatenate([pick.choice(np.flatnonzero(edge), 300, replace=False),
                          pick.choice(len(t), 60, replace=False)])
    step = 5e-4
    ts = np.arange(t[idx].min() - 0.2, t[idx].max() + 0.01, step)
    p = origin + ts[None, :, None] * dirs[idx, None, :]
    below = p[..., 2] <= scene.height(p[..., 0], p[..., 1])
    t_march = ts[np.argmax(below, axis=1)]
    # never later than the march, and where earlier (a hit thinner than the march step) genuine
    assert (t[idx] <= t_march + 1e-9).all()
    early = t[idx] < t_march - step
    q = origin + (t[idx] + 1e-7)[:, None] * dirs[idx]
    assert (q[:, 2] <= scene.height(q[:, 0], q[:, 1]) + 1e-6).all()
    assert early.mean() < 0.02


# -- covers: truth and rendered geometry ----------------------------------------------------------
@pytest.mark.parametrize("offset_m", [-0.08, -0.04, -0.01, 0.0, 0.005, 0.03, 0.06])
def test_truth_height_of_a_flat_lid_is_its_offset(offset_m):
    scene = make_scene("cover", rng(51), offset_m=offset_m, undulation_amplitude_m=0.0)
    truth = scene.truth()
    assert truth["anomaly_type"] == "manhole_cover" and truth["kind"] == "cover_flush"
    mean_surface = offset_m + scene.obj.relief_mean_m  # the lid's mean surface: plane + mean relief
    assert 0 < scene.obj.relief_mean_m < scene.obj.relief_m
    assert truth["true_height_cm"] == pytest.approx(abs(mean_surface) * 100, abs=1e-6)
    assert truth["abnormal"] == (abs(mean_surface) * 100 > 3.0 + 1e-9)
    assert truth["partial"] is False and truth["outside_fraction"] == 0
    centre = camera_to_world(np.array([[truth["cover_cx_m"], truth["cover_cy_m"],
                                        truth["cover_cz_m"]]]), scene.camera)[0]
    cx, cy = scene.obj.centre_xy
    assert np.allclose(centre, [cx, cy, scene.road_plane(cx, cy) + offset_m])


@pytest.mark.parametrize(("kind", "offset_m"), [("cover_sunk", -0.05), ("cover_raised", 0.035),
                                                ("cover_flush", -0.004), ("square_cover", -0.02)])
def test_rendered_lid_sits_at_the_true_offset_within_the_relief(kind, offset_m):
    scene = make_scene(kind, rng(52), offset_m=offset_m, relief_m=0.003, undulation_amplitude_m=0.0)
    cover = scene.obj
    p = world_points(scene)
    d = np.hypot(p[:, 0] - cover.centre_xy[0], p[:, 1] - cover.centre_xy[1])
    inner = d < 0.8 * cover.radius_m
    assert inner.sum() > 40_000
    rel = above_road(scene, p[inner])
    assert rel.min() >= offset_m - 1e-6 and rel.max() <= offset_m + cover.relief_m + 1e-6
    assert rel.max() - rel.min() > 0.9 * cover.relief_m  # the relief pattern is there
    assert rel.mean() == pytest.approx(offset_m + cover.relief_mean_m, abs=2e-4)  # mean surface
    truth = scene.truth()
    assert truth["true_height_cm"] == pytest.approx(abs(offset_m + cover.relief_mean_m) * 100, abs=1e-6)


@pytest.mark.parametrize(("offset_m", "tilt_deg"), [(0.0, 4.0), (0.01, 3.0), (-0.02, 2.0),
                                                    (-0.03, 6.0)])
def test_truth_height_of_a_tilted_lid_follows_the_sum_formula(offset_m, tilt_deg):
    scene = make_scene("cover_tilted", rng(53), offset_m=offset_m, tilt_deg=tilt_deg, relief_m=0.0,
                       undulation_amplitude_m=0.0)
    cover = scene.obj
    spread = cover.radius_m * math.tan(math.radians(tilt_deg))
    expected = max(0.0, offset_m + spread) + max(0.0, -(offset_m - spread))
    truth = scene.truth()
    assert truth["true_height_cm"] == pytest.approx(expected * 100, abs=1e-6)
    assert truth["tilt_deg"] == pytest.approx(tilt_deg, abs=1e-5) and truth["abnormal"] == (expected * 100 > 3.0)
    # the rendered lid (no relief) is the tilted plane
    p = world_points(scene)
    on_lid = np.hypot(p[:, 0] - cover.centre_xy[0], p[:, 1] - cover.centre_xy[1]) < 0.9 * cover.radius_m
    rel = above_road(scene, p[on_lid])
    assert np.abs(rel - cover.lid_offset(p[on_lid, 0], p[on_lid, 1])).max() < 1e-6


def test_truth_on_an_undulating_road_is_relative_to_the_road_around_the_cover():
    flat = make_scene("cover", rng(56), offset_m=-0.03, relief_m=0.0, undulation_amplitude_m=0.0)
    wavy = make_scene("cover", rng(56), offset_m=-0.03, relief_m=0.0, undulation_amplitude_m=0.005)
    cx, cy = flat.obj.centre_xy
    a0, ax, ay = flat.obj.reference_plane(flat)
    assert a0 + ax * cx + ay * cy == pytest.approx(float(flat.road_plane(cx, cy)), abs=1e-9)
    assert flat.truth()["true_height_cm"] == pytest.approx(3.0, abs=1e-6)
    # on the wavy road the reference is the plane of the road around the cover, not the tangent at it
    lo, hi = wavy.obj.true_offsets(wavy)
    assert wavy.truth()["true_height_cm"] == pytest.approx((max(0, hi) + max(0, -lo)) * 100, abs=1e-5)
    assert wavy.truth()["true_height_cm"] != pytest.approx(3.0, abs=1e-3)


def test_tilted_kind_has_one_side_at_road_level_and_the_other_sunk():
    for seed in range(6):
        cover = make_scene("cover_tilted", rng(seed)).obj
        lo, hi = cover.offset_range()
        assert -0.003 - 1e-9 <= hi <= 0.003 + 1e-9 and lo < -0.005
        assert 0.5 <= cover.tilt_deg <= 7.0


def test_gap_ring_pixels_are_deeper_than_the_lid_and_frame():
    scene = make_scene("cover_sunk", rng(54), offset_m=-0.03, gap_width_m=0.015, gap_depth_m=0.03,
                       frame_offset_m=0.002)
    cover = scene.obj
    p = world_points(scene)
    d = np.hypot(p[:, 0] - cover.centre_xy[0], p[:, 1] - cover.centre_xy[1])
    r = cover.radius_m
    rel = above_road(scene, p)
    gap = (d > r + 0.001) & (d < r + cover.gap_width_m - 0.001)
    assert gap.sum() > 200
    floor = cover.gap_floor_offset()  # 3 cm below the lid's mean surface (plane + mean relief)
    assert floor == pytest.approx(-0.03 + cover.relief_mean_m - 0.03)
    assert np.allclose(rel[gap], floor, atol=1e-6)  # the floor, below lid and frame
    lid = d < r - 0.002
    assert rel[gap].max() < rel[lid].min() - 0.029 + cover.relief_mean_m
    frame = (d > r + cover.gap_width_m + 0.002) & (d < r + cover.gap_width_m + cover.frame_width_m - 0.002)
    assert frame.sum() > 1000 and np.allclose(rel[frame], 0.002, atol=1e-6)
    # pixels on the gap's walls lie between the floor and the top of the wall
    wall = (np.abs(d - r) < 1e-4) | (np.abs(d - (r + cover.gap_width_m)) < 1e-4)
    assert wall.sum() > 50 and (rel[wall] >= floor - 1e-6).all() and (rel[wall] <= 0.002 + 1e-6).all()
    # without a gap the lid meets the frame directly
    no_gap = make_scene("cover_sunk", rng(54), offset_m=-0.03, gap_width_m=0.0)
    assert above_road(no_gap, world_points(no_gap)).min() > -0.03 - 1e-6


def test_square_cover_truth_and_shape():
    scene = make_scene("square_cover", rng(55), side_m=0.6, offset_m=-0.045, yaw_deg=10.0,
                       undulation_amplitude_m=0.0)
    truth = scene.truth()
    assert truth["anomaly_type"] == "square_cover" and truth["kind"] == "square_cover"
    assert truth["side_m"] == pytest.approx(0.6) and truth["radius_m"] == pytest.approx(0.3)
    assert truth["true_height_cm"] == pytest.approx(abs(-0.045 + scene.obj.relief_mean_m) * 100)
    assert truth["abnormal"] is True and truth["partial"] is False
    p = world_points(scene)
    sunk = above_road(scene, p) < -0.04
    a = math.radians(10.0)
    dx, dy = p[sunk, 0] - scene.obj.centre_xy[0], p[sunk, 1] - scene.obj.centre_xy[1]
    u, v = dx * math.cos(a) + dy * math.sin(a), -dx * math.sin(a) + dy * math.cos(a)
    assert np.abs(u).max() <= 0.3 + 0.015 + 1e-6 and np.abs(v).max() <= 0.3 + 0.015 + 1e-6
    assert np.abs(u).max() > 0.28 and np.abs(v).max() > 0.28  # corners of a square, not a disc
    assert (np.hypot(u, v) > 0.35).any()
    for seed in range(5):
        sq = make_scene("square_cover", rng(seed)).truth()
        assert 0.5 <= sq["side_m"] <= 0.7 and sq["radius_m"] == pytest.approx(sq["side_m"] / 2)


@pytest.mark.parametrize("camera", [Camera(), LOW_STEEP, HIGH_OBLIQUE])
def test_partial_covers_are_flagged_with_the_drawn_fraction_outside(camera):
    for seed in range(8):
        truth = make_scene("cover_partial", rng(seed), camera=camera).truth()
        assert truth["partial"] is True
        assert 0.10 - 0.01 <= truth["outside_fraction"] <= 0.40 + 0.01
    assert make_scene("cover", rng(56), centre_xy=(0.6, 0.27)).truth()["partial"] is True


def test_partial_cover_render_shows_part_of_the_lid():
    scene = make_scene("cover_partial", rng(57), offset_m=-0.05)
    truth = scene.truth()
    visible = (above_road(scene, world_points(scene)) < -0.045).sum()
    full = make_scene("cover_sunk", rng(57), offset_m=-0.05, radius_m=scene.obj.radius_m)
    assert full.truth()["partial"] is False
    whole = (above_road(full, world_points(full)) < -0.045).sum()
    assert 0.3 * whole < visible < (1 - 0.5 * truth["outside_fraction"]) * whole


@pytest.mark.parametrize("camera", [Camera(), LOW_STEEP, HIGH_OBLIQUE])
@pytest.mark.parametrize("kind", ["cover_sunk", "cover_raised", "cover_tilted", "cover_flush",
                                  "square_cover", "pothole", "box", "debris"])
def test_whole_objects_are_in_view_for_any_mount(kind, camera):
    for seed in range(4):
        truth = make_scene(kind, rng(seed), camera=camera).truth()
        assert truth["partial"] is False, (kind, seed)
        assert truth["outside_fraction"] == 0


# -- other anomalies ------------------------------------------------------------------------------
def test_pothole_truth_is_its_depth_and_the_render_reaches_it():
    scene = make_scene("pothole", rng(60), depth_m=0.06, radius_m=0.2, roughness_sigma_m=0.0,
                       undulation_amplitude_m=0.0)
    truth = scene.truth()
    assert truth["anomaly_type"] == "other" and truth["true_height_cm"] == pytest.approx(6.0)
    rel = above_road(scene, world_points(scene))
    assert rel.min() == pytest.approx(-0.06, abs=2e-4)
    assert ((rel < -0.01).sum() > 10_000) and truth["abnormal"] is True
    for seed in range(5):
        hole = make_scene("pothole", rng(seed)).obj
        across = 2 * float(np.mean(hole.radii_m))
        assert 0.2 <= across <= 0.6 and 0.02 <= hole.depth_m <= 0.08
        assert np.std(hole.radii_m) > 0.02 * np.mean(hole.radii_m)  # irregular outline


def test_box_debris_and_speed_bump_truth_is_their_highest_point():
    box = make_scene("box", rng(61), box_height_m=0.06, roughness_sigma_m=0.0,
                     undulation_amplitude_m=0.0)
    t = box.truth()
    assert t["anomaly_type"] == "other" and t["true_height_cm"] == pytest.approx(6.0)
    assert math.isnan(t["cover_cx_m"]) and t["abnormal"] is True
    assert above_road(box, world_points(box)).max() == pytest.approx(0.06, abs=1e-6)

    debris = make_scene("debris", rng(62), roughness_sigma_m=0.0, undulation_amplitude_m=0.0)
    assert 3 <= len(debris.obj.lumps) <= 6
    top = above_road(debris, world_points(debris)).max()
    assert top <= debris.true_height_m() + 1e-6 and top > debris.true_height_m() - 0.005

    bump = make_scene("speed_bump", rng(63), height_m=0.05, roughness_sigma_m=0.0,
                      undulation_amplitude_m=0.0)
    t = bump.truth()
    assert t["true_height_cm"] == pytest.approx(5.0) and t["partial"] is True
    assert above_road(bump, world_points(bump)).max() == pytest.approx(0.05, abs=1e-6)

    road = make_scene("road", rng(64)).truth()
    assert road["anomaly_type"] == "none" and road["true_height_cm"] == 0 and not road["abnormal"]


# -- the road -------------------------------------------------------------------------------------
def test_road_roughness_and_undulation():
    s1 = make_scene("road", rng(0), seed=5, roughness_sigma_m=0.0008)
    s2 = make_scene("road", rng(99), seed=5, roughness_sigma_m=0.0008)
    x, y = np.meshgrid(np.linspace(-0.5, 0.5, 200), np.linspace(0.0, 1.0, 200))
    r1 = s1.roughness(x, y)
    assert np.array_equal(r1, s2.roughness(x, y))
    assert 0.0006 < r1.std() < 0.001
    assert not np.array_equal(r1, make_scene("road", rng(0), seed=6).roughness(x, y))
    und = s1.undulation_height(x, y)
    amplitude = sum(a for a, *_ in s1.undulation)
    assert 0.002 <= amplitude <= 0.005 and np.abs(und).max() <= 2 * amplitude
    assert all(1.0 <= lam <= 3.0 for _, lam, *_ in s1.undulation)
    assert s1.undulation_height(*s1.undulation_origin_xy) == pytest.approx(0.0, abs=1e-12)
    # the interpolated road bump is roughness + undulation
    assert np.abs(s1.road_bump(x, y) - r1 - und).max() < 1e-6
    assert 0.01 <= abs(s1.cross_slope) <= 0.03


def test_overrides_change_only_what_they_name():
    a = make_scene("cover_sunk", rng(70))
    b = make_scene("cover_sunk", rng(70), offset_m=-0.02)
    assert b.obj.offset_m == -0.02 and a.obj.offset_m != -0.02
    assert a.obj.radius_m == b.obj.radius_m and a.obj.centre_xy == b.obj.centre_xy
    assert a.cross_slope == b.cross_slope and a.undulation == b.undulation
    assert isinstance(b.obj, Cover) and b.obj.gap_width_m == a.obj.gap_width_m


def test_catalogue_ranges():
    for kind in KINDS:
        for seed in range(3):
            scene = make_scene(kind, rng(seed))
            cover = scene.cover
            if cover is None:
                continue
            assert 0.04 <= cover.frame_width_m <= 0.08 and abs(cover.frame_offset_m) <= 0.003
            assert 0.005 <= cover.gap_width_m <= 0.015 and 0.02 <= cover.gap_depth_m <= 0.05
            assert 0.001 <= cover.relief_m <= 0.003
            if cover.shape == "circle":
                assert 0.29 <= cover.radius_m <= 0.36


def test_make_scene_rejects_unknown_kinds_and_overrides():
    with pytest.raises(ValueError):
        make_scene("crater", rng())
    with pytest.raises(TypeError):
        make_scene("road", rng(), offset_m=0.01)
    with pytest.raises(TypeError):
        make_scene("box", rng(), gap_width_m=0.01)


def test_seen_reference_is_the_truth_in_full_view_and_differs_where_the_ring_is_cut():
    from dataclasses import replace

    high = Camera(height_m=2.2, pitch_deg=90.0)
    flat = make_scene("cover", rng(71), camera=high, offset_m=-0.02, undulation_amplitude_m=0.0)
    share, height = flat.seen_reference(high)
    assert share > 0.9  # the ring reaches 30 cm beyond the frame: a high camera sees (nearly) all of it
    assert height == pytest.approx(flat.true_height_m(), abs=1e-9)
    low = Camera(height_m=0.7, pitch_deg=90.0)
    wavy = make_scene("cover", rng(71), camera=low, offset_m=-0.02, undulation_amplitude_m=0.005)
    share, height = wavy.seen_reference(low)
    assert 0.03 < share < 0.7
    assert abs(height - wavy.true_height_m()) > 1e-5  # the seen part of a wavy ring has its own plane
    flat_low = replace(wavy, undulation=())
    assert flat_low.seen_reference(low)[1] == pytest.approx(flat_low.true_height_m(), abs=1e-9)
    assert all(math.isnan(v) for v in make_scene("box", rng(72)).seen_reference())

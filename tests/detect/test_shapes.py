"""Outline models: the least-squares rectangle against the minimum-area one; the circle with stray edges."""

import numpy as np
import pytest

from manholescan.detect.shapes import CircleModel, RectangleModel


def outline(side_m, angle_deg, centre, rng, *, per_side=60, jitter_m=0.004):
    """Points along a square's four sides, each moved across its side by up to ``jitter_m`` either way."""
    a = np.radians(angle_deg)
    u, v = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    t = rng.uniform(-0.45, 0.45, (4, per_side)) * side_m
    e = rng.uniform(-jitter_m, jitter_m, (4, per_side))
    h = side_m / 2
    sides = [(u, v), (v, -u), (-u, -v), (-v, u)]  # (outward normal, tangent)
    return np.vstack([centre + (h + e[k])[:, None] * n + t[k][:, None] * d for k, (n, d) in enumerate(sides)])


def test_refit_rectangle_goes_through_the_outline_not_around_it():
    rng = np.random.default_rng(3)
    centre = np.array([0.12, -0.3])
    xy = np.vstack([outline(0.6, 17.0, centre, rng), centre + [[0.33, 0.05], [0.05, -0.335]]])  # two stray edges
    around = RectangleModel.from_estimate(xy)
    assert min(around.sides_m) > 0.6 * 1.01  # the enclosing rectangle takes the jitter and the strays
    fitted = around.refit(xy)
    assert max(abs(s - 0.6) for s in fitted.sides_m) < 0.6 * 0.003
    assert np.linalg.norm(fitted.centre - centre) < 0.002
    assert abs((np.degrees(fitted.angle_rad) - 17.0 + 45.0) % 90.0 - 45.0) < 0.3


def test_refit_keeps_a_side_without_points_where_it_was():
    rng = np.random.default_rng(4)
    xy = outline(0.5, 0.0, np.zeros(2), rng)
    seen = xy[xy[:, 0] < 0.24]  # the side at x = +0.25 is out of view: no points on it
    start = RectangleModel.from_sides(np.zeros(2), 0.0, np.array([-0.26, -0.26]), np.array([0.25, 0.26]))
    fitted = start.refit(seen)
    right = (fitted.corners[:, 0]).max()
    assert abs(right - 0.25) < 5e-4  # kept (the corners move only by the small turn of the fitted angle)
    assert abs(fitted.corners[:, 0].min() + 0.25) < 0.002 and abs(fitted.sides_m[0] - 0.5) < 0.003


def test_refit_returns_the_rectangle_for_too_few_points():
    start = RectangleModel.from_sides(np.zeros(2), 0.0, np.array([-0.3, -0.3]), np.array([0.3, 0.3]))
    assert start.refit(np.zeros((5, 2))) is start


def test_extent_and_shrunk_in_the_rectangles_own_frame():
    rect = RectangleModel.from_sides(np.array([1.0, 2.0]), np.radians(30.0), np.array([-0.4, -0.25]),
                                     np.array([0.4, 0.25]))
    lo, hi = rect.extent()
    assert np.allclose(lo, [-0.4, -0.25]) and np.allclose(hi, [0.4, 0.25])
    inner = rect.shrunk(0.05)
    assert np.allclose(inner.sides_m, (0.7, 0.4)) and np.allclose(inner.centre, rect.centre)
    assert abs(inner.angle_rad - rect.angle_rad) < 1e-12


def _half_rim_with_strays(seed):
    """Edges of a 0.305 m circle over half its round (the near side), 1.5 mm of scatter, and three edges 12-14 mm
    out on the far side (std scene_0182: a flush lid whose far gap is hidden, noise ending sectors on the frame)."""
    rng = np.random.default_rng(seed)
    angle = np.radians(np.arange(-177.5, 0.0, 5.0))
    radius = 0.305 + rng.normal(0.0, 0.0015, len(angle))
    stray = np.radians([7.0, 17.0, 98.0])
    angle, radius = np.r_[angle, stray], np.r_[radius, 0.305 + np.array([0.012, 0.013, 0.014])]
    return np.c_[np.cos(angle), np.sin(angle)] * radius[:, None]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_few_stray_edges_opposite_a_half_rim_do_not_pull_the_circle(seed):
    edges = _half_rim_with_strays(seed)
    rim_only = CircleModel.from_estimate(edges[:-3])
    robust = CircleModel.from_estimate(edges, strays=0.15)
    assert robust.inliers == len(edges) - 3
    assert np.allclose(robust.centre, rim_only.centre) and robust.radius_m == pytest.approx(rim_only.radius_m)
    assert abs(robust.radius_m / 0.305 - 1) < 0.004 and np.hypot(*robust.centre) < 0.003
    # without the strays option the three pull the fit (it absorbs them: their residuals look like the rest's)
    plain = CircleModel.from_estimate(edges)
    assert plain.inliers == len(edges) and plain.radius_m - rim_only.radius_m > 0.0015


def test_strays_leave_a_clean_rim_alone_and_keep_every_point_when_too_many_are_off():
    rng = np.random.default_rng(3)
    angle = np.radians(np.arange(0.0, 360.0, 5.0))
    clean = np.c_[np.cos(angle), np.sin(angle)] * (0.3 + rng.normal(0.0, 0.0015, len(angle)))[:, None]
    a, b = CircleModel.from_estimate(clean), CircleModel.from_estimate(clean, strays=0.15)
    assert np.allclose(a.centre, b.centre) and a.radius_m == pytest.approx(b.radius_m)
    # a third of the edges on another circle 2 cm larger: not strays (over the share), every edge is fit
    two = clean.copy()
    two[::3] *= 0.32 / 0.3
    mixed = CircleModel.from_estimate(two, strays=0.15, rounds=0)
    assert mixed.inliers == len(two)

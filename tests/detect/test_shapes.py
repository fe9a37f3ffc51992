"""Outline models: the least-squares rectangle against the minimum-area one."""

import numpy as np

from manholescan.detect.shapes import RectangleModel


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

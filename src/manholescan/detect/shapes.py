"""Outline models of a lid: a circle by geometric least squares and a minimum-area rectangle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError


@dataclass(frozen=True)
class CircleModel:
    """A circle in the plane: centre (2,), radius, RMS radial residual of the points it was fit to."""

    centre: np.ndarray
    radius_m: float
    rms_m: float
    inliers: int

    @classmethod
    def from_estimate(cls, xy: np.ndarray, *, iterations: int = 20, trim_sigma: float = 3.0,
                      rounds: int = 3, floor_m: float = 0.005) -> CircleModel | None:
        """Geometric least-squares circle (Kasa start, Gauss-Newton), refit without outlying points.

        Each of ``rounds`` refits drops the points farther from the circle than ``trim_sigma`` robust
        sigmas (1.4826 x the median absolute residual) or ``floor_m``, whichever is larger, so a few
        stray edges (a bump of the region, a piece of frame) cannot pull the circle. The RMS reported is
        over the points kept. Returns None for fewer than 3 points or a degenerate (collinear) set.
        """
        pts = np.asarray(xy, dtype=np.float64)
        if len(pts) < 3:
            return None
        model = _fit_circle(pts, iterations)
        if model is None:
            return None
        keep = np.ones(len(pts), dtype=bool)
        for _ in range(rounds):
            residual = np.abs(np.linalg.norm(pts - model[0], axis=1) - model[1])
            limit = max(trim_sigma * 1.4826 * float(np.median(residual[keep])), floor_m)
            new_keep = residual <= limit
            if new_keep.sum() < 3 or np.array_equal(new_keep, keep):
                break
            keep = new_keep
            model = _fit_circle(pts[keep], iterations) or model
        residual = np.linalg.norm(pts[keep] - model[0], axis=1) - model[1]
        return cls(model[0], float(model[1]), float(np.sqrt(np.mean(residual**2))), int(keep.sum()))


def _solve_normal(a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """Least-squares solution of a x = b (a: (n, 3), centred data) by the 3 x 3 normal equations; None if singular."""
    try:
        x = np.linalg.solve(a.T @ a, a.T @ b)
    except np.linalg.LinAlgError:
        return None
    return x if np.isfinite(x).all() else None


def _fit_circle(pts: np.ndarray, iterations: int) -> tuple[np.ndarray, float] | None:
    """Kasa algebraic fit, then Gauss-Newton on the geometric distances."""
    mean = pts.mean(axis=0)
    local = pts - mean
    a = np.c_[2 * local, np.ones(len(local))]
    b = (local**2).sum(axis=1)
    sol = _solve_normal(a, b)
    if sol is None:
        return None
    centre = sol[:2]
    radius_sq = sol[2] + centre @ centre
    if not np.isfinite(radius_sq) or radius_sq <= 0:
        return None
    radius = np.sqrt(radius_sq)
    for _ in range(iterations):
        diff = local - centre
        dist = np.maximum(np.hypot(diff[:, 0], diff[:, 1]), 1e-12)
        jac = np.c_[-diff / dist[:, None], -np.ones(len(local))]
        step = _solve_normal(jac, radius - dist)
        if step is None:
            break
        centre, radius = centre + step[:2], radius + step[2]
        if np.abs(step).max() < 1e-7:
            break
    if not np.isfinite(radius) or radius <= 0:
        return None
    return centre + mean, float(radius)


@dataclass(frozen=True)
class RectangleModel:
    """A minimum-area bounding rectangle: centre (2,), sides (long, short), angle of the long side, corners (4, 2)."""

    centre: np.ndarray
    sides_m: tuple[float, float]
    angle_rad: float
    corners: np.ndarray

    @classmethod
    def from_estimate(cls, xy: np.ndarray) -> RectangleModel | None:
        """Rotating calipers over the convex hull's edge directions; None for a degenerate set."""
        pts = np.asarray(xy, dtype=np.float64)
        if len(pts) < 3:
            return None
        try:
            hull = pts[ConvexHull(pts).vertices]
        except QhullError:
            return None
        edges = np.diff(np.vstack([hull, hull[:1]]), axis=0)
        angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
        c, s = np.cos(angles), np.sin(angles)
        # the hull in every candidate frame at once: (A, H) coordinates along and across each edge direction
        along = hull[:, 0] * c[:, None] + hull[:, 1] * s[:, None]
        across = hull[:, 1] * c[:, None] - hull[:, 0] * s[:, None]
        extent = np.stack([along.max(axis=1) - along.min(axis=1), across.max(axis=1) - across.min(axis=1)], axis=1)
        best = int(np.argmin(extent[:, 0] * extent[:, 1]))
        angle = float(angles[best])
        lo = np.array([along[best].min(), across[best].min()])
        hi = np.array([along[best].max(), across[best].max()])
        c, s = np.cos(angle), np.sin(angle)
        back = np.array([[c, s], [-s, c]])
        box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]) @ back
        size = hi - lo
        long_axis = angle if size[0] >= size[1] else angle + np.pi / 2
        return cls(box.mean(axis=0), (float(size.max()), float(size.min())), float(long_axis), box)

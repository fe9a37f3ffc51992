"""Outline models of a lid: a circle by geometric least squares and a minimum-area rectangle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .._stats import median


@dataclass(frozen=True)
class CircleModel:
    """A circle in the plane: centre (2,), radius, RMS radial residual of the points it was fit to."""

    centre: np.ndarray
    radius_m: float
    rms_m: float
    inliers: int

    @classmethod
    def from_estimate(cls, xy: np.ndarray, *, iterations: int = 20, trim_sigma: float = 3.0,
                      rounds: int = 3, floor_m: float = 0.005, strays: float = 0.0,
                      stray_m: float = 0.008) -> CircleModel | None:
        """Geometric least-squares circle (Kasa start, Gauss-Newton), refit without outlying points.

        Each of ``rounds`` refits drops the points farther from the circle than ``trim_sigma`` robust
        sigmas (1.4826 x the median absolute residual) or ``floor_m``, whichever is larger, so a few
        stray edges (a bump of the region, a piece of frame) cannot pull the circle. The RMS reported is
        over the points kept. Returns None for fewer than 3 points or a degenerate (collinear) set.
        ``strays`` (a share, 0 for none): up to that share of the points may be strays with leverage (on
        one side of an arc seen over half its round, a few edges a cm out pull the fit until their residuals
        look like the rest's). The fit then starts without the points farther than ``trim_sigma`` sigmas
        or ``stray_m`` from the circle through three of them that fits the rest best (least trimmed
        squares, ``_least_trimmed_circle``), if they are no more than that share.
        """
        pts = np.asarray(xy, dtype=np.float64)
        if len(pts) < 3:
            return None
        model = _fit_circle(pts, iterations)
        if model is None:
            return None
        keep = np.ones(len(pts), dtype=bool)
        if strays > 0 and len(pts) >= 10:
            keep = _without_strays(pts, model, strays, trim_sigma, stray_m)
            if not keep.all():
                model = _fit_circle(pts[keep], iterations) or model
        for _ in range(rounds):
            residual = np.abs(np.linalg.norm(pts - model[0], axis=1) - model[1])
            limit = max(trim_sigma * 1.4826 * median(residual[keep]), floor_m)
            new_keep = residual <= limit
            if new_keep.sum() < 3 or np.array_equal(new_keep, keep):
                break
            keep = new_keep
            model = _fit_circle(pts[keep], iterations) or model
        residual = np.linalg.norm(pts[keep] - model[0], axis=1) - model[1]
        return cls(model[0], float(model[1]), float(np.sqrt(np.mean(residual**2))), int(keep.sum()))


def _without_strays(pts: np.ndarray, model: tuple[np.ndarray, float], strays: float, trim_sigma: float,
                    stray_m: float) -> np.ndarray:
    """Which points to fit (booleans): all, or all but those far off the least-trimmed circle where they are at
    most ``strays`` of them."""
    centre, radius, sigma = _least_trimmed_circle(pts, model, 1.0 - strays)
    residual = np.abs(np.linalg.norm(pts - centre, axis=1) - radius)
    keep = residual <= max(trim_sigma * sigma, stray_m)
    if (~keep).sum() > strays * len(pts):
        return np.ones(len(pts), dtype=bool)
    return keep


def _least_trimmed_circle(pts: np.ndarray, model: tuple[np.ndarray, float],
                          share: float) -> tuple[np.ndarray, float, float]:
    """Of ``model`` and the circles through every point and the two a third and two thirds round from it (in
    angle about the points' mean), the one whose ``share`` of smallest squared residuals sums least, with their RMS.

    Deterministic: the candidates follow from the points' order round their mean, not from random draws.
    """
    n = len(pts)
    mean = pts.mean(axis=0)
    local = pts - mean
    order = np.argsort(np.arctan2(local[:, 1], local[:, 0]))
    first = np.arange(n)
    a, b, c = (local[order[(first + k * n // 3) % n]] for k in range(3))
    # the circle through a, b, c in closed form (the perpendicular bisectors' intersection)
    d = 2.0 * (a[:, 0] * (b[:, 1] - c[:, 1]) + b[:, 0] * (c[:, 1] - a[:, 1]) + c[:, 0] * (a[:, 1] - b[:, 1]))
    sa, sb, sc = (a**2).sum(axis=1), (b**2).sum(axis=1), (c**2).sum(axis=1)
    fine = np.abs(d) > 1e-12
    d = np.where(fine, d, 1.0)
    ux = (sa * (b[:, 1] - c[:, 1]) + sb * (c[:, 1] - a[:, 1]) + sc * (a[:, 1] - b[:, 1])) / d
    uy = (sa * (c[:, 0] - b[:, 0]) + sb * (a[:, 0] - c[:, 0]) + sc * (b[:, 0] - a[:, 0])) / d
    centres = np.vstack([model[0] - mean, np.c_[ux, uy][fine]])
    radii = np.r_[model[1], np.hypot(a[fine, 0] - ux[fine], a[fine, 1] - uy[fine])]
    h = max(3, int(np.ceil(share * n)))
    squared = (np.hypot(local[None, :, 0] - centres[:, None, 0], local[None, :, 1] - centres[:, None, 1])
               - radii[:, None]) ** 2
    trimmed = np.partition(squared, h - 1, axis=1)[:, :h].sum(axis=1)
    best = int(np.argmin(trimmed))
    return centres[best] + mean, float(radii[best]), float(np.sqrt(trimmed[best] / h))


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
        return cls.from_sides(np.zeros(2), angle, lo, hi)

    @classmethod
    def from_sides(cls, origin: np.ndarray, angle_rad: float, lo: np.ndarray, hi: np.ndarray) -> RectangleModel:
        """The rectangle whose sides lie at ``lo``/``hi`` (2,) along and across ``angle_rad`` from ``origin``."""
        c, s = np.cos(angle_rad), np.sin(angle_rad)
        back = np.array([[c, s], [-s, c]])
        box = np.asarray(origin) + np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]) @ back
        size = np.asarray(hi) - np.asarray(lo)
        long_axis = angle_rad if size[0] >= size[1] else angle_rad + np.pi / 2
        return cls(box.mean(axis=0), (float(size.max()), float(size.min())), float(long_axis), box)

    def extent(self, angle_rad: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest (along, across) of the corners about the centre, axes turned by ``angle_rad``
        (default the long side's)."""
        a = self.angle_rad if angle_rad is None else angle_rad
        c, s = np.cos(a), np.sin(a)
        local = (self.corners - self.centre) @ np.array([[c, -s], [s, c]])
        return local.min(axis=0), local.max(axis=0)

    def shrunk(self, margin_m: float) -> RectangleModel:
        """The rectangle with every side moved ``margin_m`` inwards."""
        lo, hi = self.extent()
        return self.from_sides(self.centre, self.angle_rad, lo + margin_m, hi - margin_m)

    def refit(self, xy: np.ndarray, *, iterations: int = 10, trim_sigma: float = 3.0, rounds: int = 3,
              floor_m: float = 0.005, min_per_side: int = 5) -> RectangleModel:
        """Geometric least-squares rectangle through points on its outline, started from this one.

        The minimum-area rectangle encloses every point, so the outline's jitter (a cell's worth where the
        points are cell edges) and any stray edge push it outwards: square lids read 3 % large. Here each
        point belongs to the nearest side, and the four sides' offsets and their common angle minimise the
        squared distances (Gauss-Newton, the sides re-assigned at each step); as for the circle, each of
        ``rounds`` refits drops the points beyond ``trim_sigma`` robust sigmas or ``floor_m``. A side with
        fewer than ``min_per_side`` points (out of view) keeps its place. Returns this rectangle where the
        fit fails (too few points, a degenerate set).
        """
        pts = np.asarray(xy, dtype=np.float64) - self.centre
        if len(pts) < 4 * min_per_side:
            return self
        angle = float(self.angle_rad) % (np.pi / 2)

        def frame(a: float) -> np.ndarray:  # (N, 4): along, across, along, across: against left, bottom, right, top
            c, s = np.cos(a), np.sin(a)
            along, across = pts @ np.array([c, s]), pts @ np.array([-s, c])
            return np.stack([along, across, along, across], axis=1)

        sides = np.r_[self.extent(angle)]  # left, bottom, right, top; a side without points stays here
        keep = np.ones(len(pts), dtype=bool)
        rows = np.arange(len(pts))
        for _ in range(rounds + 1):
            for _ in range(iterations):
                coord = frame(angle)
                which = np.argmin(np.abs(coord - sides), axis=1)
                free = np.bincount(which[keep], minlength=4) >= min_per_side
                use = keep & free[which]
                if use.sum() < 3 * min_per_side:
                    return self
                residual = coord[rows, which] - sides[which]
                # d(along)/d(angle) = across, d(across)/d(angle) = -along
                turn = np.where(which % 2 == 0, coord[:, 1], -coord[:, 0])
                jac = np.column_stack([turn] + [-(which == k).astype(np.float64) for k in np.flatnonzero(free)])
                step = np.linalg.lstsq(jac[use], -residual[use], rcond=None)[0]
                if not np.isfinite(step).all():
                    return self
                angle += float(step[0])
                sides[free] += step[1:]
                if np.abs(step).max() < 1e-7:
                    break
            distance = np.abs(frame(angle) - sides).min(axis=1)
            limit = max(trim_sigma * 1.4826 * median(distance[keep]), floor_m)
            new_keep = distance <= limit
            if new_keep.sum() < 4 * min_per_side or np.array_equal(new_keep, keep):
                break
            keep = new_keep
        if not np.isfinite(sides).all() or (sides[2:] <= sides[:2]).any():
            return self
        return self.from_sides(self.centre, angle, sides[:2], sides[2:])

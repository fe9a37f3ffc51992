"""Local planes of the height map (the robust method): h = a x + b y + c by trimmed weighted least squares."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._stats import median


@dataclass(frozen=True)
class LocalPlane:
    """h = a (x - x0) + b (y - y0) + c over cell centres, with the residual std and the cells it was fit on.

    ``slope_error`` is the standard error of the slope (the larger axis of its covariance, dimensionless):
    cells in a short line or a small patch fix the height near them but not the plane's tilt.
    """

    coef: np.ndarray
    sigma_m: float
    cells: int
    centre: np.ndarray = field(default_factory=lambda: np.zeros(2))
    slope_error: float = 0.0

    def at(self, xy: np.ndarray) -> np.ndarray:
        """Plane height at positions xy (K, 2)."""
        return (np.asarray(xy) - self.centre) @ self.coef[:2] + self.coef[2]

    @property
    def gradient(self) -> np.ndarray:
        """Slope (dh/dx, dh/dy)."""
        return self.coef[:2]


def fit_height_plane(xy: np.ndarray, h: np.ndarray, weight: np.ndarray, *, rounds: int = 2,
                     centre: np.ndarray | None = None, level_start: bool = False) -> LocalPlane | None:
    """Weighted least-squares plane h(x, y), refit on the residuals within max(2.5 robust sigmas, 2 mm) of their median.

    The robust sigma is 1.4826 x the median absolute deviation: a first fit through a lid and the frame
    ring beside it (a fifth of the cells, centimetres apart) has a standard deviation that keeps both,
    while the median and MAD follow the majority and drop the frame. ``level_start``: the first fit is
    already on the heights within that band of their own median (a level start): where the frame ring
    lies on one side only and the noise is several millimetres, a first fit through both leans towards
    it, the lean widens the residuals' MAD, and the trimmed refits keep the frame and the lean.
    """
    origin = xy.mean(axis=0) if centre is None else np.asarray(centre, dtype=np.float64)
    h = np.asarray(h, dtype=np.float64)
    weight = np.asarray(weight, dtype=np.float64)
    x, y = xy[:, 0] - origin[0], xy[:, 1] - origin[1]
    # each round's normal equations are weighted sums of these columns: one product with the round's
    # weights (zero off the kept cells) instead of copying the kept rows of the design
    columns = np.vstack([x * x, x * y, y * y, x, y, x * h, y * h, h])
    keep = np.ones(len(h), dtype=bool)
    if level_start and len(h) >= 3:
        middle = median(h)
        keep = np.abs(h - middle) <= max(2.5 * 1.4826 * median(np.abs(h - middle)), 0.002)
    fit = None  # the last round's (coef, sigma, normal matrix, weights, residuals) over its cells
    for _ in range(rounds + 1):
        if keep.sum() < 3:
            break
        wk = np.where(keep, weight, 0.0)
        sxx, sxy, syy, sx, sy, sxh, syh, sh = columns @ wk
        total = float(wk.sum())
        if not _spans_an_area(sxx, sxy, syy, sx, sy, total):
            break  # the cells lie on a line (a row of cells): no tilt across it
        normal = np.array([[sxx, sxy, sx], [sxy, syy, sy], [sx, sy, total]])
        try:  # the 3 x 3 normal equations: the coordinates are centred, so they are well conditioned
            coef = np.linalg.solve(normal, np.array([sxh, syh, sh]))
        except np.linalg.LinAlgError:
            break
        residual = h - (coef[0] * x + coef[1] * y + coef[2])
        kept, w = residual[keep], weight[keep]
        fit = (coef, float(np.sqrt((kept**2 * w).sum() / w.sum())), normal, w, kept)  # np.average's sums
        middle = median(kept)
        spread = 1.4826 * median(np.abs(kept - middle))  # robust_sigma(kept), its median reused
        keep = np.abs(residual - middle) <= max(2.5 * spread, 0.002)
    if fit is None:
        return None
    coef, sigma, normal, w, kept = fit  # the slope's standard error only for the plane returned
    return LocalPlane(coef, sigma, len(kept), origin, _slope_error(normal, w, kept))


def _spans_an_area(sxx: float, sxy: float, syy: float, sx: float, sy: float, total: float) -> bool:
    """Whether weighted positions with these sums (of w x^2, w x y, w y^2, w x, w y, w) spread over an area.

    The smaller axis of their covariance must exceed a 1e-9 share of its trace: cells in one row or
    column have none (rounding only), while a row of 1 cm cells 10 m long with one cell beside it has 1e-8.
    """
    if total <= 0:
        return False
    mx, my = sx / total, sy / total
    cxx, cyy, cxy = sxx / total - mx * mx, syy / total - my * my, sxy / total - mx * my
    trace = cxx + cyy
    smaller = 0.5 * trace - float(np.hypot(0.5 * (cxx - cyy), cxy))
    return trace > 0 and smaller > 1e-9 * trace


def _slope_error(normal: np.ndarray, weight: np.ndarray, residual: np.ndarray) -> float:
    """Standard error of a weighted plane fit's slope: the larger eigenvalue of s^2 (A^T W A)^-1 over the slopes."""
    dof = len(residual) - 3
    if dof <= 0:
        return float("inf")
    s2 = float(np.sum(weight * residual**2)) / dof
    try:
        covariance = s2 * np.linalg.inv(normal)[:2, :2]
    except np.linalg.LinAlgError:
        return float("inf")
    (p, q), (_, r) = covariance  # the larger eigenvalue of the symmetric 2 x 2 block, in closed form
    return float(np.sqrt(max(0.0, 0.5 * (p + r) + np.hypot(0.5 * (p - r), q))))


def dish_sag(xy: np.ndarray, h: np.ndarray, centre: np.ndarray, radius_m: float) -> tuple[float, float]:
    """How far a surface rises (+) or falls (-) beyond its plane from ``centre`` to ``radius_m``, and its standard error.

    The least-squares h = a x + b y + c + k rho^2 (rho: the distance from ``centre``) gives k radius^2: a plane
    is 0, a bowl positive, a dome negative, whatever its tilt. (0, inf) under five cells.
    """
    local = np.asarray(xy, dtype=np.float64) - np.asarray(centre, dtype=np.float64)
    if len(local) < 5:
        return 0.0, float("inf")
    h = np.asarray(h, dtype=np.float64)
    x, y = local[:, 0], local[:, 1]
    columns = np.vstack([x, y, np.ones(len(h)), (x * x + y * y) / radius_m**2])  # the design, transposed
    try:  # the 4 x 4 normal equations: centred coordinates keep them well conditioned
        inverse = np.linalg.inv(columns @ columns.T)
    except np.linalg.LinAlgError:
        return 0.0, float("inf")
    coef = inverse @ (columns @ h)
    residual = h - coef @ columns
    return float(coef[3]), float(np.sqrt(max(inverse[3, 3] * float(residual @ residual) / (len(h) - 4), 0.0)))


def split_slope_spread(xy: np.ndarray, h: np.ndarray, *, centre: np.ndarray, min_cells: int = 20) -> float:
    """Half the slope difference of the trimmed planes of the two halves of the cells, split across their long axis.

    How much the tilt of a plane fit on these cells depends on which part of them it sees: on an undulating
    road a ring of road seen on one side only holds the undulation's local slope there, and its plane's
    tilt, carried across an unseen part of a lid, moves the lid's extremes by this times the distance.
    0 when a half holds under ``min_cells`` cells or a fit fails.
    """
    d = xy - xy.mean(axis=0)
    axis = np.linalg.eigh(d.T @ d)[1][:, 1]  # the direction of the cells' largest extent
    first = d @ axis >= 0
    planes = [fit_height_plane(xy[m], h[m], np.ones(int(m.sum())), centre=centre) if m.sum() >= min_cells else None
              for m in (first, ~first)]
    if planes[0] is None or planes[1] is None:
        return 0.0
    return 0.5 * float(np.hypot(*(planes[0].gradient - planes[1].gradient)))


def angular_weights(xy: np.ndarray, centre: np.ndarray, *, sectors: int, max_weight: float) -> np.ndarray:
    """Per point, a weight that gives each angular sector round ``centre`` holding points the same total.

    A point's weight is the mean count of the sectors holding points over its own sector's count, at most
    ``max_weight``: a ring of road cut by the view's edge, or seen farther out on one side than on another,
    then counts each direction round the centre alike, as a ring of road all round it does.
    """
    xy = np.asarray(xy, dtype=np.float64)
    if len(xy) == 0:
        return np.ones(0)
    angle = np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0])
    sector = ((angle + np.pi) * (sectors / (2 * np.pi))).astype(np.int64) % sectors
    count = np.bincount(sector, minlength=sectors).astype(np.float64)
    return np.minimum(count[count > 0].mean() / count[sector], max_weight)

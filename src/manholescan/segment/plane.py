"""Road plane: seeded RANSAC (paper 4.1.2, eq. 5) and the transform that makes it the x-y plane."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import check_points
from ..errors import InputError


@dataclass(frozen=True)
class Plane:
    """The plane n . p + d = 0 with a unit normal n."""

    normal: np.ndarray
    offset: float

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance of each point to the plane, positive on the side the normal points to (eq. 8)."""
        return points @ self.normal + self.offset

    def flipped(self) -> Plane:
        """The same plane with the opposite normal."""
        return Plane(-self.normal, -self.offset)


def fit_plane_lstsq(points: np.ndarray) -> Plane:
    """Least-squares plane (total least squares through the centroid, by SVD)."""
    pts = check_points(points, minimum=3, stage="plane fit")
    centroid = pts.mean(axis=0)
    normal = np.linalg.svd(pts - centroid, full_matrices=False)[2][-1]
    return Plane(normal, float(-normal @ centroid))


def _batch_planes(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares planes of a batch of (B, s, 3) samples: normals (B, 3) and offsets (B,)."""
    centroids = samples.mean(axis=1)
    centred = samples - centroids[:, None, :]
    normals = np.linalg.eigh(np.einsum("bsi,bsj->bij", centred, centred))[1][:, :, 0]
    return normals, -np.einsum("bi,bi->b", normals, centroids)


def _draw_samples(rng: np.random.Generator, n: int, count: int, size: int) -> np.ndarray:
    """``count`` samples of ``size`` distinct indices below n, drawn in one call (rows with a repeat redrawn)."""
    if n < 10 * size:
        return np.stack([rng.choice(n, size, replace=False) for _ in range(count)])
    idx = rng.integers(0, n, size=(count, size))
    while True:
        ordered = np.sort(idx, axis=1)
        repeated = (ordered[:, 1:] == ordered[:, :-1]).any(axis=1)
        if not repeated.any():
            return idx
        idx[repeated] = rng.integers(0, n, size=(int(repeated.sum()), size))


def _inlier_counts(columns: np.ndarray, normals: np.ndarray, offsets: np.ndarray, threshold_m: float) -> np.ndarray:
    """Points (given as (3, N) columns) within ``threshold_m`` of each of B planes: (B,), in one (B, N) buffer."""
    distance = normals @ columns
    distance += offsets[:, None]
    np.abs(distance, out=distance)
    return np.count_nonzero(distance <= threshold_m, axis=1)


def ransac_plane(
    points: np.ndarray,
    *,
    threshold_m: float,
    sample_size: int = 5,
    max_iterations: int = 500_000,
    confidence: float = 0.99999999,
    rng: np.random.Generator,
    batch: int = 64,
) -> tuple[Plane, np.ndarray]:
    """Seeded RANSAC road plane (4.1.2): the plane with most points within ``threshold_m``, refit on them.

    Each hypothesis is the least-squares plane of ``sample_size`` random points. Sampling stops at
    ``max_iterations`` or once the standard bound says a better plane is missed with probability under
    1 - ``confidence`` (as Open3D's segment_plane does). The best plane is refit by least squares on its
    inliers, and the inliers are recomputed. Returns the plane and the inlier mask.
    Cost: batch x N distances per batch of hypotheses.
    """
    pts = check_points(points, minimum=sample_size, stage="RANSAC plane")
    n = len(pts)
    columns = np.ascontiguousarray(pts.T)
    best_count, best = -1, None
    needed, done = max_iterations, 0
    while done < min(needed, max_iterations):
        size = min(batch, max_iterations - done)
        idx = _draw_samples(rng, n, size, sample_size)
        normals, offsets = _batch_planes(pts[idx])
        counts = _inlier_counts(columns, normals, offsets, threshold_m)
        top = int(np.argmax(counts))
        if counts[top] > best_count:
            best_count, best = int(counts[top]), Plane(normals[top], float(offsets[top]))
            ratio = best_count / n
            miss = 1.0 - ratio**sample_size
            needed = max_iterations if miss >= 1.0 else (
                0 if miss <= 0.0 else int(np.ceil(np.log(1.0 - confidence) / np.log(miss)))
            )
        done += size
    assert best is not None
    inliers = np.abs(best.signed_distance(pts)) <= threshold_m
    if inliers.sum() >= 3:
        best = fit_plane_lstsq(pts[inliers])
        inliers = np.abs(best.signed_distance(pts)) <= threshold_m
    return best, inliers


def orient_up(plane: Plane, *, up: str) -> Plane:
    """Point the normal away from the road: towards the sensor at the origin, or towards +z.

    ``up="sensor"`` is for clouds in camera coordinates (the camera looks at the road, so the side of
    the origin is up); ``up="z"`` for georeferenced or otherwise z-up clouds.
    """
    if up == "z":
        return plane if plane.normal[2] >= 0 else plane.flipped()
    if up == "sensor":
        return plane if plane.offset >= 0 else plane.flipped()  # origin's signed distance is d
    raise ValueError(f"up must be 'sensor' or 'z', got {up!r}")


def plane_frame(plane: Plane, anchor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R and translation t with p' = R p + t putting the plane on z = 0, normal along +z (4.1.2).

    The new origin is ``anchor`` projected on the plane. The new x axis is the old x axis projected on
    the plane (the old y axis where x is nearly normal), so the map keeps the input's orientation.
    """
    z = plane.normal / np.linalg.norm(plane.normal)
    seed_axis = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = seed_axis - (seed_axis @ z) * z
    x /= np.linalg.norm(x)
    rotation = np.stack([x, np.cross(z, x), z])
    foot = anchor - plane.signed_distance(anchor[None])[0] * z
    return rotation, -rotation @ foot


def to_plane_frame(points: np.ndarray, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Points p' = R p + t (N, 3), computed as (R P^T + t)^T: BLAS's fast path (an (N, 3) @ (3, 3) product is not).

    The result is column-major (each coordinate's column is contiguous), which its users read by column.
    """
    out = rotation @ np.asarray(points).T
    out += np.asarray(translation)[:, None]
    return out.T


def require_road(inlier_fraction: float, minimum: float) -> None:
    """Raise InputError when the best plane holds too small a share of the points to be a road."""
    if inlier_fraction < minimum:
        raise InputError(
            f"no road plane found: the best plane holds {inlier_fraction:.0%} of the points, "
            f"at least {minimum:.0%} needed"
        )

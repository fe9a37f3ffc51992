"""A lid's gap ring on a height map: the circle of a lid's radius that runs through the most marked cells."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import fft


@dataclass(frozen=True)
class RingVote:
    """The strongest circle of a vote: centre (row, column, in cells, fractional), radius in cells, and its band.

    ``share`` is the fraction of the seen cells within one cell of the circle that are marked, ``seen``
    how many seen cells that band holds, ``excess`` how far its marked count stands above chance (the
    marked share of the whole map) in binomial sigmas.
    """

    centre_ij: np.ndarray
    radius_cells: float
    share: float
    seen: int
    excess: float


def block_any(mask: np.ndarray, block: int) -> np.ndarray:
    """The mask in ``block`` x ``block`` blocks of cells (padded at the far edges): a block is set if any of its cells is."""
    n = -(-np.array(mask.shape) // block)
    padded = np.pad(mask, ((0, block * n[0] - mask.shape[0]), (0, block * n[1] - mask.shape[1])))
    return padded.reshape(n[0], block, n[1], block).any(axis=(1, 3))


def ring_kernel(radius_cells: float, *, half_width_cells: float = 1.0) -> np.ndarray:
    """The cells of a square array whose centres lie within ``half_width_cells`` of a circle of ``radius_cells``."""
    r = int(np.ceil(radius_cells + half_width_cells))
    y, x = np.ogrid[-r : r + 1, -r : r + 1]
    return (np.abs(np.hypot(x, y) - radius_cells) <= half_width_cells).astype(np.float64)


@lru_cache(maxsize=128)
def _ring_spectrum(radius_cells: float, shape: tuple[int, int]) -> tuple[np.ndarray, int, float]:
    """The ring kernel's real FFT at ``shape`` (read-only; frames of one camera share their shapes), its half size and sum."""
    kernel = ring_kernel(radius_cells)
    spectrum = fft.rfft2(kernel.astype(np.float32), shape)
    spectrum.flags.writeable = False
    return spectrum, kernel.shape[0] // 2, float(kernel.sum())


def strongest_ring(marked: np.ndarray, seen: np.ndarray, radii_cells: np.ndarray, *,
                   min_seen_share: float = 0.3) -> RingVote | None:
    """A circle Hough transform: the circle (any centre, one of ``radii_cells``) whose band stands most above chance.

    For each radius, the marked and the seen cells in the band around every cell are one FFT convolution
    each of the mask with the ring's kernel. A circle counts where at least ``min_seen_share`` of its band
    is seen (a lid at the view's edge); its score is the excess of its marked count over the map's marked
    share, in binomial sigmas, so a long arc of a lid's gap outranks a short one of the same share. None
    when nothing is marked or no circle is seen enough.
    """
    if not marked.any() or len(radii_cells) == 0:
        return None
    p0 = float(marked.sum()) / max(1, int(seen.sum()))
    reach = int(np.ceil(max(radii_cells) + 1.0))
    shape = tuple(fft.next_fast_len(n + 2 * reach + 1, real=True) for n in marked.shape)
    # the convolutions count cells (0/1 masks and kernels): single precision, rounded, gives them exactly
    f_marked = fft.rfft2(marked.astype(np.float32), shape)
    f_seen = fft.rfft2(seen.astype(np.float32), shape)
    best: RingVote | None = None
    for radius in radii_cells:
        f_kernel, k, kernel_sum = _ring_spectrum(float(radius), shape)
        crop = (slice(k, k + marked.shape[0]), slice(k, k + marked.shape[1]))
        votes = np.rint(fft.irfft2(f_marked * f_kernel, shape)[crop]).astype(np.float64)
        band = np.rint(fft.irfft2(f_seen * f_kernel, shape)[crop]).astype(np.float64)
        enough = band >= min_seen_share * kernel_sum
        if not enough.any():
            continue
        expected = p0 * np.maximum(band, 1.0)
        excess = np.where(enough, (votes - expected) / np.sqrt(expected), -np.inf)
        at = np.unravel_index(int(np.argmax(excess)), excess.shape)
        if best is None or excess[at] > best.excess:
            best = RingVote(np.array(at, dtype=np.float64), float(radius), float(votes[at] / max(band[at], 1.0)),
                            int(band[at]), float(excess[at]))
    return best


@dataclass(frozen=True)
class SquareVote:
    """The strongest square outline near a point: centre (row, column, in cells), half side in cells, angle, and its band.

    ``share``, ``seen`` and ``excess`` as in ``RingVote``, over the cells within one cell of the outline.
    """

    centre_ij: np.ndarray
    half_side_cells: float
    angle_rad: float
    share: float
    seen: int
    excess: float


def square_band_offsets(half_side_cells: float, angle_rad: float, *, half_width_cells: float = 1.0) -> np.ndarray:
    """Integer offsets (K, 2) of the cells whose centres lie within ``half_width_cells`` of a square's outline.

    The square is centred on the origin, its sides ``2 half_side_cells`` long and turned by ``angle_rad``.
    """
    r = int(np.ceil((half_side_cells + half_width_cells) * np.sqrt(2.0)))
    ii, jj = np.mgrid[-r : r + 1, -r : r + 1]
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    uv = np.stack([c * ii + s * jj, -s * ii + c * jj], axis=-1)
    return np.argwhere(outline_distance(uv, np.array([half_side_cells, half_side_cells])) <= half_width_cells) - r


def outline_distance(uv: np.ndarray, half_sides: np.ndarray) -> np.ndarray:
    """Distance of points (..., 2), in a rectangle's own axes about its centre, to its outline (half sides (2,)).

    Inside, the distance to the nearest side; outside, to the rectangle.
    """
    a = np.abs(uv)
    inside = (half_sides - a).min(axis=-1)
    outside = np.hypot(*np.moveaxis(np.maximum(a - half_sides, 0.0), -1, 0))
    return np.where((a <= half_sides).all(axis=-1), inside, outside)


def strongest_square(marked: np.ndarray, seen: np.ndarray, centre_ij: np.ndarray, half_sides_cells: np.ndarray, *,
                     reach_cells: int = 2, angles: int = 30, min_seen_share: float = 0.3) -> SquareVote | None:
    """The square outline (centre within ``reach_cells`` of ``centre_ij``, any angle, one of the half sides)
    whose band stands most above chance, scored as ``strongest_ring`` scores a circle.

    A square lid's gap is a square trough: a circle's vote finds it as the circle through the middles of
    its sides, and this asks whether a square through the same trough explains more of it.
    """
    if not marked.any() or len(half_sides_cells) == 0:
        return None
    p0 = float(marked.sum()) / max(1, int(seen.sum()))
    shape = np.array(marked.shape)
    base = np.round(np.asarray(centre_ij, dtype=np.float64)).astype(np.int64)
    shifts = np.argwhere(np.ones((2 * reach_cells + 1,) * 2, dtype=bool)) - reach_cells
    best: SquareVote | None = None
    for half in half_sides_cells:
        for angle in np.arange(angles) * (0.5 * np.pi / angles):
            band = square_band_offsets(float(half), float(angle))
            cells = base + shifts[:, None, :] + band[None, :, :]  # (shifts, K, 2)
            inside = ((cells >= 0) & (cells < shape)).all(axis=2)
            at = np.where(inside[..., None], cells, 0)
            votes = np.where(inside, marked[at[..., 0], at[..., 1]], False).sum(axis=1)
            looked = np.where(inside, seen[at[..., 0], at[..., 1]], False).sum(axis=1)
            expected = p0 * np.maximum(looked, 1.0)
            excess = np.where(looked >= min_seen_share * len(band), (votes - expected) / np.sqrt(expected), -np.inf)
            k = int(np.argmax(excess))
            if np.isfinite(excess[k]) and (best is None or excess[k] > best.excess):
                best = SquareVote((base + shifts[k]).astype(np.float64), float(half), float(angle),
                                  float(votes[k] / max(looked[k], 1)), int(looked[k]), float(excess[k]))
    return best

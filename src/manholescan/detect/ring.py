"""A lid's gap ring on a height map: the circle through the most marked cells, or along which a trough sums deepest."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import fft, ndimage

from .._stats import median_and_sigma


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
    return block_sum(mask, block) > 0


def block_sum(mask: np.ndarray, block: int) -> np.ndarray:
    """How many cells of the mask each ``block`` x ``block`` block holds (padded at the far edges), as float32."""
    n = -(-np.array(mask.shape) // block)
    padded = np.zeros((block * n[0], block * n[1]), dtype=np.float32)
    padded[: mask.shape[0], : mask.shape[1]] = mask
    total = np.zeros((n[0], n[1]), dtype=np.float32)
    for a in range(block):  # block^2 strided adds: a reshape's sum over two axes costs ten times more
        for b in range(block):
            total += padded[a::block, b::block]
    return total


def ring_kernel(radius_cells: float, *, half_width_cells: float = 1.0) -> np.ndarray:
    """The cells of a square array whose centres lie within ``half_width_cells`` of a circle of ``radius_cells``."""
    r = int(np.ceil(radius_cells + half_width_cells))
    y, x = np.ogrid[-r : r + 1, -r : r + 1]
    return (np.abs(np.hypot(x, y) - radius_cells) <= half_width_cells).astype(np.float64)


def _convolution_shape(shape: tuple[int, ...], reach: int) -> tuple[int, ...]:
    """The FFT shape for a map convolved with kernels of half size ``reach`` or less, read on the map's own cells.

    A circular convolution of length L adds to each output the linear one's value L away; the linear one
    runs from 0 to n + 2 reach - 1 and the map's cells are read from reach to n + reach - 1, so L >= n +
    reach keeps them exact (not n + 2 reach: the wrapped part falls on the padding, which is not read).
    """
    return tuple(fft.next_fast_len(n + reach, real=True) for n in shape)


@lru_cache(maxsize=128)
def _ring_spectrum(radius_cells: float, shape: tuple[int, int],
                   half_width_cells: float = 1.0) -> tuple[np.ndarray, int, float]:
    """The ring kernel's real FFT at ``shape`` (read-only; frames of one camera share their shapes), its half size and sum."""
    kernel = ring_kernel(radius_cells, half_width_cells=half_width_cells)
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
    shape = _convolution_shape(marked.shape, reach)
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


@dataclass(frozen=True)
class TroughVote:
    """The strongest circle of a matched-filter vote: centre (row, column, in cells), radius in cells, score.

    ``score`` is the circle's sum of trough depth, in robust sigmas of the same sum over every centre of
    the map at that radius (the map's own null: most centres have no lid).
    """

    centre_ij: np.ndarray
    radius_cells: float
    score: float


def trough_ring_scores(depth: np.ndarray, judged: np.ndarray, radii_cells: np.ndarray, *,
                       min_seen_share: float = 0.3, null_stride: int = 3) -> list[np.ndarray]:
    """Per radius, every centre's circle scored by the ``depth`` summed along it, in sigmas of the map's own sums.

    ``depth``: how far each judged cell lies below its surroundings, in its noise's sigmas. Per radius the
    sum over the circle's band (``ring_kernel``, one FFT convolution) is divided by the root of the band's
    judged cells and scored against the same statistic at the other centres (median and robust sigma over
    those of every ``null_stride``-th row and column): depth noise correlated over cells, which a sum does
    not average down, then sets the scale, not a model of it. ``-inf`` where under ``min_seen_share`` of
    the band is judged.
    """
    if not judged.any() or len(radii_cells) == 0:
        return []
    reach = int(np.ceil(max(radii_cells) + 1.0))
    shape = _convolution_shape(depth.shape, reach)
    f_depth = fft.rfft2(np.where(judged, depth, 0.0).astype(np.float32), shape)
    # the judged cells in each band, counted on blocks of 2 x 2 cells with a ring half as wide (a quarter
    # of the cost; it only scales the sums, and the band's count changes slowly from centre to centre)
    pairs = block_sum(judged, 2)
    half_shape = _convolution_shape(pairs.shape, reach // 2 + 1)
    f_pairs = fft.rfft2(pairs, half_shape)
    scores = []
    for radius in radii_cells:
        f_kernel, k, kernel_sum = _ring_spectrum(float(radius), shape)
        f_half, h, half_sum = _ring_spectrum(0.5 * float(radius), half_shape, 0.5)
        band = fft.irfft2(f_pairs * f_half, half_shape)[h : h + pairs.shape[0], h : h + pairs.shape[1]]
        band = np.repeat(np.repeat(band * (kernel_sum / (4.0 * half_sum)), 2, axis=0), 2, axis=1)
        band = band[: depth.shape[0], : depth.shape[1]]
        z = fft.irfft2(f_depth * f_kernel, shape)[k : k + depth.shape[0], k : k + depth.shape[1]]
        enough = band >= min_seen_share * kernel_sum
        z /= np.sqrt(np.maximum(band, 1.0))
        null = z[::null_stride, ::null_stride][enough[::null_stride, ::null_stride]]
        if len(null) < 10:
            scores.append(np.full(depth.shape, -np.inf, dtype=np.float32))
            continue
        centre, scale = median_and_sigma(null)
        z -= centre
        z /= max(scale, 1e-12)
        z[~enough] = -np.inf
        scores.append(z)
    return scores


def strongest_trough_ring(depth: np.ndarray, judged: np.ndarray, radii_cells: np.ndarray, *,
                          min_score: float) -> TroughVote | None:
    """A matched filter for a thin circular trough: the circle (any centre, one of ``radii_cells``) along which
    ``depth`` (how far each judged cell lies below its surroundings, in its noise's sigmas) sums highest.

    The vote of ``strongest_ring`` counts cells past a threshold; a gap that stands a sigma or two under the
    noise crosses it in few cells, while its depth, summed along a circle of hundreds of cells, still stands
    out (the filter matched to a thin ring in white noise; ``trough_ring_scores``). None unless it scores
    ``min_score``.
    """
    scores = trough_ring_scores(depth, judged, radii_cells)
    tops = [float(z.max()) for z in scores]
    if not tops or max(tops) < min_score:
        return None
    best = int(np.argmax(tops))
    at = np.unravel_index(int(np.argmax(scores[best])), depth.shape)
    return TroughVote(np.array(at, dtype=np.float64), float(radii_cells[best]), tops[best])


def refine_trough_circle(depth: np.ndarray, judged: np.ndarray, centre_ij: np.ndarray, radius_cells: float, *,
                         reach_cells: float = 1.5) -> tuple[np.ndarray, float]:
    """The circle near a vote's (centre and radius within ``reach_cells``) along which the mean ``depth`` of
    the judged cells, read between cells (bilinear), is highest: to half a cell, then to a quarter.

    The vote's circles lie on whole cells and on radii 2 cells apart; a gap's trough is a cell wide, so the
    circle that runs along its middle is read off the map itself.
    """
    weight = judged.astype(np.float64)
    value = np.where(judged, depth, 0.0)
    angles = np.linspace(0.0, 2 * np.pi, max(32, int(2 * np.pi * (radius_cells + reach_cells))), endpoint=False)
    centre, radius = np.asarray(centre_ij, dtype=np.float64), float(radius_cells)
    for reach, step in ((reach_cells, 0.5), (0.5, 0.25)):
        offsets = np.arange(-reach, reach + 1e-9, step)
        di, dj, dr = (a.ravel() for a in np.meshgrid(offsets, offsets, offsets, indexing="ij"))
        r = radius + dr
        rows = (centre[0] + di)[:, None] + r[:, None] * np.cos(angles)[None, :]
        cols = (centre[1] + dj)[:, None] + r[:, None] * np.sin(angles)[None, :]
        w = ndimage.map_coordinates(weight, [rows.ravel(), cols.ravel()], order=1, mode="constant")
        v = ndimage.map_coordinates(value, [rows.ravel(), cols.ravel()], order=1, mode="constant")
        seen = w.reshape(rows.shape).sum(axis=1)
        mean = np.where(seen >= 0.3 * len(angles), v.reshape(rows.shape).sum(axis=1) / np.maximum(seen, 1e-9),
                        -np.inf)
        k = int(np.argmax(mean))
        centre, radius = centre + np.array([di[k], dj[k]]), float(r[k])
    return centre, radius


@dataclass(frozen=True)
class StepVote:
    """The strongest circle of the step filter: centre (row, column, in cells), radius in cells, score and step.

    ``score`` as in ``TroughVote`` (robust sigmas of the map's own scores at that radius); ``step_m`` is
    the mean of the seen cells in the band inside the circle less that of the band outside it.
    """

    centre_ij: np.ndarray
    radius_cells: float
    score: float
    step_m: float


def step_kernel(radius_cells: float, half_width_cells: float) -> np.ndarray:
    """The band of cells within ``half_width_cells`` inside a circle at their mean, less the band as wide
    outside it at theirs: a circular edge detector whose response to a plane is zero."""
    r = int(np.ceil(radius_cells + half_width_cells))
    y, x = np.ogrid[-r : r + 1, -r : r + 1]
    d = np.hypot(x, y)
    inside = (d >= radius_cells - half_width_cells) & (d < radius_cells)
    outside = (d >= radius_cells) & (d < radius_cells + half_width_cells)
    return inside / max(1, int(inside.sum())) - outside / max(1, int(outside.sum()))


@lru_cache(maxsize=128)
def _step_spectrum(radius_cells: float, half_width_cells: float, shape: tuple[int, int]) -> tuple[np.ndarray, int]:
    """``step_kernel``'s real FFT at ``shape`` (read-only) and its half size."""
    kernel = step_kernel(radius_cells, half_width_cells)
    spectrum = fft.rfft2(kernel.astype(np.float32), shape)
    spectrum.flags.writeable = False
    return spectrum, kernel.shape[0] // 2


def strongest_step_ring(values: np.ndarray, seen: np.ndarray, radii_cells: np.ndarray, *, half_width_cells: float,
                        min_score: float, min_seen_share: float = 0.5, null_stride: int = 3) -> StepVote | None:
    """A matched filter for a disk set off from its surroundings by a step: the circle (any centre, one of
    ``radii_cells``) across which the mean of ``values`` changes most, inside against outside.

    A lid flush to within a few millimetres and without a visible gap has no trough to sum; what stays is
    the step at its edge: the lid's own level (or its relief) against the road's. Per radius, one FFT
    convolution of the seen cells' values (0 elsewhere) with ``step_kernel``; divided by the root of the
    band's seen share (its noise), scored against the same statistic at the other centres (median and
    robust sigma over every ``null_stride``-th row and column, as in ``trough_ring_scores``), either sign.
    Bands under ``min_seen_share`` seen do not count. None unless the best circle scores ``min_score``.
    """
    if not seen.any() or len(radii_cells) == 0:
        return None
    reach = int(np.ceil(max(radii_cells) + half_width_cells)) + 1
    shape = _convolution_shape(values.shape, reach)
    f_values = fft.rfft2(np.where(seen, values, 0.0).astype(np.float32), shape)
    # the seen share of each band, counted on blocks of 2 x 2 cells (as in trough_ring_scores)
    pairs = block_sum(seen, 2)
    half_shape = _convolution_shape(pairs.shape, reach // 2 + 1)
    f_pairs = fft.rfft2(pairs, half_shape)
    best: StepVote | None = None
    for radius in radii_cells:
        f_kernel, k = _step_spectrum(float(radius), float(half_width_cells), shape)
        f_band, h, band_sum = _ring_spectrum(0.5 * float(radius), half_shape, 0.5 * float(half_width_cells))
        share = fft.irfft2(f_pairs * f_band, half_shape)[h : h + pairs.shape[0], h : h + pairs.shape[1]]
        share = np.repeat(np.repeat(share / (4.0 * band_sum), 2, axis=0), 2, axis=1)
        share = share[: values.shape[0], : values.shape[1]]
        step = fft.irfft2(f_values * f_kernel, shape)[k : k + values.shape[0], k : k + values.shape[1]]
        enough = share >= min_seen_share
        z = step / np.sqrt(np.maximum(share, min_seen_share))
        null = z[::null_stride, ::null_stride][enough[::null_stride, ::null_stride]]
        if len(null) < 10:
            continue
        centre, scale = median_and_sigma(null)
        scale = max(scale, 1e-12)
        z[~enough] = centre
        high, low = int(np.argmax(z)), int(np.argmin(z))
        flat = high if z.flat[high] - centre >= centre - z.flat[low] else low
        score = abs(float(z.flat[flat]) - centre) / scale
        if best is None or score > best.score:
            at = np.unravel_index(flat, z.shape)
            best = StepVote(np.array(at, dtype=np.float64), float(radius), score,
                            float(step[at] / max(share[at], min_seen_share)))
    return best if best is not None and best.score >= min_score else None


def refine_step_circle(values: np.ndarray, seen: np.ndarray, centre_ij: np.ndarray, radius_cells: float, *,
                       half_width_cells: float, sign: float, reach_cells: int = 2) -> tuple[np.ndarray, float, float]:
    """The circle near a vote's (centre and radius within ``reach_cells``, whole cells) across which the mean of
    the seen ``values`` steps most in the vote's ``sign``: centre (row, column), radius, and its step (the
    band inside less the band outside, as in ``step_kernel``, each band the mean of its seen cells).

    The vote is read on blocks, its bands wide; on the cells, with bands ``half_width_cells`` wide, the
    step is placed to a cell and measured in the map's own units.
    """
    ci, cj = (round(float(c)) for c in centre_ij)
    reach = int(reach_cells)
    outer = int(np.ceil(radius_cells + reach + half_width_cells))
    pad = outer + reach
    v = np.pad(np.where(seen, values, 0.0), pad)[ci : ci + 2 * pad + 1, cj : cj + 2 * pad + 1]
    w = np.pad(seen.astype(np.float64), pad)[ci : ci + 2 * pad + 1, cj : cj + 2 * pad + 1]
    y, x = np.ogrid[-outer : outer + 1, -outer : outer + 1]
    d = np.hypot(x, y)
    # the bands' sums at every centre within reach: circular convolutions a window long are exact on the
    # centres whose kernel lies inside the window (those read), so no padding beyond it
    size = tuple(fft.next_fast_len(n, real=True) for n in v.shape)
    f_v, f_w = fft.rfft2(v, size), fft.rfft2(w, size)
    lo, hi = 2 * outer, 2 * outer + 2 * reach + 1
    best = (-np.inf, np.asarray(centre_ij, dtype=np.float64), float(radius_cells), 0.0)
    for r in np.arange(radius_cells - reach, radius_cells + reach + 0.5):
        means = []
        for band in ((d >= r - half_width_cells) & (d < r), (d >= r) & (d < r + half_width_cells)):
            f_band = fft.rfft2(band.astype(np.float64), size)
            total = fft.irfft2(f_v * f_band, size)[lo:hi, lo:hi]
            count = fft.irfft2(f_w * f_band, size)[lo:hi, lo:hi]
            enough = count >= 0.5 * band.sum()
            means.append(np.where(enough, total / np.maximum(count, 1e-9), np.nan))
        step = means[0] - means[1]
        score = np.where(np.isfinite(step), sign * step, -np.inf)
        at = np.unravel_index(int(np.argmax(score)), score.shape)
        if score[at] > best[0]:
            best = (float(score[at]), np.array([ci + at[0] - reach, cj + at[1] - reach], dtype=np.float64),
                    float(r), float(step[at]))
    return best[1], best[2], best[3]

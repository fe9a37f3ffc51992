"""The gap-ring Hough transform (detect.ring) on exact masks."""

import numpy as np

from manholescan.detect import ring
from manholescan.detect.ring import ring_kernel, strongest_ring


def _arc(shape, centre, radius, start_deg, end_deg):
    mask = np.zeros(shape, dtype=bool)
    for a in np.radians(np.arange(start_deg, end_deg, 0.5)):
        mask[int(round(centre[0] + radius * np.cos(a))), int(round(centre[1] + radius * np.sin(a)))] = True
    return mask


def test_ring_kernel_is_the_band_within_a_cell_of_the_circle():
    k = ring_kernel(10.0)
    assert k.shape == (23, 23)
    assert k[11, 11 + 10] == 1 and k[11, 11 + 9] == 1 and k[11, 11 + 11] == 1
    assert k[11, 11] == 0 and k[11, 11 + 8] == 0
    assert k.sum() == np.count_nonzero(np.abs(np.hypot(*np.mgrid[-11:12, -11:12]) - 10.0) <= 1.0)


def test_an_arc_among_scattered_marks_gives_its_centre_and_radius():
    rng = np.random.default_rng(0)
    shape = (90, 110)
    marked = _arc(shape, (40.0, 57.0), 18.0, 20, 230) | (rng.random(shape) < 0.02)
    vote = strongest_ring(marked, np.ones(shape, dtype=bool), np.arange(10.0, 25.0))
    assert vote is not None
    assert np.hypot(*(vote.centre_ij - (40.0, 57.0))) <= 1.0 and vote.radius_cells == 18.0
    assert vote.share > 0.3 and vote.excess > 10


def test_the_kernel_spectra_kept_between_frames_give_the_same_vote():
    """The ring kernels' FFTs are kept per radius and FFT shape (the next frame of a camera reuses them)."""
    rng = np.random.default_rng(1)
    shape = (70, 90)
    marked = _arc(shape, (35.0, 40.0), 16.0, 0, 200) | (rng.random(shape) < 0.02)
    seen = rng.random(shape) < 0.97
    ring._ring_spectrum.cache_clear()
    cold = strongest_ring(marked, seen, np.arange(10.0, 22.0))
    warm = strongest_ring(marked, seen, np.arange(10.0, 22.0))
    assert ring._ring_spectrum.cache_info().hits == 12
    assert np.array_equal(cold.centre_ij, warm.centre_ij) and np.hypot(*(cold.centre_ij - (35.0, 40.0))) <= 1.0
    assert (cold.radius_cells, cold.share, cold.seen, cold.excess) == (warm.radius_cells, warm.share, warm.seen,
                                                                       warm.excess)
    spectrum, half, total = ring._ring_spectrum(16.0, (128, 128))
    assert not spectrum.flags.writeable and half == ring_kernel(16.0).shape[0] // 2 and total == ring_kernel(16.0).sum()


def test_a_long_arc_outranks_a_short_one_of_the_same_share():
    shape = (120, 120)
    seen = np.ones(shape, dtype=bool)
    short = _arc(shape, (30.0, 30.0), 15.0, 0, 90)
    long_arc = _arc(shape, (80.0, 80.0), 25.0, 0, 90)  # the same quarter of a larger circle: more cells
    vote = strongest_ring(short | long_arc, seen, np.array([15.0, 25.0]))
    assert vote.radius_cells == 25.0 and np.hypot(*(vote.centre_ij - (80.0, 80.0))) <= 1.0


def test_nothing_marked_or_nothing_seen_enough_gives_none():
    shape = (60, 60)
    assert strongest_ring(np.zeros(shape, dtype=bool), np.ones(shape, dtype=bool), np.array([10.0])) is None
    marked = _arc(shape, (30.0, 30.0), 10.0, 0, 360)
    seen = np.zeros(shape, dtype=bool)
    seen[:3] = True  # a sliver of the map: no circle has 30 % of its band seen
    assert strongest_ring(marked, seen, np.array([10.0])) is None


def test_block_any_keeps_a_one_cell_line_whole_and_pads_the_far_edges():
    from manholescan.detect.ring import block_any

    mask = np.zeros((7, 9), dtype=bool)
    mask[3, :] = True  # a line one cell wide
    mask[6, 8] = True  # the far corner, in a padded block
    blocks = block_any(mask, 2)
    assert blocks.shape == (4, 5)
    assert blocks[1].all() and blocks[3, 4]
    assert blocks.sum() == 5 + 1


def test_square_band_offsets_are_the_cells_within_a_cell_of_the_outline():
    from manholescan.detect.ring import square_band_offsets

    band = {tuple(o) for o in square_band_offsets(10.0, 0.0).tolist()}
    assert (10, 0) in band and (9, 3) in band and (11, -4) in band and (10, 10) in band  # sides and a corner
    assert (0, 0) not in band and (8, 0) not in band and (12, 0) not in band and (11, 11) not in band
    turned = {tuple(o) for o in square_band_offsets(10.0, np.pi / 4).tolist()}
    assert (7, 7) in turned and (10, 0) not in turned  # a side's middle at 45 degrees; the old side's is inside


def test_a_square_trough_outvotes_the_circle_through_its_sides_middles():
    from manholescan.detect.ring import square_band_offsets, strongest_square

    rng = np.random.default_rng(0)
    shape = (60, 70)
    marked = np.zeros(shape, dtype=bool)
    cells = np.array([30, 35]) + square_band_offsets(14.0, np.radians(21.0), half_width_cells=0.5)
    marked[cells[:, 0], cells[:, 1]] = True
    marked |= rng.random(shape) < 0.05
    seen = np.ones(shape, dtype=bool)
    ring = strongest_ring(marked, seen, np.arange(10.0, 22.0))
    square = strongest_square(marked, seen, ring.centre_ij, np.arange(10.0, 20.0))
    assert square.excess > 1.5 * ring.excess
    assert square.half_side_cells == 14.0 and abs(np.degrees(square.angle_rad) - 21.0) <= 1.5
    assert np.hypot(*(square.centre_ij - (30, 35))) <= 1.0
    # a circle's trough: no square stands above the circle
    circle = _arc(shape, (30.0, 35.0), 15.0, 0, 360) | (rng.random(shape) < 0.05)
    ring = strongest_ring(circle, seen, np.arange(10.0, 22.0))
    square = strongest_square(circle, seen, ring.centre_ij, np.arange(10.0, 20.0))
    assert square.excess < ring.excess


def test_the_convolution_shape_reads_every_cell_of_the_map_exactly():
    """The FFT is padded by the kernels' half size once, not twice: the wrapped part lands on padding only."""
    from scipy import fft, ndimage

    rng = np.random.default_rng(3)
    values = rng.random((37, 52)).astype(np.float32)
    for radius in (6.0, 11.0, 17.0):
        reach = int(np.ceil(radius + 1.0))
        shape = ring._convolution_shape(values.shape, reach)
        assert all(n < m + 2 * reach + 1 for n, m in zip(shape, values.shape))  # smaller than before
        spectrum, k, _ = ring._ring_spectrum(radius, shape)
        fast = fft.irfft2(fft.rfft2(values, shape) * spectrum, shape)[k : k + 37, k : k + 52]
        slow = ndimage.convolve(values.astype(np.float64), ring_kernel(radius), mode="constant")
        assert np.allclose(fast, slow, atol=1e-3)


def _noise_with_rings(seed, rings, shape=(130, 150)):
    """Trough depth in noise sigmas (white) with thin rings (centre, radius, depth in sigmas) added."""
    rng = np.random.default_rng(seed)
    depth = rng.normal(0.0, 1.0, shape)
    ii, jj = np.mgrid[: shape[0], : shape[1]]
    for centre, radius, extra in rings:
        depth[np.abs(np.hypot(ii - centre[0], jj - centre[1]) - radius) <= 0.5] += extra
    return depth


def test_a_ring_a_sigma_deep_is_found_by_its_summed_depth_and_not_by_its_marked_cells():
    from manholescan.detect.ring import strongest_trough_ring

    radii = np.arange(20.0, 46.0, 2.0)
    judged = np.ones((130, 150), dtype=bool)
    for seed in range(3):
        depth = _noise_with_rings(seed, [((62.0, 71.0), 30.0, 1.0)])
        vote = strongest_trough_ring(np.clip(depth, -3.0, 3.0), judged, radii, min_score=7.0)
        assert vote is not None and vote.score > 8.5
        assert np.hypot(*(vote.centre_ij - (62.0, 71.0))) <= 1.0 and vote.radius_cells == 30.0
        # the same ring counted past 3 sigmas (the gap-ring vote's marks): a 2 % chance per ring cell
        marks = strongest_ring(depth > 3.0, judged, radii)
        assert marks is None or np.hypot(*(marks.centre_ij - (62.0, 71.0))) > 2.0 or marks.excess < 3.0


def test_noise_alone_scores_under_six_sigmas_and_gives_none():
    from manholescan.detect.ring import strongest_trough_ring

    radii = np.arange(20.0, 46.0, 2.0)
    judged = np.ones((130, 150), dtype=bool)
    judged[:, :20] = False  # a part of the view not judged: circles there count their seen band only
    for seed in range(4):
        noise = np.clip(_noise_with_rings(seed, []), -3.0, 3.0)
        assert strongest_trough_ring(noise, judged, radii, min_score=6.0) is None


def test_block_sum_counts_the_cells_of_each_block():
    from manholescan.detect.ring import block_sum

    mask = np.zeros((5, 6), dtype=bool)
    mask[0, :3] = True
    mask[4, 5] = True
    counts = block_sum(mask, 2)
    assert counts.shape == (3, 3) and counts[0, 0] == 2 and counts[0, 1] == 1 and counts[2, 2] == 1
    assert counts.sum() == mask.sum()


def test_a_vote_on_whole_cells_is_refined_to_the_middle_of_the_trough():
    """The vote's circle lies on whole cells and radii 2 cells apart; the refined one on the trough, to a quarter cell."""
    from manholescan.detect.ring import refine_trough_circle, strongest_trough_ring

    depth = _noise_with_rings(2, [((71.3, 60.6), 31.4, 1.5)])
    depth = np.clip(depth, -3.0, 3.0)
    judged = np.ones(depth.shape, dtype=bool)
    vote = strongest_trough_ring(depth, judged, np.arange(20.0, 46.0, 2.0), min_score=7.0)
    assert vote is not None and vote.radius_cells in (30.0, 32.0)
    centre, radius = refine_trough_circle(depth, judged, vote.centre_ij, vote.radius_cells)
    assert np.hypot(*(centre - (71.3, 60.6))) <= 0.4 and abs(radius - 31.4) <= 0.3


def _stepped_disk(seed, centre, radius, step, shape=(130, 150)):
    """White noise (sigma 1) with a disk raised by ``step`` sigmas: a near-flush lid without a gap."""
    rng = np.random.default_rng(seed)
    values = rng.normal(0.0, 1.0, shape)
    ii, jj = np.mgrid[: shape[0], : shape[1]]
    values[np.hypot(ii - centre[0], jj - centre[1]) < radius] += step
    return values


def test_a_disk_six_tenths_of_a_sigma_off_is_found_by_its_step_and_noise_alone_is_not():
    """A disk 0.6 sigma up or down (a lid 2 mm off a road whose cells scatter by 3.5 mm) is found to a cell
    and scores 7.6-8.2; the same noise without it scores under 6 (4.8-5.0); a plane across the map (a road's
    slope) steps nowhere."""
    from manholescan.detect.ring import step_kernel, strongest_step_ring

    radii = np.arange(20.0, 46.0)
    seen = np.ones((130, 150), dtype=bool)
    seen[:, :15] = False  # a part of the view not seen: circles there count their seen bands only
    for seed, sign in ((0, 1.0), (1, -1.0), (2, 1.0)):
        values = _stepped_disk(seed, (66.0, 80.0), 33.0, 0.6 * sign)
        vote = strongest_step_ring(values, seen, radii, half_width_cells=2.0, min_score=7.0)
        assert vote is not None and np.sign(vote.step_m) == sign
        assert np.hypot(*(vote.centre_ij - (66.0, 80.0))) <= 1.5 and abs(vote.radius_cells - 33.0) <= 1.0
        noise = _stepped_disk(seed, (66.0, 80.0), 33.0, 0.0)
        assert strongest_step_ring(noise, seen, radii, half_width_cells=2.0, min_score=6.0) is None
    kernel = step_kernel(30.0, 2.0)
    r = kernel.shape[0] // 2
    y, x = np.mgrid[-r : r + 1, -r : r + 1]
    assert abs(kernel.sum()) < 1e-9 and abs((kernel * (0.3 * x - 0.7 * y)).sum()) < 1e-9


def test_the_step_refined_on_the_cells_lands_on_the_edge_and_reads_its_height():
    """From a vote 2 cells off in centre and radius, the refined circle is the disk's to a cell and its step
    the disk's level (the noise a tenth of it)."""
    from manholescan.detect.ring import refine_step_circle

    values = 0.0005 * _stepped_disk(3, (61.0, 74.0), 31.0, 0.0) - 0.004
    ii, jj = np.mgrid[: values.shape[0], : values.shape[1]]
    values[np.hypot(ii - 61.0, jj - 74.0) < 31.0] -= 0.005  # a lid 5 mm down, in metres
    seen = np.ones(values.shape, dtype=bool)
    centre, radius, step = refine_step_circle(values, seen, np.array([63.0, 72.0]), 33.0, half_width_cells=2.0,
                                              sign=-1.0)
    assert np.hypot(*(centre - (61.0, 74.0))) <= 1.0 and abs(radius - 31.0) <= 1.0
    assert abs(step + 0.005) < 0.001

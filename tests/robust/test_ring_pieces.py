"""Pieces of one gap ring: the disk they run around is measured once, the pieces on it not on their own."""

import numpy as np

from manholescan.config import Config
from manholescan.methods import robust
from manholescan.simulate import Camera
from manholescan.simulate.dataset import simulate_scene


def _flush_frame():
    """The near-flush frame of benchmarks/bench_frame.py (scene 1 of seed 2024, the default camera)."""
    scene, camera, points, _ = simulate_scene(1, 2024, kind="cover_flush", camera=Camera())
    return scene.truth(camera), points


def test_a_near_flush_lid_seen_as_gap_ring_pieces_is_measured_once(monkeypatch):
    truth, points = _flush_frame()
    calls = []
    measure = robust._measure_region

    def counted(grid, height, comp, *args, **kwargs):
        calls.append(int(comp.sum()))
        return measure(grid, height, comp, *args, **kwargs)

    monkeypatch.setattr(robust, "_measure_region", counted)
    result = robust.run_robust(points, Config())
    covers = [o for o in result.objects if o.type == "manhole_cover"]
    assert covers and abs(covers[0].radius_m - truth["radius_m"]) / truth["radius_m"] < 0.01
    assert len(calls) == 1, calls  # the disk; before, each piece was measured first (three measurements)

    # measured piece by piece, then joined (as _merge_split_lids does), the cover is the same
    monkeypatch.setattr(robust, "_pieces_of_one_ring", lambda *args: None)
    calls.clear()
    again = robust.run_robust(points, Config())
    assert len(calls) == 3
    same = [o for o in again.objects if o.type == "manhole_cover"]
    assert same and same[0].height_m == covers[0].height_m and np.allclose(same[0].centre, covers[0].centre)


def test_one_region_as_large_as_a_quarter_lid_keeps_the_measurement_of_each():
    """A real object among the pieces: nothing is skipped (each region is measured, as before)."""
    labels = np.zeros((200, 200), dtype=np.int64)
    labels[10:15, 10:15] = 1
    labels[50:150, 50:150] = 2  # 100 x 100 cells: far over a quarter of the smallest lid at 1 cm cells
    grid = type("G", (), {"cell_m": 0.01})()
    assert robust._pieces_of_one_ring(grid, None, labels, [1, 2], labels > 0, Config(), None) is None


def test_debris_lumps_are_measured_once_each_and_their_pairs_not_as_a_lid(monkeypatch):
    """Debris of bench_frame.py: three raised lumps with road between them. Each is measured once; no pair is
    measured as one lid (``raised_apart``), and no lump with its walls is fit as a gap's arc (it fills its hull)."""
    _, _, points, _ = simulate_scene(8, 2024, kind="debris", camera=Camera())
    seen = []
    measure = robust._measure_region

    def recorded(*args, **kwargs):
        region = measure(*args, **kwargs)
        seen.append((kwargs.get("cover_only", False), None if region is None else region.obj.type))
        return region

    arcs = []
    arc = robust._disk_inside_arc
    monkeypatch.setattr(robust, "_measure_region", recorded)
    monkeypatch.setattr(robust, "_disk_inside_arc", lambda grid, comp, cfg: arcs.append(int(comp.sum()))
                        or arc(grid, comp, cfg))
    result = robust.run_robust(points, Config())
    assert result.anomaly_type == "other" and result.status == "abnormal"
    assert seen == [(False, "other")] * 3
    assert len(arcs) == 1  # the three pieces together (_pieces_of_one_ring); before, each lump and its walls too

    # pairs tried after all: measured as covers only, none is one, and the report is the same
    seen.clear()
    monkeypatch.setattr(robust, "raised_apart", lambda *args: False)
    tried = robust.run_robust(points, Config())
    cover_only = [kind for only, kind in seen if only]
    assert len(cover_only) == 3 and all(kind is None for kind in cover_only)
    assert [(o.type, o.height_m, len(o.index)) for o in tried.objects] == [
        (o.type, o.height_m, len(o.index)) for o in result.objects]

    # measured in full everywhere, the searches find no more and the decision is the same
    monkeypatch.setattr(robust, "_measure_region",
                        lambda *args, **kwargs: measure(*args, **{**kwargs, "cover_only": False}))
    full = robust.run_robust(points, Config())
    assert (full.status, full.anomaly_type, full.height_m) == (result.status, result.anomaly_type, result.height_m)
    assert [(o.type, len(o.index)) for o in full.objects] == [(o.type, len(o.index)) for o in result.objects]


def _blob(mask_shape, centre, radius):
    i, j = np.indices(mask_shape)
    return np.hypot(i - centre[0], j - centre[1]) <= radius


def test_raised_apart_only_for_two_raised_regions_with_seen_road_between():
    shape = (60, 60)
    a, b = _blob(shape, (30, 15), 5), _blob(shape, (30, 45), 5)
    height = np.where(a | b, 0.03, 0.0)
    valid = np.ones(shape, dtype=bool)
    assert robust.raised_apart(height, valid, a, b, 0.014)
    # one side sunk (a lid tilted through road level): may be one lid
    assert not robust.raised_apart(np.where(b, -0.03, height), valid, a, b, 0.014)
    # both under the level (a lid just over the threshold, split by its noise): may be one lid
    assert not robust.raised_apart(height * 0.4, valid, a, b, 0.014)
    # unseen cells from one to the other: a lid's cells there could have joined them
    unseen = valid.copy()
    unseen[29:32, 15:46] = False
    assert not robust.raised_apart(height, unseen & ~(a | b) | a | b, a, b, 0.014)
    # an unseen band with seen road on either side of it: the road there is on no raised lid
    unseen = valid.copy()
    unseen[:, 28:32] = False
    assert robust.raised_apart(height, unseen, a, b, 0.014)


def test_a_lid_tilted_through_road_level_is_one_cover():
    """Tilted about a line through its centre at road level: a raised and a sunk half, each of which measures
    as the whole lid (its outline regrown); reported once (it was twice)."""
    g = np.arange(-0.7, 0.7, 0.004)
    x, y = (v.ravel() for v in np.meshgrid(g, g))
    z = np.random.default_rng(0).normal(0, 0.0005, x.size)
    tilt, radius = 4.0, 0.32
    inside = np.hypot(x - 0.05, y + 0.03) <= radius
    z[inside] += np.tan(np.radians(tilt)) * (x[inside] - 0.05)
    result = robust.run_robust(np.c_[x, y, z], Config(), z_up=True)
    covers = [o for o in result.objects if o.type == "manhole_cover"]
    assert len(covers) == 1, [(o.type, o.height_m) for o in result.objects]
    assert abs(covers[0].tilt_deg - tilt) < 0.2
    assert abs(covers[0].height_m - 2 * np.tan(np.radians(tilt)) * radius) < 0.002


def test_one_cover_per_lid_keeps_the_cover_on_the_most_cells_and_every_other_object():
    def region(mask, kind):
        obj = type("O", (), {"type": kind})()
        return robust.Region(mask, obj, mask)

    shape = (40, 40)
    small, large = _blob(shape, (20, 20), 6), _blob(shape, (20, 21), 10)
    apart, lump = _blob(shape, (5, 5), 3), _blob(shape, (20, 20), 2)
    regions = [region(small, "manhole_cover"), region(lump, "other"), region(large, "manhole_cover"),
               region(apart, "manhole_cover")]
    kept = robust.one_cover_per_lid(regions)
    assert [r.cells is m for r, m in zip(kept, (lump, large, apart), strict=True)] == [True] * 3


def test_a_speed_bump_across_the_view_is_not_measured_again_as_a_lid_under_the_noise(monkeypatch):
    """The bump of bench_frame.py raises the border noise, so the search under the noise threshold runs; its
    region's edge is no lid-sized circle, so it is not measured again (it was: a second ~5 ms measurement)."""
    _, _, points, _ = simulate_scene(9, 2024, kind="speed_bump", camera=Camera())
    calls = []
    measure = robust._measure_region

    def counted(*args, **kwargs):
        calls.append(kwargs.get("cover_only", False))
        return measure(*args, **kwargs)

    monkeypatch.setattr(robust, "_measure_region", counted)
    searched = []
    under = robust._cover_under_the_noise
    monkeypatch.setattr(robust, "_cover_under_the_noise", lambda *a, **k: searched.append(1) or under(*a, **k))
    result = robust.run_robust(points, Config())
    assert searched  # the search ran
    assert (result.status, result.anomaly_type) == ("abnormal", "other") and calls == [False]

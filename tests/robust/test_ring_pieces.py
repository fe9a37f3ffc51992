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


def test_searches_for_a_cover_only_skip_the_heights_of_other_objects(monkeypatch):
    """Debris of bench_frame.py: its pieces' pairs are measured as covers only (None), and the report is unchanged."""
    _, _, points, _ = simulate_scene(8, 2024, kind="debris", camera=Camera())
    seen = []
    measure = robust._measure_region

    def recorded(*args, **kwargs):
        region = measure(*args, **kwargs)
        seen.append((kwargs.get("cover_only", False), None if region is None else region.obj.type))
        return region

    monkeypatch.setattr(robust, "_measure_region", recorded)
    result = robust.run_robust(points, Config())
    assert result.anomaly_type == "other" and result.status == "abnormal"
    cover_only = [kind for only, kind in seen if only]
    assert cover_only and all(kind in (None, "manhole_cover") for kind in cover_only)
    assert any(kind == "other" for only, kind in seen if not only)  # the main pass measures each object in full

    # measured in full everywhere, the searches find no more and the decision is the same
    monkeypatch.setattr(robust, "_measure_region",
                        lambda *args, **kwargs: measure(*args, **{**kwargs, "cover_only": False}))
    full = robust.run_robust(points, Config())
    assert (full.status, full.anomaly_type, full.height_m) == (result.status, result.anomaly_type, result.height_m)
    assert [(o.type, len(o.index)) for o in full.objects] == [(o.type, len(o.index)) for o in result.objects]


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

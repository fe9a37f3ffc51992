"""A near-flush lid whose gap hardly a cell shows: found by the trough's depth summed along its ring."""

import numpy as np
import pytest

from manholescan.config import Config
from manholescan.methods import robust


@pytest.mark.parametrize(("seed", "index"), [(7, 75), (123, 125)])
def test_a_lid_whose_gap_is_under_the_cells_noise_is_a_cover(generalisation, seed, index, monkeypatch):
    """Generalisation seed 7 scene 75 (a 4.4 mm gap, lid 4.9 mm off, 1.1 m up) and seed 123 scene 125 (lid
    2.8 mm off): no cell of the gap stands 3 noise sigmas deep in enough places for the gap-ring vote, and
    the scenes read `none` before the summed-depth search (old code)."""
    _kind, camera, scene, s = generalisation.scene_setup(index, seed)
    points, _ = generalisation.render(scene, camera, s)
    truth = scene.truth(camera)
    result = robust.run_robust(points, Config())
    covers = [o for o in result.objects if o.type == "manhole_cover"]
    assert result.anomaly_type == "manhole_cover" and len(covers) == 1, [(o.type, o.height_m) for o in result.objects]
    assert abs(covers[0].radius_m / truth["radius_m"] - 1) < 0.05
    assert abs(covers[0].height_m - truth["true_height_cm"] / 100) < 0.0015
    assert result.status == "normal"
    monkeypatch.setattr(robust, "_cover_from_trough_ring", lambda *args: None)
    # the step at the lid's edge (the search after this one) shows these lids too; without both, nothing does
    step = robust.run_robust(points, Config())
    assert step.anomaly_type == "manhole_cover" and step.status == "normal"
    monkeypatch.setattr(robust, "_cover_from_step_ring", lambda *args: None)
    assert robust.run_robust(points, Config()).anomaly_type == "none"


def test_a_far_road_whose_noise_grows_across_the_view_shows_no_cover(generalisation):
    """Seed 321 scene 141: a bare road seen 1.2 m up at pitch 53 (2.3 m to the far edge), its far rows
    several times noisier than its near ones. In a trial of this search that scaled the depth by the
    frame's one sigma, the far rows' noise summed to a 7.2-sigma circle that measured as a 0.54 cm cover;
    scaled by the noise around each cell, no circle reaches the threshold."""
    _kind, camera, scene, s = generalisation.scene_setup(141, 321)
    assert scene.obj is None
    points, _ = generalisation.render(scene, camera, s)
    seen = []
    vote = robust.strongest_trough_ring

    def recorded(*args, **kwargs):
        seen.append(vote(*args, **kwargs))
        return seen[-1]

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(robust, "strongest_trough_ring", recorded)
        result = robust.run_robust(points, Config())
    assert result.anomaly_type == "none" and not any(o.type == "manhole_cover" for o in result.objects)
    assert seen == [None]  # the search ran, and no circle scored


def test_the_search_is_skipped_where_a_cover_or_a_deciding_object_is_found(monkeypatch):
    """Only a frame without a cover and without an object over the abnormal height runs it (it costs ~4 ms)."""
    from manholescan.simulate import Camera
    from manholescan.simulate.dataset import simulate_scene

    calls = []
    search = robust._cover_from_trough_ring
    monkeypatch.setattr(robust, "_cover_from_trough_ring", lambda *a: calls.append(1) or search(*a))
    for index, kind in ((0, "cover_sunk"), (3, "box"), (2, "road")):
        _, _, points, _ = simulate_scene(index, 2024, kind=kind, camera=Camera())
        calls.clear()
        result = robust.run_robust(points, Config())
        assert len(calls) == (1 if kind == "road" else 0), (kind, result.anomaly_type)


@pytest.mark.parametrize(("seed", "index"), [(123, 104), (321, 132)])
def test_a_raised_lid_found_by_its_trough_is_outlined_where_it_steps_down(generalisation, seed, index):
    """Seed 123 scene 104 (a lid 0.5 mm up, no gap) and seed 321 scene 132 (2.8 mm up, no gap): the trough
    runs round them on the road's low side, just outside the lid, and the outline there read +5.05 and
    +1.52 % (old code). A lid above the road around it steps down at its own edge, which the step placed on
    the cells finds a cell or two inside the trough: within 0.5 % now, and the centre within 5 mm."""
    _kind, camera, scene, s = generalisation.scene_setup(index, seed)
    points, _ = generalisation.render(scene, camera, s)
    truth = scene.truth(camera)
    result = robust.run_robust(points, Config())
    cover = next(o for o in result.objects if o.type == "manhole_cover")
    assert abs(cover.radius_m / truth["radius_m"] - 1) < 0.005
    lid_centre = np.array([truth["cover_cx_m"], truth["cover_cy_m"], truth["cover_cz_m"]])
    assert np.hypot(*(cover.centre[:2] - (result.rotation @ lid_centre + result.translation)[:2])) < 0.005

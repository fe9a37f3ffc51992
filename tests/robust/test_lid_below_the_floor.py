"""A lid 4-8 mm off the road without a gap: sought below the object threshold where the cells are quiet."""

import pytest

from manholescan.config import Config
from manholescan.methods.robust import run_robust


@pytest.mark.parametrize("index", [75, 98])
def test_a_lid_without_a_gap_under_the_object_threshold_is_a_cover(generalisation, index):
    """Seed 321, scenes 75 and 98: lids 7.2 and 5.6 mm up, no gap, seen from 0.8 m. Their cells, under the
    8 mm object threshold over most of the lid, made only a piece of it an off-road region (typed other
    within the noise) and the scene read `none` (old code)."""
    _kind, camera, scene, s = generalisation.scene_setup(index, 321)
    points, _ = generalisation.render(scene, camera, s)
    truth = scene.truth(camera)
    result = run_robust(points, Config())
    assert result.anomaly_type == "manhole_cover", [(o.type, o.height_m) for o in result.objects]
    cover = next(o for o in result.objects if o.type == "manhole_cover")
    assert abs(cover.radius_m / truth["radius_m"] - 1) < 0.03
    assert abs(cover.height_m - truth["true_height_cm"] / 100) < 0.0015  # 0.68 for 0.77, 0.87 for 0.87 cm
    assert result.status == "normal"


@pytest.mark.parametrize("index", [5, 18, 39])
def test_a_bare_road_of_that_set_shows_no_cover(generalisation, index):
    """The same set's bare roads (seed 321, scenes 5, 18, 39): the road's undulation under 8 mm is not a lid."""
    _kind, camera, scene, s = generalisation.scene_setup(index, 321)
    assert scene.obj is None
    points, _ = generalisation.render(scene, camera, s)
    result = run_robust(points, Config())
    assert result.anomaly_type == "none" and not any(o.type == "manhole_cover" for o in result.objects)

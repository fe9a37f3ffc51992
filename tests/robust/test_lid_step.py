"""A near-flush lid without a gap to see, found by the step at its edge (``_cover_from_step_ring``)."""

import pytest

from manholescan.config import Config
from manholescan.methods.robust import run_robust


@pytest.mark.parametrize(("seed", "index"), [(7, 41), (99, 44), (99, 65), (99, 141), (123, 138), (123, 146)])
def test_a_flush_lid_without_a_visible_gap_is_found_by_its_step(generalisation, seed, index):
    """Generalisation draws: lids 0.3-4.4 mm off the road, without a gap or with one of 4 mm the sensor blurs
    away, on roads whose cells scatter by 2-4 mm. No search found them (old code: type none); the step
    along their edge, summed round it, stands 7-12 sigmas over the map's own scores."""
    _kind, camera, scene, s = generalisation.scene_setup(index, seed)
    points, _ = generalisation.render(scene, camera, s)
    truth = scene.truth(camera)
    result = run_robust(points, Config())
    assert result.anomaly_type == "manhole_cover", [(o.type, o.height_m) for o in result.objects]
    cover = next(o for o in result.objects if o.type == "manhole_cover")
    assert abs(cover.radius_m / truth["radius_m"] - 1) < 0.05  # -2.2 to +4.2 %: the edge of a 2-4 mm step
    assert result.status == "normal" and cover.height_m < 0.01


@pytest.mark.parametrize(("seed", "index"), [(321, 52), (321, 141), (99, 87), (123, 4)])
def test_a_road_or_a_pothole_whose_map_steps_somewhere_shows_no_cover(generalisation, seed, index):
    """Bare roads of those draws whose step vote scores highest (5-8 sigmas on their noise) and a round
    2.2 cm pothole (seed 123, scene 4: its edge is a step, and it was typed a cover before the step search
    left out disks with an object on them) are not lids."""
    _kind, camera, scene, s = generalisation.scene_setup(index, seed)
    points, _ = generalisation.render(scene, camera, s)
    result = run_robust(points, Config())
    assert not any(o.type == "manhole_cover" for o in result.objects)
    assert result.anomaly_type == ("none" if scene.obj is None else "other")


@pytest.mark.parametrize("index", [160, 215])
def test_a_quiet_bare_road_whose_vote_passes_is_no_lid_by_its_step_in_millimetres(index):
    """Standard benchmark scenes 160 and 215: bare roads of a low-noise sensor, where a step of under a
    millimetre scores over 7 of the cells' local sigmas. On the heights the refined circle steps 0.6-0.75 mm,
    under ``robust_step_min_m`` (2 mm); with no floor they measure as 0.15 and 0.33 cm covers."""
    from manholescan.simulate.dataset import kind_of_scene, simulate_scene

    kind = kind_of_scene(index, 2024)
    assert kind == "road"
    _scene, _camera, points, _ = simulate_scene(index, 2024, kind=kind)
    assert run_robust(points, Config()).anomaly_type == "none"
    no_floor = run_robust(points, Config().replace(robust_step_min_m=1e-6))
    assert any(o.type == "manhole_cover" for o in no_floor.objects)

"""The road's noise from the border band when an object holds much of it (a speed bump across the view)."""

import numpy as np

from manholescan._stats import robust_sigma
from manholescan.config import Config
from manholescan.methods.robust import band_noise, run_robust

RATIO = Config().robust_noise_side_ratio


def test_band_noise_is_the_robust_sigma_when_the_band_is_road():
    residual = np.random.default_rng(0).normal(0.0, 0.002, 3000)
    assert band_noise(residual, RATIO) == robust_sigma(residual)


def test_band_noise_is_the_roads_when_an_object_holds_over_half_the_band():
    rng = np.random.default_rng(1)
    road = rng.normal(0.0, 0.0015, 1200)
    bump = rng.uniform(0.01, 0.05, 1800)  # a bump's ramps and top: 60 % of the band, all above the road
    residual = np.r_[road, bump]
    assert robust_sigma(residual) > 0.01  # the MAD is the bump's
    assert abs(band_noise(residual, RATIO) - 0.0015) < 0.0004


def test_a_speed_bump_across_the_view_is_found(generalisation):
    """Seed 321, scene_0013: a 5.8 cm bump across a view from 0.85 m; its band sigma was 2.5 cm (the road's
    1.3 mm), the threshold 7.6 cm, and nothing was found (normal)."""
    _kind, camera, scene, s = generalisation.scene_setup(13, 321)
    points, _ = generalisation.render(scene, camera, s)
    result = run_robust(points, Config())
    truth = scene.obj.true_height_m(scene)
    assert result.status == "abnormal", [(o.type, o.height_m) for o in result.objects]
    found = max(result.objects, key=lambda o: o.height_m)
    assert found.type == "other" and abs(found.height_m - truth) / truth < 0.1, (found.height_m, truth)

"""inspect_frame: in-memory depth images and point arrays give the same report as inspect_cloud."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from manholescan import Config, InputError
from manholescan.frame import RAY_CACHE_SIZE, clear_ray_cache, frame_cloud, inspect_frame, pixel_offsets
from manholescan.io import Cloud, Intrinsics, depth_to_points
from manholescan.pipeline import inspect_cloud
from manholescan.report.model import Report
from manholescan.simulate import Camera, make_scene, simulate_points
from manholescan.simulate.dataset import depth_to_png_array

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def frame():
    """A sunk cover seen by the default camera: (float depth m, uint16 mm depth, points, Intrinsics)."""
    camera = Camera()
    rng = np.random.default_rng([7, 1])
    scene = make_scene("cover", rng, camera=camera, offset_m=-0.04, radius_m=0.30)
    points, depth = simulate_points(scene, camera, rng)
    intr = Intrinsics(**camera.intrinsics_dict(0.001))
    return depth, depth_to_png_array(depth), points, intr


def _same(report: Report, expected: Report) -> None:
    """Same decision, height and counts (the points are bit-identical, so exactly the same)."""
    assert isinstance(report, Report)
    assert (report.status, report.anomaly_type) == (expected.status, expected.anomaly_type)
    assert report.height_cm == expected.height_cm
    assert report.points == expected.points and report.objects == expected.objects


def test_uint16_depth_matches_inspect_cloud(frame):
    _, raw, _, intr = frame
    points, _ = depth_to_points(raw.astype(np.float64) * intr.depth_scale, intr)
    report = inspect_frame(raw, intr)
    expected = inspect_cloud(Cloud(points)).report
    _same(report, expected)
    assert report.anomaly_type == "manhole_cover" and report.status == "abnormal"
    assert report.file is None and report.method == "robust"


def test_float_depth_with_dict_intrinsics_matches_inspect_cloud(frame):
    depth, _, _, intr = frame
    as_dict = {"fx": intr.fx, "fy": intr.fy, "cx": intr.cx, "cy": intr.cy}  # no width, height, scale
    points, _ = depth_to_points(depth, intr)
    _same(inspect_frame(depth, as_dict),
          inspect_cloud(Cloud(points)).report)
    # float32 depth is accepted too (rounded to float32, so only the decision is compared)
    report32 = inspect_frame(depth.astype(np.float32), as_dict)
    assert (report32.status, report32.anomaly_type) == ("abnormal", "manhole_cover")


def test_points_match_inspect_cloud(frame):
    _, _, points, _ = frame
    _same(inspect_frame(points), inspect_cloud(Cloud(points)).report)
    with_nan = np.vstack([points, [[np.nan, 0.0, 1.0]]])
    report = inspect_frame(with_nan.astype(np.float32))
    assert report.status == "abnormal" and any("NaN" in w for w in report.warnings)


def test_points_at_the_sensor_origin_are_no_depth(frame):
    """An exported organised cloud writes a pixel without depth as (0, 0, 0): dropped, with a warning."""
    _, _, points, _ = frame
    padded = np.vstack([points[:1000], np.zeros((500, 3)), points[1000:]])
    report = inspect_frame(padded)
    _same(report, inspect_cloud(Cloud(points)).report)
    assert f"dropped 500 of {len(padded)} rows at (0, 0, 0)" in " ".join(report.warnings)


def test_paper_method_on_depth(frame):
    _, raw, _, intr = frame
    cfg = Config(method="paper")
    points, _ = depth_to_points(raw.astype(np.float64) * intr.depth_scale, intr)
    _same(inspect_frame(raw, intr, cfg), inspect_cloud(Cloud(points), cfg).report)


def test_back_projection_equals_depth_to_points(frame):
    depth, raw, _, intr = frame
    for image, metres in ((raw, raw.astype(np.float64) * intr.depth_scale), (depth, depth)):
        cloud = frame_cloud(image, intr)
        points, index = depth_to_points(metres, intr)
        np.testing.assert_array_equal(cloud.points, points)  # bit-identical
        np.testing.assert_array_equal(cloud.pixel_index, index)
        assert cloud.grid_shape == (intr.height, intr.width) and cloud.z_up is False


def test_ray_cache_is_reused(frame):
    _, raw, _, intr = frame
    clear_ray_cache()
    rays = pixel_offsets(intr)
    assert pixel_offsets(intr) is rays
    # neither the depth scale nor the focal length enters the table (back-projection divides by fx, fy)
    assert pixel_offsets(Intrinsics(**{**intr.to_json_dict(), "depth_scale": 0.0001, "fx": 600.0})) is rays
    assert not rays.flags.writeable
    np.testing.assert_allclose(rays / [intr.fx, intr.fy, 1.0], Camera().pixel_rays(), rtol=0, atol=1e-15)
    inspect_frame(raw, intr.to_json_dict())  # a dict with the same values hits the same entry
    assert pixel_offsets(intr) is rays
    other = pixel_offsets(Intrinsics(640, 480, 600.0, 600.0, 320.0, 240.0))  # another principal point
    assert other is not rays and pixel_offsets(intr) is rays
    for k in range(RAY_CACHE_SIZE):  # least recently used entries fall out
        pixel_offsets(Intrinsics(64, 48, 50.0, 50.0, 32.0 + k, 24.0))
    assert pixel_offsets(intr) is not rays


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda d, r, p, i: (np.zeros((4, 480, 640), np.uint16), i), "3-D"),
        (lambda d, r, p, i: (r > 0, i), "dtype bool"),
        (lambda d, r, p, i: (r.astype(np.complex64), i), "dtype complex64"),
        (lambda d, r, p, i: (np.array([["a", "b", "c"]]), None), "dtype <U1"),
        (lambda d, r, p, i: (r, None), "pass its intrinsics"),
        (lambda d, r, p, i: (r[:, :320], i), "320x480 (W x H) but the intrinsics say 640x480"),
        (lambda d, r, p, i: (p, i), "but the intrinsics say"),
        (lambda d, r, p, i: (r, {"fx": 570.0, "fy": 570.0, "cx": 319.5}), "missing key(s): cy"),
        (lambda d, r, p, i: (r, {"fx": -1.0, "fy": 570.0, "cx": 319.5, "cy": 239.5}), "must be positive"),
        (lambda d, r, p, i: (r, [570.0, 570.0, 319.5, 239.5]), "intrinsics must be"),
        (lambda d, r, p, i: (np.zeros_like(r), i), "no valid"),
        (lambda d, r, p, i: (np.full_like(d, np.nan), i), "no valid"),
        (lambda d, r, p, i: (p.astype(np.int32), None), "float array in metres"),
        (lambda d, r, p, i: (np.zeros((0, 3)), None), "no points"),
        (lambda d, r, p, i: (np.full((10, 3), np.inf), None), "NaN or Inf"),
        (lambda d, r, p, i: (np.zeros((10, 3)), None), "at (0, 0, 0): no depth"),
        (lambda d, r, p, i: (np.zeros(3), None), "1-D"),
        (lambda d, r, p, i: (Cloud(p), None), "inspect_cloud"),
    ],
    ids=["3d", "bool", "complex", "str", "depth-no-intrinsics", "size-mismatch", "points-with-intrinsics",
         "missing-cy", "negative-fx", "intrinsics-list", "all-zero", "all-nan", "int-points", "empty",
         "all-inf", "all-at-origin", "1d", "cloud"],
)
def test_bad_input_raises_input_error(frame, make, message):
    depth_or_points, intrinsics = make(*frame)
    with pytest.raises(InputError) as info:
        inspect_frame(depth_or_points, intrinsics)
    assert message in str(info.value)


def test_a_hand_built_cloud_with_nan_points_is_an_input_error_not_a_failed_fit(frame):
    points = frame[2].copy()
    points[::5] = np.nan
    with pytest.raises(InputError, match=f"{len(points[::5])} of {len(points)} points have NaN or Inf"):
        inspect_cloud(Cloud(points), Config())
    report = inspect_frame(points)  # the frame path drops them
    assert any("NaN or Inf" in w for w in report.warnings)


def test_bench_frame_quick_runs_through_manholescan_bench(tmp_path):
    """`manholescan bench` runs the benchmark script end to end (--quick) and prints its table; no timing is asserted."""
    out = tmp_path / "PERFORMANCE.md"
    proc = subprocess.run(
        [sys.executable, "-m", "manholescan", "bench", "--quick", "--output", str(out)],
        capture_output=True, text=True, timeout=180, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "| method | frames x repeats | median ms | p90 ms |" in proc.stdout
    assert "| robust (default) |" in proc.stdout and "| paper |" in proc.stdout
    assert "Decision check paper vs reference: **all the same**" in proc.stdout
    assert "## Targets from the issue" in proc.stdout
    assert out.read_text(encoding="utf-8").strip() == proc.stdout.strip()


def test_depth_array_gives_the_report_of_its_png_file(frame, tmp_path):
    from manholescan import inspect
    from manholescan.simulate.dataset import write_depth_png

    depth, raw, _, intr = frame
    png = write_depth_png(tmp_path / "f_depth.png", depth)
    from_file = inspect(png, intrinsics=_write_intrinsics(tmp_path, intr)).report
    _same(inspect_frame(raw, intr), from_file)


def _write_intrinsics(folder, intr):
    import json

    path = folder / "f_intrinsics.json"
    path.write_text(json.dumps(intr.to_json_dict()), encoding="utf-8")
    return path


def test_far_away_points_are_recentred(frame):
    _, _, points, _ = frame
    cloud = frame_cloud(points + [5e5, 4e6, 0.0])
    assert cloud.origin.tolist() != [0.0, 0.0, 0.0] and cloud.z_up
    np.testing.assert_allclose(cloud.points + cloud.origin, points + [5e5, 4e6, 0.0], rtol=0, atol=1e-9)
    assert frame_cloud(points).points is points  # float64 points in metres are not copied


def test_bench_without_a_source_checkout_is_one_line(monkeypatch, tmp_path, capsys):
    from manholescan import cli

    monkeypatch.setattr(cli, "bench_script", lambda: tmp_path / "benchmarks" / "bench_frame.py")
    assert cli.main(["bench", "--quick"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "source checkout" in err[0]

"""benchmarks/robustness.py: perturbed scans against the same scans unperturbed (a short run; no figure asserted)."""

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "robustness.py"


def test_robustness_runs_and_writes_its_table(tmp_path, run_benchmark):
    out = tmp_path / "ROBUSTNESS.md"
    proc = run_benchmark("robustness.py", "--n", "2", "--output", str(out))
    assert proc.returncode == 0, proc.stderr[-3000:]
    text = out.read_text(encoding="utf-8")
    assert "| scan | scenes | same type | same status |" in text
    for row in ("| as simulated | 2 |", "| shuffled | 2 |", "| voxel 1 cm | 2 |", "| no-depth rows at (0, 0, 0) | 2 |"):
        assert row in text
    assert text.strip() == proc.stdout.strip()


def test_bad_scene_count_is_a_one_line_error(tmp_path, run_benchmark):
    proc = run_benchmark("robustness.py", "--n", "0", "--output", str(tmp_path / "x.md"), timeout=60)
    assert proc.returncode == 2 and proc.stderr.strip() == "robustness: --n must be at least 1"


def test_perturbations_touch_only_what_they_name():
    import importlib.util

    spec = importlib.util.spec_from_file_location("robustness_for_tests", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-1, 1, (4000, 2)), np.full(4000, 1.0)]
    cover = {"anomaly_type": "manhole_cover", "cover_cx_m": 0.0, "cover_cy_m": 0.0, "cover_cz_m": 1.0,
             "radius_m": 0.3, "side_m": float("nan")}
    unseen = module.lid_unseen(pts, cover, 0.5, np.random.default_rng(1))
    lost = len(pts) - len(unseen)
    lid = (np.hypot(pts[:, 0], pts[:, 1]) <= 0.3).sum()
    assert 0.35 * lid < lost < 0.65 * lid  # about half the lid's points (the disc may reach past the rim)
    assert module.lid_unseen(pts, {"anomaly_type": "none"}, 0.5, rng) is None
    crop = module.cropped(pts, cover)
    assert np.abs(crop[:, :2]).max() <= 0.62 + 1e-12 and len(crop) < len(pts)
    zeros = module.PERTURBATIONS["no-depth rows at (0, 0, 0)"](pts, cover, rng)
    assert len(zeros) == len(pts) + len(pts) // 5 and not zeros[len(pts):].any()

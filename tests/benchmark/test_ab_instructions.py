"""benchmarks/ab_instructions.py: its input checks, and one inspection's count from two runs less one."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "ab_instructions.py"
sys.path.insert(0, str(ROOT / "benchmarks"))

import ab_instructions


def test_a_folder_without_manholescan_is_a_one_line_error(tmp_path):
    proc = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), str(ROOT / "src")],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2
    if "valgrind is not on the PATH" not in proc.stderr:
        assert proc.stderr.strip() == f"ab_instructions: {tmp_path} is not a src folder holding manholescan"


def test_without_valgrind_it_says_so(monkeypatch, capsys):
    monkeypatch.setattr(ab_instructions.shutil, "which", lambda name: None)
    assert ab_instructions.main([str(ROOT / "src"), str(ROOT / "src")]) == 2
    assert "valgrind is not on the PATH" in capsys.readouterr().err


def test_one_inspection_is_two_runs_less_one(monkeypatch):
    counts = {1: 1_500_000_000, 2: 1_740_000_000}
    monkeypatch.setattr(ab_instructions, "instructions", lambda src, frames, index, runs, method: counts[runs])
    assert ab_instructions.per_inspection(ROOT / "src", Path("frames.npz"), 0, "robust") == 240_000_000


def test_the_count_is_read_from_valgrinds_summary(monkeypatch):
    class Done:
        stderr = "==1== \n==1== I   refs:      1,097,179,175\n"

    monkeypatch.setattr(ab_instructions.subprocess, "run", lambda *args, **kwargs: Done())
    assert ab_instructions.instructions(ROOT / "src", Path("f.npz"), 0, 1, "robust") == 1_097_179_175

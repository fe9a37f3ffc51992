"""Running a script of benchmarks/ as a user does: its own process, its output captured."""

import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@pytest.fixture
def run_benchmark():
    """``run_benchmark("name.py", *args, timeout=s)``: the finished process (returncode, stdout, stderr)."""

    def run(name: str, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, str(BENCHMARKS / name), *args], capture_output=True, text=True,
                              timeout=timeout, check=False)

    return run

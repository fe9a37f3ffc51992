"""Shared fixtures: benchmarks/generalisation.py as a module."""

import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "generalisation.py"


@pytest.fixture(scope="session")
def generalisation():
    """benchmarks/generalisation.py as a module: its scenes (another sensor model) are the project's own data."""
    spec = importlib.util.spec_from_file_location("generalisation_for_tests", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while the class is made
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop(spec.name, None)

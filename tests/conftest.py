"""Shared test setup: the headless SDL driver, the repository root, the ``slow`` marker and shared suite files.

Tests are laid out by package (``tests/envs``, ``tests/model``, ``tests/policies``, ``tests/testbed``); the
hand-made fixtures they share (``*_support.py``) stay here, on ``sys.path`` through pytest's ``pythonpath``.
``pytest -m "not slow"`` (``make test-fast``) is the quick local selection; ``make test`` runs everything.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")  # before any test module imports pygame / highway-env

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def write_yaml(tmp_path: Path) -> Callable[[str, str], Path]:
    """``write_yaml(name, text)``: the text written to ``tmp_path / name``, its path returned."""

    def write(name: str, text: str) -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write


@pytest.fixture(scope="session")
def ray_session():
    """One local Ray instance of 2 CPUs for every test that asks for it (Ray's local mode no longer exists);
    its workers import the testbed from this checkout and the tests' helpers (``tests/*_support.py``). Skipped
    where Ray is not installed."""
    ray = pytest.importorskip("ray")
    pythonpath = os.pathsep.join(p for p in (str(ROOT), str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")) if p)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": pythonpath, "SDL_VIDEODRIVER": "offscreen", "PYTHONHASHSEED": "0"}})
    yield ray
    ray.shutdown()

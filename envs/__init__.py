"""Scenario environments on highway-env and the dashcam camera.

Importing :mod:`envs` registers :class:`envs.scenario_env.ScenarioEnv` as ``testbed/Scenario-v0``, so
``gymnasium.make("testbed/Scenario-v0", scenario=scenario)`` works (the entry point is imported lazily).

Importing gymnasium costs ~0.5 s (numpy and its spaces), which every ``testbed`` command would pay at start-up
through ``envs.errors``. So :func:`register_env` (the one way this project registers a gymnasium environment; the
learned-braking env of :mod:`policies` uses it too) registers now when gymnasium is already imported, and otherwise
the moment it is: a one-shot import hook (:class:`_RegisterWhenImported`) registers every pending env right after
gymnasium's own module code, whichever module imports it first.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import sys
from types import ModuleType

SCENARIO_ENV_ID = "testbed/Scenario-v0"


_PENDING: dict[str, str] = {}
"""Env id → entry point of the environments registered before gymnasium was imported."""


def _register(gymnasium: ModuleType, env_id: str, entry_point: str) -> None:
    if env_id not in gymnasium.registry:
        gymnasium.register(id=env_id, entry_point=entry_point)


def register_env(env_id: str, entry_point: str) -> None:
    """Register ``env_id`` (``"module:Class"`` entry point, imported by ``gymnasium.make``) with gymnasium: at once
    if gymnasium is imported, else when it is (idempotent)."""
    if "gymnasium" in sys.modules:
        _register(sys.modules["gymnasium"], env_id, entry_point)
        return
    _PENDING[env_id] = entry_point
    if not any(isinstance(f, _RegisterWhenImported) for f in sys.meta_path):
        sys.meta_path.insert(0, _RegisterWhenImported())


class _RegisterWhenImported(importlib.abc.MetaPathFinder):
    """Finds nothing itself: on the first import of ``gymnasium`` it removes itself from ``sys.meta_path``, lets the
    other finders find gymnasium, and wraps that spec's loader so the pending envs are registered after the module
    executes."""

    def find_spec(self, fullname: str, path: object = None, target: ModuleType | None = None
                  ) -> importlib.machinery.ModuleSpec | None:
        if fullname != "gymnasium":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None:
            return spec
        execute = spec.loader.exec_module

        def exec_then_register(module: ModuleType) -> None:
            execute(module)
            for env_id, entry_point in _PENDING.items():
                _register(module, env_id, entry_point)
            _PENDING.clear()

        spec.loader.exec_module = exec_then_register  # type: ignore[method-assign]  # this one spec's loader only
        return spec


register_env(SCENARIO_ENV_ID, "envs.scenario_env:ScenarioEnv")

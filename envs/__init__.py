"""Scenario environments on highway-env and the dashcam camera.

Importing :mod:`envs` registers :class:`envs.scenario_env.ScenarioEnv` as ``testbed/Scenario-v0``, so
``gymnasium.make("testbed/Scenario-v0", scenario=scenario)`` works (the entry point is imported lazily).

Importing gymnasium costs ~0.5 s (numpy and its spaces), which every ``testbed`` command would pay at start-up
through ``envs.errors``. So the registration happens now when gymnasium is already imported, and otherwise the
moment it is: a one-shot import hook (:class:`_RegisterWhenImported`) runs :func:`register` right after gymnasium's
own module code, whichever module imports it first.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import sys
from types import ModuleType

SCENARIO_ENV_ID = "testbed/Scenario-v0"


def register(gymnasium: ModuleType) -> None:
    """Register ``testbed/Scenario-v0`` with the ``gymnasium`` module (idempotent)."""
    if SCENARIO_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=SCENARIO_ENV_ID, entry_point="envs.scenario_env:ScenarioEnv")


class _RegisterWhenImported(importlib.abc.MetaPathFinder):
    """Finds nothing itself: on the first import of ``gymnasium`` it removes itself from ``sys.meta_path``, lets the
    other finders find gymnasium, and wraps that spec's loader so :func:`register` runs after the module executes."""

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
            register(module)

        spec.loader.exec_module = exec_then_register  # type: ignore[method-assign]  # this one spec's loader only
        return spec


if "gymnasium" in sys.modules:
    register(sys.modules["gymnasium"])
elif not any(isinstance(f, _RegisterWhenImported) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterWhenImported())

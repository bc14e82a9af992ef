"""Scenario environments on highway-env and the dashcam camera.

Importing :mod:`envs` registers :class:`envs.scenario_env.ScenarioEnv` as ``testbed/Scenario-v0``, so
``gymnasium.make("testbed/Scenario-v0", scenario=scenario)`` works (the entry point is imported lazily).
"""

import gymnasium

SCENARIO_ENV_ID = "testbed/Scenario-v0"

if SCENARIO_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=SCENARIO_ENV_ID, entry_point="envs.scenario_env:ScenarioEnv")

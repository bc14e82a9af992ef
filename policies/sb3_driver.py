"""A stable-baselines3 model as the ego's nominal longitudinal driver (``--driver sb3:<model.zip>``).

The model is loaded with SB3's own ``load`` of its algorithm class and queried deterministically once per
decision step with the scenario environment's observation vector (:data:`envs.scenario_env.OBS_FIELDS`). Its
action, a 1-element Box, times ``accel_scale_ms2`` is the ego's acceleration [m/s²]. Interventions override it:
while the brake is engaged the environment ignores the driver.

Spec: ``sb3:<path.zip>[,algo=PPO][,accel_scale_ms2=1.0]`` with ``algo`` one of :data:`ALGORITHMS`.
"""

from __future__ import annotations

import os

import numpy as np

from envs.errors import InputError
from envs.specs import parse_spec, typed_kwargs
from envs.truth import EpisodeInfo, StepTruth

ALGORITHMS = ("PPO", "A2C", "SAC", "TD3", "DDPG", "DQN")


class SB3Driver:
    """Ego driver backed by a loaded SB3 model (an :class:`envs.drivers.Driver`).

    :param model: a loaded SB3 algorithm
    :param accel_scale_ms2: acceleration per unit of action [m/s²]
    :param source: the model file, for error messages
    """

    def __init__(self, model, accel_scale_ms2: float = 1.0, source: str = "--driver") -> None:
        from gymnasium import spaces

        if not isinstance(model.action_space, spaces.Box) or model.action_space.shape != (1,):
            raise InputError(f"action space must be a Box of shape (1,) (got {model.action_space})", file=source,
                             field="action_space")
        self.model = model
        self.accel_scale_ms2 = float(accel_scale_ms2)
        self.source = source

    @classmethod
    def load(cls, path: str, algo: str = "PPO", accel_scale_ms2: float = 1.0) -> SB3Driver:
        """Load ``path`` with ``stable_baselines3.<algo>.load`` on the CPU."""
        if algo.upper() not in ALGORITHMS:
            raise InputError(f"unknown algorithm {algo!r} (valid: {', '.join(ALGORITHMS)})", file="--driver", field="algo")
        if not os.path.isfile(path):
            raise InputError("model file not found", file=path, field="--driver")
        import stable_baselines3

        try:
            model = getattr(stable_baselines3, algo.upper()).load(path, device="cpu")
        except (ValueError, KeyError, RuntimeError, OSError) as err:  # wrong algorithm or not an SB3 archive
            raise InputError(f"cannot load as {algo.upper()}: {err}", file=path, field="--driver") from None
        return cls(model, accel_scale_ms2, source=path)

    def reset(self, episode: EpisodeInfo) -> None:
        """Stateless between episodes (recurrent policies are not supported)."""

    def accel_ms2(self, obs: np.ndarray, truth: StepTruth) -> float:
        expected = self.model.observation_space.shape
        if tuple(obs.shape) != tuple(expected):
            raise InputError(f"model expects observations of shape {expected}, the environment gives {obs.shape}",
                             file=self.source, field="observation_space")
        action, _ = self.model.predict(obs, deterministic=True)
        low, high = self.model.action_space.low[0], self.model.action_space.high[0]
        return float(np.clip(np.asarray(action).reshape(-1)[0], low, high)) * self.accel_scale_ms2


def make_sb3_driver(spec: str, source: str = "--driver") -> SB3Driver:
    """Build the driver of a spec ``sb3:<path.zip>[,algo=PPO][,accel_scale_ms2=1.0]``."""
    name, positional, keywords = parse_spec(spec, source)
    if name != "sb3" or len(positional) != 1:
        raise InputError(f"expected sb3:<path.zip>[,algo=PPO][,accel_scale_ms2=1.0] (got {spec!r})", file=source)
    kwargs = typed_kwargs(SB3Driver.load, keywords, source, skip=("path",))
    return SB3Driver.load(positional[0], **kwargs)

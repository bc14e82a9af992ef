"""The runner hook that turns every warning onset into an alert (``testbed run --alerts template|llm``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from envs.suite import Suite
from envs.truth import EpisodeInfo, StepTruth
from testbed.alerts.builder import AlertBuilder, make_backend
from testbed.alerts.legality import RuleBase
from testbed.observers import EpisodeObserver


def roads_of(suites: Sequence[Suite]) -> dict[str, dict]:
    """Per expanded scenario id, what the legality rules need of its road: lane count and limit [m/s]."""
    return {sc.id: {"lanes_count": sc.road.lanes, "speed_limit_ms": sc.road.speed_limit_kmh / 3.6}
            for suite in suites for sc in suite.scenarios}


class AlertObserver(EpisodeObserver):
    """Builds one alert per warning onset; picklable (the rule base and backend are made lazily per process).

    :param backend: ``template`` or ``llm``
    :param rules_path: legality rule base YAML (None = the bundled ``rules.yaml``)
    :param llm_url: chat-completions endpoint of the ``llm`` backend
    :param llm_model: model name of the ``llm`` backend
    :param timeout_s: request timeout of the ``llm`` backend [s]
    :param api_key_env: environment variable with the ``llm`` endpoint's bearer token
    :param roads: per scenario id, what is known of its road (``speed_limit_ms``, ``lanes_count``)
    """

    def __init__(self, backend: str = "template", *, rules_path: str | None = None, llm_url: str | None = None,
                 llm_model: str | None = None, timeout_s: float = 2.0, api_key_env: str | None = None,
                 roads: Mapping[str, dict] | None = None) -> None:
        self.backend = backend
        self.rules_path = rules_path
        self.llm: dict[str, Any] = {"url": llm_url, "model": llm_model, "timeout_s": timeout_s, "api_key_env": api_key_env}
        self.roads = dict(roads or {})
        make_backend(backend, **self.llm)  # validate the options in the parent process, before any worker starts
        RuleBase.load(rules_path)
        self._builder: AlertBuilder | None = None

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_builder": None}

    @property
    def builder(self) -> AlertBuilder:
        if self._builder is None:
            self._builder = AlertBuilder(RuleBase.load(self.rules_path), make_backend(self.backend, **self.llm))
        return self._builder

    def on_warning(self, episode: EpisodeInfo, truth: StepTruth, probability: float) -> dict | None:
        return self.builder.build(truth, episode, probability, road=self.roads.get(episode.scenario_id))

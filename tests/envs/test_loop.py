"""The one episode loop: every decision step with the terminal one, the decision sent, frames on demand."""

from __future__ import annotations

import math

from envs.brake import BrakeConfig
from envs.loop import episode_steps, rollout
from envs.suite import parse_suite

SUITE = {"suite": "loop", "defaults": {"duration_s": 3.0, "fps": 10, "physics_hz": 30}, "scenarios": [
    {"id": "ccrs", "family": "ccrs", "ego": {"speed_kmh": 40}, "camera": {"width": 32, "height": 24},
     "actors": [{"id": "gvt", "type": "car", "lane": 0, "gap_m": 30.0, "speed_kmh": 0}],
     "expect": {"baseline": "collision"}}]}


class Countdown:
    """An anticipator that needs frames and counts them."""

    fps = None
    needs_frames = True
    operating_point = 0.5

    def __init__(self) -> None:
        self.frames = 0

    def reset(self, episode) -> None:  # noqa: ANN001
        self.frames = 0

    def step(self, frame, truth) -> float:  # noqa: ANN001
        self.frames += frame is not None
        return 1.0 if truth.ttc_s < 1.5 else 0.0


class BrakeOnWarning:
    def reset(self, episode, operating_point) -> None:  # noqa: ANN001
        """Stateless."""

    def step(self, truth, probability):  # noqa: ANN001, ANN201
        from policies import Decision

        return Decision(bool(probability), 8.0 if probability else 0.0)


def test_the_loop_yields_every_step_and_the_baseline_equals_rollout():
    sc = parse_suite(SUITE, "loop.yaml").scenarios[0]
    steps = list(episode_steps(sc, 0))
    assert [s.truth for s in steps] == rollout(sc, 0)
    assert steps[-1].done and not any(s.done for s in steps[:-1]) and steps[-1].truth.collided
    assert all(math.isnan(s.probability) and not s.warning and s.brake_demand_ms2 == 0.0 for s in steps)


def test_frames_are_rendered_once_per_step_and_the_decision_is_sent():
    sc = parse_suite(SUITE, "loop.yaml").scenarios[0]
    anticipator = Countdown()
    steps = []
    for step in episode_steps(sc, 0, brake=BrakeConfig.ideal(), anticipator=anticipator, policy=BrakeOnWarning()):
        frame = step.frame()
        assert frame is step.frame() and frame.shape == (24, 32, 3)  # the anticipator's own frame, reused
        steps.append(step)
    assert anticipator.frames == len(steps)
    assert any(s.brake_demand_ms2 > 0 for s in steps)
    # each decision is what the environment received next (the terminal one is never sent)
    assert [s.truth.brake_demand_ms2 for s in steps[1:]] == [s.brake_demand_ms2 for s in steps[:-1]]

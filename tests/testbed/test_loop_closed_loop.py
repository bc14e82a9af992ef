"""The closed loop on the real scenario environment: closed-form braking, counterfactual accounting, determinism."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from envs.brake import BrakeConfig
from envs.errors import InputError
from envs.scenario import G_MS2, Scenario
from model.anticipator import Anticipator
from model.registry import make_anticipator
from policies import make_policy
from testbed.results import read_episode_csv
from testbed.runner import EpisodeJob, RunConfig, run_episode, run_suites, simulate


def ccrs(speed_kmh=50.0, gap_m=60.0, surface="dry", sid="ccrs", expect=None, trials=1, duration_s=8.0):
    return Scenario(id=sid, family="ccrs", suite="loop", duration_s=duration_s, fps=20, physics_hz=60, trials=trials,
                    conditions={"surface": surface}, ego={"speed_kmh": speed_kmh},
                    actors=[{"id": "gvt", "type": "car", "lane": 0, "gap_m": gap_m, "speed_kmh": 0.0}],
                    expect=expect or {"baseline": "collision", "collision": False})


def safe_follow(sid="follow"):
    """Lead at the ego's speed 40 m ahead: never closing (false-alarm family)."""
    return Scenario(id=sid, family="false-alarm", suite="loop", duration_s=4.0, fps=20, physics_hz=60,
                    ego={"speed_kmh": 72.0},
                    actors=[{"id": "lead", "type": "car", "lane": 0, "gap_m": 40.0, "speed_kmh": 72.0}],
                    expect={"baseline": "safe", "warning": False, "false_activation_g": {"max": 0.25}})


@pytest.mark.parametrize("surface", ["dry", "wet"])
def test_ttc_aeb_closed_form_against_a_stationary_target(surface):
    """Ideal brake (latency 0, jerk inf): avoided iff the gap at the decision exceeds v²/(2a), else impact
    sqrt(v² - 2 a gap); the wet surface caps a at 0.6 g. Tolerance: the distance of one decision step."""
    v = 50 / 3.6
    a = min(8.0, {"dry": 0.9, "wet": 0.6}[surface] * G_MS2)
    tol_m = v / 20
    scenario = ccrs(surface=surface)
    outcomes = set()
    for ttc_s in (0.5, 0.8, 1.1, 1.4):
        config = RunConfig(policy=f"ttc-aeb:ttc_s={ttc_s},latency_s=0,jerk_ms3=inf,decel_ms2=8")
        r = run_episode(EpisodeJob(scenario, 0, 0), config)
        assert r["status"] == "ok", r.get("error")
        policy_run = simulate(scenario, 0, BrakeConfig(latency_s=0.0, jerk_ms3=math.inf),
                              anticipator=make_anticipator("ttc-oracle"), policy=make_policy(config.policy))
        log = policy_run.log
        i = next(k for k, d in enumerate(log.brake_demand_ms2) if d > 0)
        gap, v_dec = log.truths[i].gap_m, log.truths[i].ego.speed_ms
        assert v_dec == pytest.approx(v)
        stop_m = v_dec**2 / (2 * a)
        assert max(t.brake_decel_ms2 for t in log.truths) == pytest.approx(a)
        if gap > stop_m + tol_m:
            assert not r["collision"]
            assert r["min_gap_m"] == pytest.approx(gap - stop_m, abs=tol_m)
            outcomes.add("avoided")
        elif gap < stop_m - tol_m:
            assert r["collision"]
            lo = math.sqrt(max(0.0, v_dec**2 - 2 * a * (gap + tol_m)))
            hi = math.sqrt(v_dec**2 - 2 * a * (gap - tol_m))
            assert lo <= r["impact_speed_ms"] <= hi
            outcomes.add("collision")
    assert outcomes == {"avoided", "collision"}  # the sweep straddles the boundary


def test_none_policy_intervention_equals_baseline():
    scenario = ccrs()
    base = simulate(scenario, 3, BrakeConfig()).log.truths
    none = simulate(scenario, 3, BrakeConfig(), anticipator=make_anticipator("ttc-oracle"), policy=make_policy("none"))
    assert none.log.truths == base
    r = run_episode(EpisodeJob(scenario, 0, 3), RunConfig(policy="none"))
    assert r["collision"] == r["baseline"]["collision"] and r["impact_speed_ms"] == r["baseline"]["impact_speed_ms"]
    assert r["impact_speed_reduction_ms"] == 0.0 and r["neuroncap_score"] == 0.0


def test_driver_brakes_reaction_s_after_the_warning_in_the_loop():
    r = run_episode(EpisodeJob(ccrs(gap_m=80.0), 0, 0), RunConfig(policy="driver:reaction_s=1.2",
                                                                 anticipator="ttc-oracle:ttc0_s=3.0"))
    assert r["brake_onset_time_s"] - r["first_warning_time_s"] == pytest.approx(1.2, abs=1e-6)


def test_false_warning_and_false_activation_on_a_safe_scenario(tmp_path):
    scenario = safe_follow()
    quiet = run_episode(EpisodeJob(scenario, 0, 0), RunConfig(policy="warning-aeb"))
    assert quiet["passed"] and not quiet["false_warning"] and quiet["false_activation_g"] == 0.0
    noisy = run_episode(EpisodeJob(scenario, 0, 0), RunConfig(policy="warning-aeb:decel_ms2=4",
                                                              anticipator="noisy-oracle:false_alarm_rate=0.2,seed=1"),
                        out=tmp_path)
    assert noisy["false_warning"] and not noisy["baseline"]["collision"]
    assert noisy["false_activation_g"] == pytest.approx(4.0 / G_MS2, rel=1e-6)
    assert "warning: expected false, got true" in noisy["failures"]
    assert any(f.startswith("false_activation_g: 0.408") for f in noisy["failures"])
    rows = read_episode_csv(tmp_path / "episodes" / "loop_follow.csv.gz")
    assert {r["run"] for r in rows} == {"baseline", "intervention"}
    assert max(float(r["brake_decel_ms2"]) for r in rows if r["run"] == "intervention") == pytest.approx(4.0)


def test_anticipator_rate_must_divide_the_scenario_rate():
    suite = SimpleNamespace(suite="loop", scenarios=[ccrs()])
    with pytest.raises(InputError, match="anticipator runs at 15 Hz, scenario 'ccrs' at 20 Hz"):
        run_suites([suite], RunConfig(anticipator="ttc-oracle:fps=15"), out=None)
    r = run_episode(EpisodeJob(ccrs(), 0, 0), RunConfig(anticipator="ttc-oracle:fps=10"))
    assert r["status"] == "ok"


def _comparable(doc):
    return json.dumps({k: doc[k] for k in ("episodes", "summary")}, sort_keys=True)


@pytest.mark.slow
def test_workers_two_equals_one_and_cache_hits_are_identical(tmp_path):
    suite = SimpleNamespace(suite="loop", scenarios=[ccrs(sid=f"ccrs-{g}", gap_m=g) for g in (30.0, 60.0)] + [safe_follow()])
    config = RunConfig(policy="driver:miss_prob=0.5", anticipator="noisy-oracle:noise_std=0.5", cache_dir=tmp_path / "c")
    one = run_suites([suite], config, tmp_path / "one")
    assert len(list((tmp_path / "c").glob("*.json.gz"))) == 3
    two = run_suites([suite], config, tmp_path / "two", workers=2)  # baselines now come from the cache
    fresh = run_suites([suite], RunConfig(policy=config.policy, anticipator=config.anticipator), tmp_path / "fresh")
    assert _comparable(one) == _comparable(two) == _comparable(fresh)
    for name in ("loop_ccrs-30.0.csv.gz", "loop_follow.csv.gz"):
        assert (tmp_path / "one" / "episodes" / name).read_bytes() == (tmp_path / "two" / "episodes" / name).read_bytes()


class FrameProbe(Anticipator):
    """Reads real dashcam frames at 10 Hz and records the steps it was called at."""

    needs_frames = True
    fps = 10

    def reset(self, episode):
        self.calls = []

    def step(self, frame, truth):
        assert frame.dtype == np.uint8 and frame.shape == (224, 224, 3)
        self.calls.append(truth.step)
        return 0.0


def test_frames_reach_frame_anticipators_decimated_to_their_rate():
    probe = FrameProbe()
    run = simulate(ccrs(), 0, BrakeConfig(), anticipator=probe, policy=make_policy("none"))
    steps = [t.step for t in run.log.truths]
    assert probe.calls == [s for s in steps if s % 2 == 0]  # 20 Hz scenario, 10 Hz anticipator
    assert run.frames == []


def test_video_clip_is_written_and_referenced(tmp_path):
    import imageio.v3 as iio

    scenario = ccrs(gap_m=20.0, duration_s=2.0)
    r = run_episode(EpisodeJob(scenario, 0, 0), RunConfig(video=True), out=tmp_path)
    assert r["video"] == "episodes/loop_ccrs.mp4"
    frames = iio.imread(tmp_path / r["video"])
    rows = read_episode_csv(tmp_path / "episodes" / "loop_ccrs.csv.gz")
    assert len(frames) == sum(1 for row in rows if row["run"] == "intervention")
    assert frames[0].shape == (224, 224, 3) and frames[0].mean() > 20  # a lit scene, not a black frame

"""ScenarioEnv physics against closed-form kinematics: contact times and speeds, friction-limited stopping,
brake latency and jerk, no reversing, brake lights, indicators and timed lane changes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from loop_support import BrakingDriver

from envs.brake import BrakeActuator, BrakeConfig
from envs.loop import rollout
from envs.scenario import FRICTION_MU, G_MS2, Scenario
from envs.scenario_env import ScenarioEnv

PHYSICS_HZ = 100
DT = 1.0 / PHYSICS_HZ


def scenario(actors=(), ego_speed_ms=20.0, duration_s=8.0, **extra) -> Scenario:
    data = {"id": "t", "fps": 20, "physics_hz": PHYSICS_HZ, "duration_s": duration_s,
            "ego": {"lane": 1, "speed_kmh": ego_speed_ms * 3.6}, "actors": list(actors),
            "expect": {"baseline": "collision"}, **extra}
    return Scenario.model_validate(data)


@pytest.mark.parametrize("v, d, b, t0", [(20.0, 20.0, 6.0, 1.0), (13.8889, 12.0, 6.0, 1.0), (25.0, 30.0, 8.0, 2.0)])
def test_braking_lead_contact_time_and_speed(v, d, b, t0):
    """Lead and ego at v, gap d; the lead brakes at b from t0: contact at t0 + sqrt(2d/b), relative speed b*sqrt(2d/b)."""
    assert math.sqrt(2 * d / b) < v / b  # contact before the lead stops: the closed form applies
    events = [{"when": {"time_s": t0}, "do": {"brake": {"decel_ms2": b}}}]
    sc = scenario([{"id": "lead", "lane": 1, "gap_m": d, "speed_kmh": v * 3.6, "events": events}], ego_speed_ms=v)
    hit = rollout(sc)[-1].collision
    assert hit is not None and hit.actor_id == "lead"
    t_contact = t0 + math.sqrt(2 * d / b)
    assert abs(hit.time_s - t_contact) <= DT + 1e-9
    assert hit.impact_speed_ms == pytest.approx(b * math.sqrt(2 * d / b), abs=0.3)
    assert hit.ego_speed_ms == pytest.approx(v, abs=1e-9)


@pytest.mark.parametrize("v, d", [(10.0, 15.0), (22.2222, 40.0)])
def test_stationary_target_contact(v, d):
    """Stationary target at gap d: contact at d/v with relative speed v."""
    sc = scenario([{"id": "target", "lane": 1, "gap_m": d, "speed_kmh": 0}], ego_speed_ms=v)
    truths = rollout(sc)
    hit = truths[-1].collision
    assert hit is not None and abs(hit.time_s - d / v) <= DT + 1e-9
    assert hit.impact_speed_ms == pytest.approx(v, abs=0.3)
    assert truths[0].gap_m == pytest.approx(d)
    assert truths[0].ttc_s == pytest.approx(d / v)


def test_obstacle_contact():
    sc = scenario([{"id": "debris", "type": "obstacle", "lane": 1, "gap_m": 30.0}], ego_speed_ms=15.0)
    hit = rollout(sc)[-1].collision
    assert hit is not None and hit.actor_id == "debris" and abs(hit.time_s - 2.0) <= DT + 1e-9


@pytest.mark.parametrize("surface", sorted(FRICTION_MU))
def test_friction_limited_stopping_distance(surface):
    """A demand above mu*g stops the ego in v²/(2 mu g) (within one tick of travel); it never reverses."""
    v, mu = 20.0, FRICTION_MU[surface]
    sc = scenario(ego_speed_ms=v, duration_s=20.0, conditions={"surface": surface}, expect={"baseline": "safe"})
    truths = rollout(sc, demand=lambda t: 15.0, brake=BrakeConfig.ideal())
    distance = truths[-1].ego.x_m - truths[0].ego.x_m
    assert abs(distance - v * v / (2 * mu * G_MS2)) <= v * DT
    assert truths[-1].ego.speed_ms == 0.0
    assert max(t.brake_decel_ms2 for t in truths) == pytest.approx(mu * G_MS2)
    assert all(t.ego.speed_ms >= 0.0 for t in truths)


def test_latency_and_jerk_stopping_distance():
    """Dead time L then a ramp at jerk j to a = mu g: s = vL + v tau - j tau³/6 + (v - a²/2j)²/2a, tau = a/j."""
    v, latency, jerk = 20.0, 0.2, 40.0
    a = FRICTION_MU["dry"] * G_MS2
    tau = a / jerk
    expected = v * latency + v * tau - jerk * tau**3 / 6 + (v - a * a / (2 * jerk)) ** 2 / (2 * a)
    sc = scenario(ego_speed_ms=v, duration_s=20.0, expect={"baseline": "safe"})
    truths = rollout(sc, demand=lambda t: 15.0, brake=BrakeConfig(latency_s=latency, jerk_ms3=jerk))
    assert abs((truths[-1].ego.x_m - truths[0].ego.x_m) - expected) <= v * DT
    # during the dead time the speed is untouched
    assert all(t.ego.speed_ms == pytest.approx(v) for t in truths if t.time_s <= latency + 1e-9)


def test_actuator_unit_behaviour():
    act = BrakeActuator(BrakeConfig(latency_s=0.03, jerk_ms3=100.0, max_decel_ms2=8.0), friction_mu=0.9, physics_hz=100)
    out = [act.tick(20.0) for _ in range(15)]
    assert out[:3] == [0.0, 0.0, 0.0]  # 3 ticks of latency
    assert out[3] == pytest.approx(1.0)  # 100 m/s³ * 0.01 s
    assert max(out) == pytest.approx(8.0)  # system cap below mu*g = 8.83
    release = [act.tick(0.0) for _ in range(15)]
    assert release[2] == pytest.approx(8.0) and release[3] == pytest.approx(7.0)
    assert release[-1] == 0.0 and not act.engaged


@pytest.mark.parametrize("driver_b, aeb_b", [(3.0, 5.0), (3.0, 2.0), (0.0, 4.0)])
def test_brake_adds_to_a_braking_driver(driver_b, aeb_b):
    """The ego decelerates at the harder of driver and brake: v(t) = v0 - max(b_driver, b_aeb) t (a brake weaker
    than the driver no longer releases the driver's braking); the truth carries both decelerations."""
    v0 = 20.0
    sc = scenario(ego_speed_ms=v0, duration_s=2.0, expect={"baseline": "safe"})
    truths = rollout(sc, demand=lambda t: aeb_b, brake=BrakeConfig.ideal(), driver=BrakingDriver(driver_b))
    b = max(driver_b, aeb_b)
    assert truths[0].driver_decel_ms2 == 0.0 and truths[-1].time_s == pytest.approx(2.0)
    for t in truths[1:]:
        assert t.ego.speed_ms == pytest.approx(v0 - b * t.time_s, abs=1e-6)
        assert t.ego.accel_ms2 == pytest.approx(-b, abs=1e-6)
        assert t.driver_decel_ms2 == driver_b and t.brake_decel_ms2 == pytest.approx(aeb_b)


def test_cruise_holds_speed_and_stop_terminates():
    sc = scenario(ego_speed_ms=15.0, duration_s=3.0, expect={"baseline": "safe"})
    truths = rollout(sc)
    assert all(t.ego.speed_ms == pytest.approx(15.0) for t in truths)
    assert truths[-1].time_s == pytest.approx(3.0)
    stopped = rollout(scenario(ego_speed_ms=5.0, duration_s=10.0, expect={"baseline": "safe"}),
                      demand=lambda t: 8.0, brake=BrakeConfig.ideal())
    assert stopped[-1].ego.speed_ms == 0.0 and stopped[-1].time_s < 1.0  # ended early: stopped, nothing closing


def test_brake_lights_and_hold():
    events = [{"when": {"time_s": 1.0}, "do": {"brake": {"decel_ms2": 4.0}}}]
    sc = scenario([{"id": "lead", "lane": 1, "gap_m": 60.0, "speed_kmh": 36.0, "events": events},
                   {"id": "parked", "lane": 2, "gap_m": 30.0, "parked": True},
                   {"id": "queued", "lane": 0, "gap_m": 30.0}], ego_speed_ms=10.0, duration_s=5.0,
                  expect={"baseline": "safe"})
    truths = rollout(sc, demand=lambda t: 3.0 if t.time_s >= 1.0 else 0.0, brake=BrakeConfig.ideal())
    lead = [t.actor("lead") for t in truths]
    assert not any(s.brake_light for s, t in zip(lead, truths) if t.time_s <= 1.0)
    assert all(s.brake_light for s, t in zip(lead, truths) if 1.1 <= t.time_s <= 3.4)  # 4 m/s² for 2.5 s
    assert lead[-1].speed_ms == 0.0 and lead[-1].brake_light  # stopped, brakes held
    assert not any(t.actor("parked").brake_light for t in truths)
    assert all(t.actor("queued").brake_light for t in truths)
    assert truths[-1].ego.brake_light  # intervention braking at 3 m/s²


def test_signal_and_timed_lane_change():
    events = [{"when": {"time_s": 0.5}, "do": {"signal": {"side": "left", "duration_s": 1.0}}},
              {"when": {"time_s": 1.0}, "do": {"change_lane": {"to_lane": 1, "duration_s": 2.0}}}]
    sc = scenario([{"id": "cutter", "lane": 2, "gap_m": 40.0, "speed_kmh": 72.0, "events": events}],
                  ego_speed_ms=20.0, duration_s=4.0, expect={"baseline": "safe"})
    truths = rollout(sc)
    at = {round(t.time_s, 2): t.actor("cutter") for t in truths}
    assert at[0.4].indicator == "off" and at[1.0].indicator == "left" and at[1.6].indicator == "off"
    assert at[1.0].y_m == pytest.approx(7.5, abs=0.05)  # still in lane 2
    assert abs(at[2.0].y_m - (7.5 + 3.75) / 2) < 0.6  # halfway at half time
    assert at[3.0].y_m == pytest.approx(3.75, abs=0.15)  # in lane 1 at the end of duration_s
    assert at[3.0].lane_id == 1
    assert truths[-1].lead_id == "cutter"


def test_step_api_contract():
    sc = scenario([{"id": "lead", "lane": 1, "gap_m": 30.0, "speed_kmh": 36.0}], ego_speed_ms=20.0)
    env = ScenarioEnv(sc)
    obs, info = env.reset(seed=5, options={"brake": {"latency_s": 0.1, "jerk_ms3": 40.0}})
    assert env.brake.config == BrakeConfig(latency_s=0.1, jerk_ms3=40.0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert info["testbed_episode"].seed == 5 and info["testbed_episode"].physics_hz == PHYSICS_HZ
    assert info["truth"].lead_id == "lead" and info["truth"].ttc_s == pytest.approx(3.0)
    obs, reward, terminated, truncated, info = env.step(np.array([0.0], np.float32))
    assert info["truth"].step == 1 and info["truth"].time_s == pytest.approx(0.05)
    assert env.observation_space.contains(obs) and reward == 0.0 and not (terminated or truncated)
    assert env.unwrapped.road is env.road and len(env.road.vehicles) == 2
    truth = info["truth"]
    scalars = [truth.time_s, truth.gap_m, truth.ttc_s, truth.brake_decel_ms2, truth.ego.x_m, truth.ego.speed_ms,
               truth.actors[0].accel_ms2, truth.actors[0].heading_rad]
    assert all(type(x) is float for x in scalars)  # plain floats: they end up in CSV and JSON files
    with pytest.raises(ValueError):
        env.step(np.array([np.nan], np.float32))


def test_idm_driver_settles_at_the_equilibrium_gap():
    """IDM behind a lead at constant v < v0 settles at s = (s0 + v T) / sqrt(1 - (v/v0)^delta)."""
    v0, v = 100 / 3.6, 60 / 3.6
    sc = Scenario.model_validate({
        "id": "idm", "fps": 20, "physics_hz": 20, "duration_s": 60.0,
        "ego": {"lane": 1, "speed_kmh": 60, "target_speed_kmh": 100, "driver": "idm"},
        "actors": [{"id": "lead", "lane": 1, "gap_m": 60.0, "speed_kmh": 60}], "expect": {"baseline": "safe"}})
    last = rollout(sc)[-1]
    assert last.ego.speed_ms == pytest.approx(v, abs=0.05)
    assert last.gap_m == pytest.approx((5.0 + v * 1.5) / math.sqrt(1 - (v / v0) ** 4), abs=0.3)


def _box(x, y, heading, speed, length=4.5, width=1.8):
    from types import SimpleNamespace
    velocity = np.array([speed * math.cos(heading), speed * math.sin(heading)])
    return SimpleNamespace(position=np.array([x, y], float), heading=heading, velocity=velocity,
                           LENGTH=length, WIDTH=width)


def test_time_to_overlap_closed_form():
    from envs.scenario_env import time_to_overlap
    ego = _box(0.0, 0.0, 0.0, 10.0)
    # straight ahead: gap / closing = (20 - 4.5) / 10
    assert time_to_overlap(ego, _box(20.0, 0.3, 0.0, 0.0)) == pytest.approx(1.55)
    assert time_to_overlap(ego, _box(20.0, 0.0, 0.0, 12.0)) == math.inf  # pulling away
    # crossing from the right at 10 m/s toward -y... placed so both reach the conflict together:
    # along x |30 - 10t| < 2.25 + 0.9, along y |-30 + 10t| < 0.9 + 2.25  ->  t = (30 - 3.15) / 10
    assert time_to_overlap(ego, _box(30.0, -30.0, math.pi / 2, 10.0)) == pytest.approx(2.685)
    assert time_to_overlap(ego, _box(30.0, -20.0, math.pi / 2, 10.0)) == math.inf  # it passes 1 s earlier
    assert time_to_overlap(ego, _box(3.0, 1.0, 0.0, 10.0)) == 0.0  # overlapping now

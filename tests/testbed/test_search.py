"""testbed search: the robustness objective on hand-made episodes, a search on a space whose failure region is
known in closed form (a stationary target on ice), resume, found.yaml, safety maps and --compare."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from loop_support import approach

from envs.errors import InputError
from envs.scenario import FRICTION_MU, G_MS2
from envs.suite import load_suite
from testbed.cli import main
from testbed.runner import RunConfig, run_suites
from testbed.scoring import StepLog
from testbed.scoring import score_episode as score
from testbed.search import (
    GAP_CAP_M,
    SearchConfig,
    Space,
    failure,
    knn_classify,
    load_space,
    robustness,
    run_search,
    safety_map,
)

ICE_SUITE = """\
suite: ice
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 6.0
  road: {kind: highway, lanes: 3}
  conditions: {surface: ice}
  ego: {lane: 1, speed_kmh: 20, driver: cruise}
  expect: {baseline: collision}
scenarios:
  - id: ice-stationary
    family: ccrs
    actors:
      - {id: target, type: car, lane: 1, ttc_s: 3.0, speed_kmh: 0}
"""
SPEED_SPACE = "ranges:\n  ego.speed_kmh: [5.0, 40.0]\n"
TTC_S = 1.5
POLICY = f"ttc-aeb:ttc_s={TTC_S},latency_s=0,jerk_ms3=inf"  # a step to the friction cap at the first TTC <= 1.5 s
A_ICE = FRICTION_MU["ice"] * G_MS2  # the brake's friction cap mu*g on ice [m/s²]
DT_S = 1.0 / 20  # decision period: the TTC test first holds at some TTC in (ttc_s - dt, ttc_s]
TOL_KMH = 0.3  # physics ticks (60 Hz) and contact by polygon overlap


def threshold_kmh(ttc_s: float, a_ms2: float = A_ICE) -> tuple[float, float]:
    """Speeds [km/h] between which the crash stops being avoided: braking at a_max from gap v·T' stops in
    v²/(2 a_max), so it is avoided iff v < 2 a_max T', with T' in (ttc_s - dt, ttc_s]."""
    return 2 * a_ms2 * (ttc_s - DT_S) * 3.6, 2 * a_ms2 * ttc_s * 3.6


def log_of(truths, brake_ms2: float = 0.0) -> StepLog:
    log = StepLog()
    for t in truths:
        log.append(t, 0.0, False, brake_ms2 if t.brake_decel_ms2 > 0 else 0.0)
    return log


# ------------------------------------------------------------------------------------------- the objective


def test_robustness_of_an_avoided_crash_is_its_min_gap():
    # 20 m/s, 40 m from a stationary lead; braking 8 m/s² from t = 0 stops in 20²/16 = 25 m: 15 m short
    baseline = StepLog.passive(approach(v0_ms=20.0, gap0_m=40.0))
    entry = score(baseline, log_of(approach(v0_ms=20.0, gap0_m=40.0, brake_from_s=0.0, decel_ms2=8.0), 8.0), fps=20)
    assert entry["outcome"] == "avoided" and failure(entry) is None
    assert robustness(entry) == pytest.approx(15.0, abs=1e-6)


def test_robustness_of_a_collision_is_minus_its_impact_speed():
    # braking 8 m/s² from 1.0 s, 20 m short: contact at sqrt(20² - 2·8·20) = sqrt(80) m/s
    baseline = StepLog.passive(approach(v0_ms=20.0, gap0_m=40.0))
    entry = score(baseline, log_of(approach(v0_ms=20.0, gap0_m=40.0, brake_from_s=1.0, decel_ms2=8.0), 8.0), fps=20)
    assert failure(entry) == "collision"
    assert robustness(entry) == pytest.approx(-math.sqrt(80.0), abs=0.2)
    assert robustness(entry) == -entry["impact_speed_ms"]
    # an unbraked one: minus the full closing speed; a touching contact is still negative
    passive = score(baseline, StepLog.passive(approach(v0_ms=20.0, gap0_m=40.0)), fps=20)
    assert robustness(passive) == pytest.approx(-20.0)
    assert robustness({**passive, "impact_speed_ms": 0.0}) == -0.01


def test_robustness_of_a_look_alike_is_the_deceleration_left_below_the_false_activation_limit():
    safe = StepLog.passive(approach(v0_ms=20.0, lead_present=False))
    gentle = score(safe, log_of(approach(v0_ms=20.0, lead_present=False, brake_from_s=0.0, decel_ms2=1.0), 1.0), fps=20)
    assert failure(gentle) is None
    assert robustness(gentle) == pytest.approx(0.25 * G_MS2 - 1.0)
    hard = score(safe, log_of(approach(v0_ms=20.0, lead_present=False, brake_from_s=0.0, decel_ms2=4.0), 4.0), fps=20)
    assert failure(hard) == "false_activation"
    assert robustness(hard) == pytest.approx(0.25 * G_MS2 - 4.0) and robustness(hard) < 0
    # no lead ever in path and nothing braked in a crash the baseline had: the capped gap
    assert robustness({**gentle, "baseline": {"collision": True}, "min_gap_m": None}) == GAP_CAP_M


# ------------------------------------------------------------------------------------------- safety maps


def test_knn_classify_takes_the_majority_and_breaks_ties_by_the_nearest():
    train = np.array([[0.0, 0.0], [0.1, 0.0], [1.0, 1.0]])
    cls = np.array([1, 1, 0])
    assert knn_classify(train, cls, np.array([[0.05, 0.0], [0.9, 0.9]]), 1, 2).tolist() == [1, 0]
    assert knn_classify(train, cls, np.array([[0.9, 0.9]]), 3, 2).tolist() == [1]  # 2 of 3 votes
    assert knn_classify(train[1:], cls[1:], np.array([[0.9, 0.9]]), 2, 2).tolist() == [0]  # 1:1, the nearest wins


def test_safety_map_recovers_a_known_boundary(tmp_path):
    space_file = tmp_path / "space.yaml"
    space_file.write_text("ranges:\n  ego.speed_kmh: [0.0, 100.0]\n  actors.target.gap_m: [0.0, 50.0]\n"
                          "  conditions.surface: {choice: [dry, ice]}\n")
    space = load_space(space_file)
    rng = np.random.default_rng(0)
    records = []
    for v, g in rng.uniform([0, 0], [100, 50], size=(300, 2)):
        records.append({"status": "ok", "params": {"ego.speed_kmh": v, "actors.target.gap_m": g, "conditions.surface": "dry"},
                        "failure": "collision" if v / 100 + g / 50 > 1 else None})
    m = safety_map(space, records, "speed_kmh", "gap_m", resolution=21, k=5)
    gx, gy = np.meshgrid(m.xs, m.ys)
    truth = (gx / 100 + gy / 50 > 1).astype(int)
    off_boundary = np.abs(gx / 100 + gy / 50 - 1) > 0.1
    assert (m.classes[off_boundary] == truth[off_boundary]).all()
    assert m.grid_cost == (21 * 21, 21 * 21 * 2)
    with pytest.raises(InputError, match="unknown parameter"):
        safety_map(space, records, "speed_kmh", "nope")


def test_a_space_is_parsed_by_the_sample_grammar(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("ranges:\n  ego.speed_kmh: [50, 10]\n")
    with pytest.raises(InputError, match=r"ranges\.ego\.speed_kmh: low must be <= high"):
        load_space(bad)
    good = tmp_path / "good.yaml"
    good.write_text("ranges:\n  ego.speed_kmh|actors.target.speed_kmh: [10, 50]\n  conditions.surface: {choice: [dry]}\n")
    space = load_space(good)
    assert isinstance(space, Space) and [a.kind for a in space.axes] == ["int", "choice"]


# ------------------------------------------------------------------------------------------- searches


@pytest.fixture
def ice(tmp_path):
    suite = tmp_path / "ice.yaml"
    suite.write_text(ICE_SUITE)
    space = tmp_path / "space.yaml"
    space.write_text(SPEED_SPACE)
    return suite, space


def config(ice, policy: str = POLICY, **kw) -> SearchConfig:
    suite, space = ice
    return SearchConfig(suite, "ice-stationary", space, RunConfig(policy=policy, anticipator="ttc-oracle"), **kw)


@pytest.mark.slow
def test_a_search_finds_failures_only_inside_the_closed_form_region(ice, tmp_path):
    lo_kmh, hi_kmh = threshold_kmh(TTC_S)  # 15.36 .. 15.89 km/h
    state = run_search(config(ice, batch=8), 24, tmp_path / "s")
    speeds = [(r["params"]["ego.speed_kmh"], r) for r in state.trials]
    assert len(speeds) == 24 and all(r["status"] == "ok" for _, r in speeds)
    fails = [(v, r) for v, r in speeds if r["failure"]]
    assert fails
    # uniform points over the same space put the closed form to the test on the passing side too
    spread = run_search(config(ice, batch=8, sampler="random", seed=1), 16, tmp_path / "r")
    checked = speeds + [(r["params"]["ego.speed_kmh"], r) for r in spread.trials]
    assert any(not r["failure"] for _, r in checked) and any(r["failure"] for _, r in checked)
    for v, r in checked:
        if r["failure"]:
            assert v > lo_kmh - TOL_KMH and r["failure"] == "collision"
            # the impact speed of braking from gap v·T': sqrt(v² - 2 a v T')
            v_ms = v / 3.6
            lo_imp = math.sqrt(max(0.0, v_ms**2 - 2 * A_ICE * v_ms * TTC_S))
            hi_imp = math.sqrt(max(0.0, v_ms**2 - 2 * A_ICE * v_ms * (TTC_S - DT_S)))
            assert lo_imp - 0.15 <= r["impact_speed_ms"] <= hi_imp + 0.15
        elif v > hi_kmh + TOL_KMH:
            pytest.fail(f"{v} km/h avoided, above the closed-form threshold {hi_kmh:.2f} km/h")
        else:
            assert r["robustness"] > 0
    # found.yaml: valid entries, ids stating their parameters, that reproduce their failure when run
    found = load_suite(tmp_path / "s" / "found.yaml")
    assert len(found.scenarios) == len({r["scenario_id"] for _, r in fails})
    assert all(s.id.startswith("ice-stationary-speed_kmh") for s in found.scenarios)
    assert main(["scenarios", "validate", str(tmp_path / "s" / "found.yaml")]) == 0
    hashes = {r["scenario_id"]: r["simulation_hash"] for _, r in fails}
    doc = run_suites([found], RunConfig(policy=POLICY, anticipator="ttc-oracle"), tmp_path / "rerun")
    for e in doc["episodes"]:
        assert e["collision"] and not e["passed"] and "collision" in " ".join(e["failures"])
        assert e["simulation_hash"] == hashes[e["scenario_id"]]
    assert (tmp_path / "s" / "search.html").read_text().count("<img") == 0  # one axis: no pair to map
    assert (tmp_path / "s" / "trials.csv").read_text().count("\n") == 25


@pytest.mark.slow
def test_a_point_the_scenario_refuses_is_recorded_invalid_and_the_search_goes_on(ice, tmp_path):
    # each axis end is valid (check_space passes), but a target placed at a TTC must be slower than the ego: the
    # points with target >= ego are refused by the scenario, not run, and recorded as such
    suite, _ = ice
    space = tmp_path / "both.yaml"
    space.write_text("ranges:\n  ego.speed_kmh: [5.0, 40.0]\n  actors.target.speed_kmh: [0.0, 19.0]\n")
    state = run_search(config((suite, space), sampler="random", seed=0, batch=8), 24, tmp_path / "s")
    assert len(state.trials) == 24
    invalid = [r for r in state.trials if r["status"] == "invalid"]
    ran = [r for r in state.trials if r["status"] == "ok"]
    assert invalid and len(invalid) + len(ran) == 24
    for r in invalid:
        assert r["params"]["actors.target.speed_kmh"] >= r["params"]["ego.speed_kmh"]
        assert "faster than the actor" in r["error"] and r["robustness"] is None and r["failure"] is None
    assert all(r["params"]["actors.target.speed_kmh"] < r["params"]["ego.speed_kmh"] for r in ran)
    doc = json.loads((tmp_path / "s" / "search.json").read_text())
    assert doc["summary"]["invalid"] == len(invalid) and doc["summary"]["trials"] == 24
    rows = (tmp_path / "s" / "trials.csv").read_text().splitlines()[1:]
    assert sum(",invalid," in row for row in rows) == len(invalid) and len(rows) == 24


@pytest.mark.slow
def test_a_resumed_search_continues_its_study(ice, tmp_path):
    import optuna

    out = tmp_path / "s"
    first = run_search(config(ice, batch=4, sampler="tpe", seed=3), 8, out)
    assert len(first.trials) == 8

    def interrupt(_result):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):  # the next batch is asked, then stopped in its first episode
        run_search(config(ice, batch=4, sampler="tpe", seed=3), 12, out, on_result=interrupt)
    assert len(optuna.load_study(study_name="search", storage=f"sqlite:///{out / 'study.sqlite3'}").trials) == 12
    grown = run_search(config(ice, batch=4, sampler="tpe", seed=3), 12, out)
    assert len(grown.trials) == 12 and grown.trials[:8] == first.trials
    study = optuna.load_study(study_name="search", storage=f"sqlite:///{out / 'study.sqlite3'}")
    assert len(study.trials) == 12
    assert json.loads((out / "search.json").read_text())["summary"]["trials"] == 12
    # the same search in one go gives the same trials (the sampler is seeded per batch, not per process)
    straight = run_search(config(ice, batch=4, sampler="tpe", seed=3), 12, tmp_path / "straight")
    assert [(r["params"], r["robustness"]) for r in straight.trials] == [(r["params"], r["robustness"]) for r in grown.trials]
    # another search in the same folder is refused, as a one-line input error with exit 2
    with pytest.raises(InputError, match="another scenario, space or specs"):
        run_search(config(ice, policy="ttc-aeb", batch=4, seed=3), 12, out)
    suite, space = ice
    rc = main(["search", str(suite), "--scenario", "ice-stationary", "--space", str(space), "--policy", "ttc-aeb",
               "--budget", "12", "--out", str(out)])
    assert rc == 2


@pytest.mark.slow
def test_compare_shows_where_only_one_policy_fails(ice, tmp_path):
    # ttc_s = 1.5 s fails above ~15.9 km/h, ttc_s = 3.0 s above ~31.8 km/h: between them only A fails
    run_search(config(ice, batch=6, sampler="random", seed=1), 6, tmp_path / "a")
    run_search(config(ice, policy="ttc-aeb:ttc_s=3.0,latency_s=0,jerk_ms3=inf", batch=6, sampler="random", seed=2),
               6, tmp_path / "b")
    assert main(["search", "--compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "cmp")]) == 0
    doc = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert doc["points"] == 12 and doc["counts"]["only B fails"] == 0
    lo_a, _ = threshold_kmh(TTC_S)
    _, hi_b = threshold_kmh(3.0)
    for row in doc["rows"]:
        v = row["params"]["ego.speed_kmh"]
        if row["verdict"] == "only A fails":
            assert lo_a - TOL_KMH < v < hi_b + TOL_KMH
        if v > hi_b + TOL_KMH:
            assert row["verdict"] == "both fail"
    assert (tmp_path / "cmp" / "compare.csv").exists() and (tmp_path / "cmp" / "compare.html").exists()


def test_bad_search_input_is_one_line_and_exit_2(ice, tmp_path, capsys):
    suite, space = ice
    bad = tmp_path / "bad.yaml"
    bad.write_text("ranges:\n  ego.no_such_field: [1, 2]\n")
    rc = main(["search", str(suite), "--scenario", "ice-stationary", "--space", str(bad), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "ranges.ego.no_such_field" in err
    rc = main(["search", str(suite), "--scenario", "nope", "--space", str(space), "--out", str(tmp_path / "x")])
    assert rc == 2 and "no scenario 'nope'" in capsys.readouterr().err
    rc = main(["search", str(suite), "--scenario", "ice-stationary", "--space", str(space), "--sampler", "grid",
               "--out", str(tmp_path / "x")])
    assert rc == 2 and "--sampler" in capsys.readouterr().err
    rc = main(["search", str(suite), "--scenario", "ice-stationary", "--space", str(space), "--map", "speed_kmh,gap_m",
               "--out", str(tmp_path / "x")])
    assert rc == 2 and "--map: unknown parameter 'gap_m'" in capsys.readouterr().err
    rc = main(["search", "--out", str(tmp_path / "x")])
    assert rc == 2 and "required without --compare: SUITE, --scenario, --space" in capsys.readouterr().err


@pytest.mark.slow
def test_the_trials_do_not_depend_on_the_worker_count(ice, tmp_path):
    one = run_search(config(ice, batch=4, sampler="tpe", seed=5), 4, tmp_path / "one", workers=1)
    two = run_search(config(ice, batch=4, sampler="tpe", seed=5), 4, tmp_path / "two", workers=2)
    assert one.trials == two.trials
    assert (tmp_path / "one" / "found.yaml").read_bytes() == (tmp_path / "two" / "found.yaml").read_bytes()


@pytest.mark.slow
def test_a_search_on_ray_finds_what_the_local_pool_finds(ice, tmp_path, ray_session):
    from testbed.ray_executor import RayExecutor

    local = run_search(config(ice, batch=4, sampler="tpe", seed=5), 4, tmp_path / "local")
    ray = run_search(config(ice, batch=4, sampler="tpe", seed=5), 4, tmp_path / "ray", executor=RayExecutor(2))
    assert ray.trials == local.trials
    assert (tmp_path / "ray" / "found.yaml").read_bytes() == (tmp_path / "local" / "found.yaml").read_bytes()


@pytest.mark.slow
def test_cmaes_over_numbers_and_choices_fails_only_above_each_surfaces_threshold(ice, tmp_path):
    suite, _ = ice
    space = tmp_path / "space3.yaml"
    space.write_text("ranges:\n  ego.speed_kmh: [5.0, 40.0]\n  actors.target.ttc_s: [2.0, 4.0]\n"
                     "  conditions.surface: {choice: [ice, snow]}\n")
    state = run_search(SearchConfig(suite, "ice-stationary", space, RunConfig(policy=POLICY, anticipator="ttc-oracle"),
                                    sampler="cmaes", seed=0, batch=4), 12, tmp_path / "c")
    assert len(state.trials) == 12
    for r in state.trials:  # the start TTC (2-4 s, before the 1.5 s trigger) does not move the threshold
        lo, hi = threshold_kmh(TTC_S, FRICTION_MU[r["params"]["conditions.surface"]] * G_MS2)
        v = r["params"]["ego.speed_kmh"]
        assert (v > lo - TOL_KMH) if r["failure"] else (v < hi + TOL_KMH), (v, r["failure"], lo, hi)
    assert any(r["failure"] for r in state.trials)
    assert len(list((tmp_path / "c").glob("map-*.png"))) == 3  # every pair of the three parameters


@pytest.mark.slow
def test_a_boundary_search_closes_in_on_the_closed_form_threshold(ice, tmp_path):
    # --objective boundary minimises |robustness|: its best trials sit where avoiding turns into colliding, the
    # closed-form threshold speed; the study stores |robustness| and the records keep the signed value
    # (|robustness| is below 1 within about 3 km/h of the threshold: a min gap of v·T' - v²/2a on the avoided side,
    # the impact speed sqrt(v² - 2 a v T') on the other)
    lo_kmh, hi_kmh = threshold_kmh(TTC_S)
    state = run_search(config(ice, batch=4, objective="boundary"), 16, tmp_path / "b")
    best = sorted(state.trials, key=lambda r: abs(r["robustness"]))[:3]
    for r in best:
        assert lo_kmh - 4.0 < r["params"]["ego.speed_kmh"] < hi_kmh + 4.0, r["params"]
    assert any(r["robustness"] < 0 for r in state.trials) and any(r["robustness"] > 0 for r in state.trials)

    def off(trials):  # median distance of the last two batches to the threshold [km/h]
        return float(np.median([abs(r["params"]["ego.speed_kmh"] - lo_kmh) for r in trials[-8:]]))

    failing = run_search(config(ice, batch=4), 16, tmp_path / "f")  # the same seed and batches, the default objective
    assert off(state.trials) < off(failing.trials)
    doc = json.loads((tmp_path / "b" / "search.json").read_text())
    assert doc["identity"]["objective"] == "boundary"
    with pytest.raises(InputError, match="another scenario, space or specs"):  # not the failure search's study
        run_search(config(ice, batch=4), 16, tmp_path / "b")
    with pytest.raises(InputError, match="unknown objective"):
        run_search(config(ice, objective="edge"), 4, tmp_path / "e")

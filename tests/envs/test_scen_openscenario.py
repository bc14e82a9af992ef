"""OpenSCENARIO import: expressions, parameters and distributions, the rollouts of xosc files against their YAML
twins, the YAML written by ``testbed scenarios import`` (identical results), and broken or malicious files (one
line, exit 2). Every xosc file here is written by the tests (tests/osc_support.py)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from osc_support import (
    ALPHA_DEG,
    BETA_DEG,
    CBNA,
    CCC_2026,
    CCFTAP,
    CCR,
    CPNA,
    CROSSING,
    CUT_IN,
    distribution,
    ncap_turn_segments,
    synced_crossing,
    write_cbna,
    write_ccc_2026,
    write_ccfhol,
    write_ccftap,
    write_cpna,
    write_crossing,
    write_tree,
)

from envs.errors import InputError
from envs.loop import rollout
from envs.openscenario import load_openscenario, openscenario_yaml
from envs.openscenario.expr import ExpressionError, evaluate
from envs.openscenario.ncap import NCAP_TESTS
from envs.suite import load_suite, parse_suite
from testbed.cli import main
from testbed.scoring import FAMILY_NCAP_KPI

ROOT = Path(__file__).resolve().parents[2]

TWINS = """
suite: twins
defaults:
  fps: 20
  physics_hz: 60
  duration_s: 10.0
  road: {kind: highway, lanes: 2, lane_width_m: 3.5, length_m: 1500}
  ego: {lane: 0, speed_kmh: 50}
  expect: {baseline: collision}
scenarios:
  - id: ccrs
    actors: [{id: target, lane: 0, ttc_s: 4.0, speed_kmh: 0}]
  - id: ccrb
    actors:
      - id: target
        lane: 0
        gap_m: 12
        speed_kmh: 50
        events: [{when: {time_s: 1.0}, do: {brake: {decel_ms2: 6.0}}}]
"""


def cli(argv: list[str]) -> int:
    """Exit code of the testbed CLI run in-process."""
    try:
        return main(argv)
    except SystemExit as exit_:
        return int(exit_.code)


def one_line_error(capsys, argv: list[str]) -> str:
    """Run the CLI, expect exit 2 and exactly one stderr line; return it."""
    assert cli(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


# ------------------------------------------------------------------------------------------- expressions


@pytest.mark.parametrize("source, expected", [
    ("1 + 2 * 3", 7.0),
    ("(1 + 2) * 3", 9.0),
    ("$a / $b * $c", 12.0),          # left-associative: (8 / 2) * 3
    ("$a / ($b * $c)", 8.0 / 6.0),
    ("2 - 3 - 4", -5.0),
    ("-2 * 3", -6.0),                # unary minus binds tighter than *
    ("-$a + 1", -7.0),
    ("- -2", 2.0),
    ("2 * -3", -6.0),
    ("7 % 3", 1.0),
    ("-7 % 3", -1.0),                # the C remainder
    ("2.5e1 + .5", 25.5),
    ("sign(-3) * abs(-2)", -2.0),
    ("min(1.0, 100.0 - 75) + max(-1, -2)", 0.0),
    ("round(2.5) + round(-2.5)", 0.0),  # half away from zero
    ("floor(-1.5) + ceil(1.2)", 0.0),
    ("sqrt(16) + pow(2, 10)", 1028.0),
    ("$Ego_speed_kph / 3.6", 50 / 3.6),
    ("1 + 2 < 4", True),
    ("1 < 2 and 2 >= 3 or true", True),  # and binds tighter than or
    ("not 1 == 1", False),
    ("not $flag or false", False),
    ("$flag == true", True),
    ("65 * pi / 180", 65 * math.pi / 180),
    ("2 * 9 * cos(pi / 4) * sin(0.5 / 2)", 18 * math.cos(math.pi / 4) * math.sin(0.25)),  # Euro NCAP CCFtap's arc
    ("tan(pi / 4) + asin(1) * 2 / pi + acos(1) + atan(1) * 4 / pi", 3.0),
])
def test_expressions(source, expected):
    params = {"a": 8.0, "b": 2.0, "c": 3.0, "flag": True, "Ego_speed_kph": 50.0}
    assert evaluate(source, params) == pytest.approx(expected) if not isinstance(expected, bool) else \
        evaluate(source, params) is expected


@pytest.mark.parametrize("source, message", [
    ("__import__('os').system('true')", "unexpected character"),
    ("().__class__", "unexpected"),
    ("exec", "unknown name 'exec'"),
    ("open", "unknown name"),
    ("$missing + 1", "unknown parameter $missing"),
    ("1 +", "unexpected end"),
    ("1 / 0", "division by zero"),
    ("sqrt(-1)", "negative"),
    ("pow(10, 400)", "not"),
    ("min(1)", "takes 2 arguments"),
    ("asin(2)", "asin() is not defined for 2"),
    ("cos(1, 2)", "takes 1 argument"),
    ("true + 1", "needs numbers"),
    ("(" * 100 + "1" + ")" * 100, "nested deeper"),
    ("1" * 3000, "longer than"),
])
def test_bad_expressions_are_refused(source, message):
    with pytest.raises(ExpressionError, match=None) as err:
        evaluate(source, {"a": 1.0})
    assert message in str(err.value)


# ----------------------------------------------------------------------------------- twins and hashes


def contact_time(scenario) -> float:
    truths = rollout(scenario)
    assert truths[-1].collision is not None, scenario.id
    return truths[-1].collision.time_s


def test_ccrs_and_ccrb_xosc_roll_out_like_their_yaml_twins(tmp_path):
    base = write_tree(tmp_path)
    ccrs = load_openscenario(base).scenarios[0]
    (tmp_path / "ccrb.xosc").write_text(distribution("ccr.xosc", {
        "Scenario_ID": ["CCRb"], "Target_speed_kph": ["50"], "isBraking": ["true"], "Gap_m": ["12"], "Decel": ["6"]}))
    ccrb = load_openscenario(tmp_path / "ccrb.xosc").scenarios[0]
    twins = parse_suite(yaml.safe_load(TWINS), "twins.yaml")
    assert (ccrs.family, ccrb.family) == ("ccrs", "ccrb")
    assert ccrs.expect.ncap.kpi == ccrb.expect.ncap.kpi == "v_rel_impact"
    assert ccrb.actors[0].gap_m == 12 and ccrb.actors[0].events[0].when.time_s == 1.0  # delay after the placement
    tick = 1.0 / 60
    for osc, twin in ((ccrs, twins.get("ccrs")), (ccrb, twins.get("ccrb"))):
        assert abs(contact_time(osc) - contact_time(twin)) <= tick, osc.id


def test_distribution_expands_the_grid_with_ids_from_the_varying_values(tmp_path):
    write_tree(tmp_path)
    dist = tmp_path / "variations" / "grid.xosc"
    dist.parent.mkdir()
    dist.write_text(distribution("../ccr.xosc", {"Scenario_ID": ["CCRb"], "isBraking": ["true"],
                                                 "Gap_m": ["12", "40"], "Decel": ["2", "6"]},
                                 multi=[{"Target_speed_kph": "50", "Ego_speed_kph": "50"}]))
    suite = load_openscenario(dist)
    assert suite.suite == "grid"
    assert suite.ids == ["Gap_m12-Decel2", "Gap_m12-Decel6", "Gap_m40-Decel2", "Gap_m40-Decel6"]
    gaps = [(s.actors[0].gap_m, s.actors[0].events[0].do.brake.decel_ms2) for s in suite.scenarios]
    assert gaps == [(12, 2), (12, 6), (40, 2), (40, 6)]
    assert suite.scenarios[3].params == {"Scenario_ID": "CCRb", "isBraking": True, "Gap_m": 40, "Decel": 6,
                                         "Target_speed_kph": 50, "Ego_speed_kph": 50}
    assert all(s.family == "ccrb" for s in suite.scenarios)


def test_a_distribution_range_and_the_environment_catalog(tmp_path):
    write_tree(tmp_path)
    rng = ('<DeterministicSingleParameterDistribution parameterName="Ego_speed_kph"><DistributionRange stepWidth="5">'
           '<Range lowerLimit="10" upperLimit="20"/></DistributionRange></DeterministicSingleParameterDistribution>')
    text = distribution("ccr.xosc", {"Environment": ["WetNight"]}).replace("<Deterministic>", "<Deterministic>" + rng)
    (tmp_path / "range.xosc").write_text(text)
    suite = load_openscenario(tmp_path / "range.xosc")
    assert suite.ids == ["Ego_speed_kph10", "Ego_speed_kph15", "Ego_speed_kph20"]
    assert [s.ego.speed_kmh for s in suite.scenarios] == [10, 15, 20]
    assert suite.scenarios[0].conditions.model_dump() == {"weather": "rain", "lighting": "night_unlit", "surface": "wet"}


def test_import_writes_a_yaml_suite_with_identical_results(tmp_path, capsys):
    write_tree(tmp_path)
    dist = tmp_path / "ccrb.xosc"
    dist.write_text(distribution("ccr.xosc", {"Scenario_ID": ["CCRb"], "Target_speed_kph": ["50"],
                                              "isBraking": ["true"], "Gap_m": ["12", "40"]}))
    out = tmp_path / "ccrb.yaml"
    assert cli(["scenarios", "import", str(dist), "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert [s.content_hash() for s in load_suite(out).scenarios] == \
        [s.content_hash() for s in load_suite(dist).scenarios]
    docs = []
    for src in (dist, out):
        run = tmp_path / f"run-{src.suffix[1:]}"
        assert cli(["run", str(src), "--policy", "ttc-aeb", "--out", str(run), "--no-cache", "--no-report",
                    "--no-archive", "--alerts", "none"]) in (0, 1)
        docs.append(json.loads((run / "results.json").read_text()))
    capsys.readouterr()
    assert [e["episode_id"] for e in docs[0]["episodes"]] == ["ccrb/Gap_m12", "ccrb/Gap_m40"]
    assert docs[0]["episodes"] == docs[1]["episodes"]
    assert docs[0]["summary"] == docs[1]["summary"]


def test_scenarios_show_and_list_read_xosc(tmp_path, capsys):
    base = write_tree(tmp_path)
    assert cli(["scenarios", "list", str(base), "--ids"]) == 0
    assert capsys.readouterr().out.split() == ["ccr"]
    assert cli(["scenarios", "show", str(base), "ccr", "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["family"] == "ccrs" and shown["actors"][0]["id"] == "Target" and shown["duration_s"] == 10


def test_the_ego_is_named_by_ego_option(tmp_path, capsys):
    base = write_tree(tmp_path, ccr=CCR.replace('"Ego"', '"VUT"'))
    catalog = tmp_path / "catalogs" / "maneuvers" / "Maneuvers.xosc"
    catalog.write_text(catalog.read_text().replace('"Ego"', '"VUT"'))
    line = one_line_error(capsys, ["scenarios", "validate", str(base)])
    assert "no single entity named Ego" in line and "VUT, Target" in line
    assert cli(["scenarios", "validate", str(base), "--ego", "VUT"]) == 0


def test_ncap_kpis_agree_with_the_scoring_table():
    for _label, family, kpi in NCAP_TESTS.values():
        if family in FAMILY_NCAP_KPI:
            assert FAMILY_NCAP_KPI[family] == kpi, family


# -------------------------------------------------------------------------------- broken and malicious


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol1 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
<!ENTITY lol2 "&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;">
<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>
<OpenSCENARIO><FileHeader description="&lol3;"/></OpenSCENARIO>
"""
EXTERNAL = """<?xml version="1.0"?>
<!DOCTYPE x [<!ENTITY secret SYSTEM "file:///etc/passwd">]>
<OpenSCENARIO><FileHeader description="&secret;"/></OpenSCENARIO>
"""
DANGLING = '<?xml version="1.0"?>\n<OpenSCENARIO><FileHeader description="&nothere;"/></OpenSCENARIO>\n'


@pytest.mark.parametrize("text, message", [
    (BILLION_LAUGHS, "line 2: a DOCTYPE declaration (DTDs and entity declarations are refused)"),
    (EXTERNAL, "line 2: a DOCTYPE declaration"),
    (DANGLING, "line 2: undefined entity"),
    ("<OpenSCENARIO><FileHeader></OpenSCENARIO>", "mismatched tag"),
    ("", "no element found"),
])
def test_malicious_or_broken_xml_fails_with_one_line(tmp_path, capsys, text, message):
    path = tmp_path / "bad.xosc"
    path.write_text(text)
    line = one_line_error(capsys, ["scenarios", "validate", str(path)])
    assert line.startswith(f"error: {path}: invalid OpenSCENARIO: ") and message in line


def test_a_python_payload_in_an_expression_is_not_run(tmp_path, capsys):
    marker = tmp_path / "pwned"
    payload = f"${{__import__('os').system('touch {marker}')}}"
    base = write_tree(tmp_path, ccr=CCR.replace('value="${$Ego_speed_kph/3.6}"', f'value="{payload}"'))
    line = one_line_error(capsys, ["scenarios", "validate", str(base)])
    assert "ParameterDeclaration[_ego_ms]" in line and "unexpected character" in line
    assert not marker.exists()


@pytest.mark.parametrize("change, message", [
    (('name="Headway_s" parameterType="double" value="4"', 'name="Headway_s" parameterType="double" value="1"'),
     "violates its ValueConstraint (greaterOrEqual 2)"),
    (('entryName="TestCar"/></ScenarioObject>', 'entryName="NoSuchCar"/></ScenarioObject>'),
     "catalog 'Vehicles' has no entry 'NoSuchCar'"),
    (('dynamicsShape="linear" value="$Decel"', 'dynamicsShape="cubic" value="$Decel"'),
     "a cubic speed change does not map"),
    (('parameterRef="isBraking" rule="equalTo" value="true"', 'parameterRef="isBrakin" rule="equalTo" value="true"'),
     "unknown parameter 'isBrakin'"),
    (('s="{ego_s}"', 's="$Nope"'), "unknown parameter $Nope"),
    (('<Event name="BrakeEvent" priority="override">', '<Event name="BrakeEvent" priority="override" '
      'maximumExecutionCount="3">'), "maximumExecutionCount > 1 does not map"),
    (('<Actors selectTriggeringEntities="false"><EntityRef entityRef="Target"/></Actors>',
      '<Actors selectTriggeringEntities="false"><EntityRef entityRef="Ego"/></Actors>'),
     "a scripted ego action does not map"),
])
def test_unsupported_or_wrong_content_fails_with_one_line(tmp_path, capsys, change, message):
    text = CCR.replace(*change)
    assert text != CCR
    base = write_tree(tmp_path, ccr=text.replace('name="isBraking" parameterType="boolean" value="false"',
                                                 'name="isBraking" parameterType="boolean" value="true"'))
    line = one_line_error(capsys, ["scenarios", "validate", str(base)])
    assert message in line and str(tmp_path) in line and "(line " in line, line


def test_roads_that_do_not_map_fail_with_one_line(tmp_path, capsys):
    base = write_tree(tmp_path)
    road = tmp_path / "roads" / "straight.xodr"
    road.write_text(road.read_text().replace("<line/>", '<arc curvature="0.01"/>'))
    line = one_line_error(capsys, ["scenarios", "validate", str(base)])
    assert "straight.xodr" in line and "only straight roads map" in line
    road.write_text(road.read_text().replace("</OpenDRIVE>", '<junction id="1"/></OpenDRIVE>'))
    line = one_line_error(capsys, ["scenarios", "validate", str(base)])
    assert "every road outside the junction must be an approach of junction 1" in line
    road.write_text(road.read_text().replace('<junction id="1"/>', '<junction id="1"/><junction id="2"/>'))
    line = one_line_error(capsys, ["scenarios", "validate", str(base)])
    assert "one 4-way junction of straight arms" in line and "found 1 roads, 2 junctions" in line


def stochastic(scenario_file: str, body: str, runs: str = "5", seed: str | None = "7") -> str:
    """A Stochastic ParameterValueDistribution over ``scenario_file`` with the StochasticDistribution s ``body``."""
    seed_attr = "" if seed is None else f' randomSeed="{seed}"'
    return (distribution(scenario_file, {"Gap_m": ["12"]})
            .replace("<Deterministic>", f'<Stochastic numberOfTestRuns="{runs}"{seed_attr}>')
            .replace("</Deterministic>", "</Stochastic>")
            .replace(re.search(r"<DeterministicSingle.*?</DeterministicSingleParameterDistribution>",
                               distribution(scenario_file, {"Gap_m": ["12"]})).group(0), body))


NORMAL_SPEED = ('<StochasticDistribution parameterName="Ego_speed_kph"><NormalDistribution expectedValue="50" '
                'variance="25"><Range lowerLimit="40" upperLimit="55"/></NormalDistribution></StochasticDistribution>')
SET_ID = ('<StochasticDistribution parameterName="Scenario_ID"><ProbabilityDistributionSet>'
          '<Element value="CCRs" weight="1"/><Element value="CCRm" weight="3"/></ProbabilityDistributionSet>'
          '</StochasticDistribution>')
UNIFORM_GAP = ('<StochasticDistribution parameterName="Offset_m"><UniformDistribution><Range lowerLimit="-0.5" '
               'upperLimit="0.5"/></UniformDistribution></StochasticDistribution>')


def test_a_stochastic_distribution_draws_its_test_runs_from_the_seeded_generator(tmp_path):
    write_tree(tmp_path)
    (tmp_path / "s.xosc").write_text(stochastic("ccr.xosc", NORMAL_SPEED + SET_ID + UNIFORM_GAP))
    suite = load_openscenario(tmp_path / "s.xosc")
    # the documented order, by hand: one PCG64 generator seeded 7, each run draws speed, id, offset in file order
    rng = np.random.default_rng(7)
    expected = []
    for _ in range(5):
        speed = rng.normal(50, 5)
        while not 40 <= speed <= 55:
            speed = rng.normal(50, 5)
        sid = ["CCRs", "CCRm"][int(rng.choice(2, p=[0.25, 0.75]))]
        expected.append((round(speed, 6), sid, round(rng.uniform(-0.5, 0.5), 6)))
    got = [(s.params["Ego_speed_kph"], s.params["Scenario_ID"], s.params["Offset_m"]) for s in suite.scenarios]
    assert got == expected
    assert [s.ego.speed_kmh for s in suite.scenarios] == pytest.approx([e[0] for e in expected])
    assert suite.ids[0] == f"run0-Ego_speed_kph{expected[0][0]:.4g}-Scenario_ID{expected[0][1]}-Offset_m{expected[0][2]:.4g}"
    assert len(set(suite.ids)) == 5 and all(i.startswith(f"run{k}-") for k, i in enumerate(suite.ids))
    assert "5 test runs drawn (Stochastic)" in suite.description
    # the same file gives the same scenarios; another seed others; no seed is seed 0
    again = load_openscenario(tmp_path / "s.xosc")
    assert [s.content_hash() for s in again.scenarios] == [s.content_hash() for s in suite.scenarios]
    (tmp_path / "s8.xosc").write_text(stochastic("ccr.xosc", NORMAL_SPEED + SET_ID + UNIFORM_GAP, seed="8"))
    assert load_openscenario(tmp_path / "s8.xosc").scenarios[0].ego.speed_kmh != suite.scenarios[0].ego.speed_kmh
    (tmp_path / "s0.xosc").write_text(stochastic("ccr.xosc", NORMAL_SPEED, seed=None))
    (tmp_path / "s00.xosc").write_text(stochastic("ccr.xosc", NORMAL_SPEED, seed="0"))
    assert [s.ego.speed_kmh for s in load_openscenario(tmp_path / "s0.xosc").scenarios] == \
        [s.ego.speed_kmh for s in load_openscenario(tmp_path / "s00.xosc").scenarios]
    # the YAML written from it reloads to the same content
    text = openscenario_yaml(tmp_path / "s.xosc")
    assert [s.content_hash() for s in parse_suite(yaml.safe_load(text), "s.yaml").scenarios] == \
        [s.content_hash() for s in suite.scenarios]


def test_each_stochastic_kind_draws_its_documented_law():
    from envs.openscenario.distribution import draw
    from envs.openscenario.xmlsafe import Node

    def no(n, where, reason):
        return InputError(reason, field=where)

    def sample(node: Node, n: int = 20000) -> np.ndarray:
        rng = np.random.default_rng(3)
        return np.array([float(draw(node, rng, "d", no)) for _ in range(n)])

    rng_node = lambda lo, hi: Node("Range", {"lowerLimit": str(lo), "upperLimit": str(hi)})  # noqa: E731
    lognormal = sample(Node("LogNormalDistribution", {"expectedValue": "10", "variance": "4"}))
    assert lognormal.mean() == pytest.approx(10, abs=0.06) and lognormal.var() == pytest.approx(4, rel=0.06)
    assert (lognormal > 0).all()
    poisson = sample(Node("PoissonDistribution", {"expectedValue": "3"}, (rng_node(1, 4),)))
    assert set(np.unique(poisson)) == {1.0, 2.0, 3.0, 4.0}
    # truncated Poisson(3) on 1..4: P(k) ∝ 3^k / k!
    law = np.array([3 ** k / math.factorial(k) for k in range(1, 5)])
    assert np.bincount(poisson.astype(int), minlength=5)[1:] / len(poisson) == pytest.approx(law / law.sum(), abs=0.01)
    hist = sample(Node("Histogram", {}, (Node("HistogramBin", {"weight": "1"}, (rng_node(0, 1),)),
                                          Node("HistogramBin", {"weight": "3"}, (rng_node(10, 12),)))))
    assert ((hist >= 0) & (hist <= 1)).mean() == pytest.approx(0.25, abs=0.01)
    assert ((hist >= 10) & (hist <= 12)).mean() == pytest.approx(0.75, abs=0.01)
    assert hist[hist >= 10].mean() == pytest.approx(11, abs=0.02)
    normal = sample(Node("NormalDistribution", {"expectedValue": "2", "variance": "0"}), 10)
    assert (normal == 2).all()


@pytest.mark.parametrize(("body", "runs", "seed", "message"), [
    ('<StochasticDistribution parameterName="Gap_m"><UserDefinedDistribution type="x">f</UserDefinedDistribution>'
     "</StochasticDistribution>", "2", "1", "UserDefinedDistribution is defined by another tool"),
    ('<StochasticDistribution parameterName="Gap_m"><NormalDistribution expectedValue="0" variance="1">'
     '<Range lowerLimit="9" upperLimit="10"/></NormalDistribution></StochasticDistribution>', "2", "1",
     "no draw fell inside its Range"),
    (NORMAL_SPEED, "0", "1", "numberOfTestRuns must be a whole number from 1"),
    (NORMAL_SPEED, "2", "1.5", "randomSeed must be a whole number"),
    (NORMAL_SPEED + NORMAL_SPEED, "2", "1", "parameter 'Ego_speed_kph' is distributed twice"),
    ('<StochasticDistribution parameterName="Gap_m"><LogNormalDistribution expectedValue="-1" variance="1"/>'
     "</StochasticDistribution>", "2", "1", "expectedValue of a log-normal distribution must be > 0"),
    ('<StochasticDistribution parameterName="Scenario_ID"><ProbabilityDistributionSet><Element value="CCRs" '
     'weight="0"/></ProbabilityDistributionSet></StochasticDistribution>', "2", "1", "weights must be >= 0"),
    ('<StochasticDistribution parameterName="Gap_m"><UniformDistribution/></StochasticDistribution>', "2", "1",
     "needs a Range with lowerLimit and upperLimit"),
])
def test_a_broken_stochastic_distribution_is_one_line(tmp_path, capsys, body, runs, seed, message):
    write_tree(tmp_path)
    (tmp_path / "s.xosc").write_text(stochastic("ccr.xosc", body, runs=runs, seed=seed))
    line = one_line_error(capsys, ["scenarios", "validate", str(tmp_path / "s.xosc")])
    assert message in line and "s.xosc" in line and "Stochastic" in line


def test_a_distribution_that_is_both_kinds_and_missing_scenario_files_fail(tmp_path):
    write_tree(tmp_path)
    both = distribution("ccr.xosc", {"Gap_m": ["12"]}).replace(
        "<Deterministic>", '<Stochastic numberOfTestRuns="1"/><Deterministic>')
    (tmp_path / "s.xosc").write_text(both)
    with pytest.raises(InputError, match="a distribution is Deterministic or Stochastic, not both"):
        load_openscenario(tmp_path / "s.xosc")
    (tmp_path / "m.xosc").write_text(distribution("missing.xosc", {"Gap_m": ["12"]}))
    with pytest.raises(InputError, match="missing.xosc: no such file"):
        load_openscenario(tmp_path / "m.xosc")
    (tmp_path / "u.xosc").write_text(distribution("ccr.xosc", {"Gapp_m": ["12"]}))
    with pytest.raises(InputError, match="the distribution's value of 'Gapp_m': no such parameter is declared"):
        load_openscenario(tmp_path / "u.xosc")


def test_yaml_written_by_import_reloads_identically(tmp_path):
    base = write_tree(tmp_path)
    text = openscenario_yaml(base)
    again = parse_suite(yaml.safe_load(text), "again.yaml")
    assert [s.content_hash() for s in again.scenarios] == [s.content_hash() for s in load_openscenario(base).scenarios]


def test_lane_changes_indicators_and_run_triggers_map_onto_our_events(tmp_path):
    """RoadPosition, RelativeObjectPosition, LanePosition offsets, a relative speed, an indicator switched on and
    off around a relative lane change, a brake on a freespace distance and one on TTC (by distance)."""
    write_tree(tmp_path)
    (tmp_path / "cut.xosc").write_text(CUT_IN)
    [sc] = load_openscenario(tmp_path / "cut.xosc").scenarios
    assert (sc.ego.lane, sc.ego.speed_kmh, sc.duration_s, sc.family) == (0, 90, 12, "custom")
    cutter, lead = (a.model_dump(exclude_none=True, exclude_defaults=True) for a in sc.actors)
    assert cutter == {"id": "Cutter", "lane": 1, "gap_m": 25.5, "speed_kmh": 72.0, "events": [
        {"when": {"time_s": 1.0}, "do": {"signal": {"side": "left", "duration_s": 2.5}}},
        {"when": {"time_s": 1.5}, "do": {"change_lane": {"to_lane": 0, "duration_s": 2.0}}},
        {"when": {"ttc_s_below": 1.5}, "do": {"brake": {"decel_ms2": 3.0, "to_speed_kmh": 36.0}}}]}
    assert lead == {"id": "Lead", "lane": 0, "gap_m": 95.5, "lateral_m": -0.5, "speed_kmh": 72.0, "events": [
        {"when": {"gap_m_below": 40.0}, "do": {"brake": {"decel_ms2": 5.0}}}]}


def test_two_speed_changes_whose_order_depends_on_the_run_fail(tmp_path):
    write_tree(tmp_path)
    extra = CUT_IN.replace('<Event name="Brake" priority="parallel">', '''<Event name="Early" priority="parallel">
              <Action name="EarlyAction"><PrivateAction><LongitudinalAction><SpeedAction>
                <SpeedActionDynamics dynamicsShape="linear" value="1" dynamicsDimension="rate"/>
                <SpeedActionTarget><AbsoluteTargetSpeed value="25"/></SpeedActionTarget>
              </SpeedAction></LongitudinalAction></PrivateAction></Action>
              <StartTrigger><ConditionGroup><Condition name="t" delay="0" conditionEdge="none">
                <ByValueCondition><SimulationTimeCondition value="2" rule="greaterThan"/></ByValueCondition>
              </Condition></ConditionGroup></StartTrigger>
            </Event>
            <Event name="Brake" priority="parallel">''')
    (tmp_path / "cut.xosc").write_text(extra)
    with pytest.raises(InputError, match="several speed changes, one of them on a condition on the run"):
        load_openscenario(tmp_path / "cut.xosc")


def test_the_shipped_example_rolls_out_like_the_catalogue_ccrb():
    """scenarios/openscenario/ccrb-variations.xosc (12 m, 6 m/s²) against scenarios/ccr.yaml's CCRb twin."""
    examples = ROOT / "scenarios" / "openscenario"
    osc = load_suite(examples / "ccrb-variations.xosc").get("Gap_m12-Decel6")
    twin = load_suite(ROOT / "scenarios" / "ccr.yaml").get("ccrb-50kmh-12m-6ms2")
    assert (osc.family, osc.expect.baseline) == (twin.family, twin.expect.baseline)
    assert abs(contact_time(osc) - contact_time(twin)) <= 1.0 / twin.physics_hz
    assert len(load_suite(examples / "ccrs-variations.xosc").scenarios) == 15


STOP_GROUP = """<ConditionGroup><Condition name="c" delay="0" conditionEdge="none"><ByEntityCondition>
  <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Ego"/></TriggeringEntities>
  <EntityCondition>{}</EntityCondition></ByEntityCondition></Condition></ConditionGroup>"""


@pytest.mark.parametrize("condition, duration", [
    ('<RelativeSpeedCondition value="-1" rule="lessThan" entityRef="Target"/>', 9.0),
    ('<RelativeDistanceCondition freespace="true" relativeDistanceType="longitudinal" value="20" rule="greaterThan" '
     'entityRef="Target"/>', 9.0),
    ('<SpeedCondition value="3" rule="lessThan"/>', 9.0),
    ('<RelativeDistanceCondition freespace="true" relativeDistanceType="longitudinal" value="20" rule="lessThan" '
     'entityRef="Target"/>', None),
])
def test_stop_triggers_end_of_test_conditions_and_the_predicted_duration(tmp_path, condition, duration):
    """Euro NCAP end-of-test conditions leave duration_s to the importer's rule (contact at 4 s + 5 s); a stop on a
    closing distance would cut the run short, which our format cannot say."""
    start = CCR.index("    <StopTrigger>")
    end = CCR.index("</StopTrigger>") + len("</StopTrigger>")
    text = CCR[:start] + "    <StopTrigger>" + STOP_GROUP.format(condition) + "</StopTrigger>" + CCR[end:]
    base = write_tree(tmp_path, ccr=text)
    if duration is None:
        with pytest.raises(InputError, match="a stop on a run condition"):
            load_openscenario(base)
    else:
        assert load_openscenario(base).scenarios[0].duration_s == duration


def test_crossing_xosc_files_roll_out_like_the_catalogue_crossings(tmp_path):
    """An X-intersection: straight crossing from the left, a target setting off from the right, a left turn
    (an AssignRouteAction) across an oncoming car, against scenarios/crossing.yaml."""
    write_crossing(tmp_path)
    (tmp_path / "x.xosc").write_text(distribution("crossing.xosc", {}, multi=[
        {"Target_road": "2"},
        {"Target_road": "4", "Target_lane": "1", "Target_s": "5.55", "Target_kph": "0", "Start_time": "2.5",
         "Ego_kph": "40"},
        {"Target_road": "3", "Target_distance": "30", "Ego_distance": "30", "Ego_kph": "30", "Ego_exit": "2"}]))
    left, from_stop, turn = load_openscenario(tmp_path / "x.xosc").scenarios
    assert [a.approach for s in (left, from_stop, turn) for a in s.actors] == ["left", "right", "oncoming"]
    assert (turn.ego.turn, from_stop.actors[0].events[0].do.kind) == ("left", "cross")
    assert left.family == "crossing" and left.expect.ncap.kpi == "v_impact"
    twins = load_suite(ROOT / "scenarios" / "crossing.yaml")
    for osc, twin_id in ((left, "crossing-ego50-target30-left"), (from_stop, "crossing-from-stop-right"),
                         (turn, "left-turn-across-oncoming")):
        twin = twins.get(twin_id)
        assert abs(contact_time(osc) - contact_time(twin)) <= 1.0 / twin.physics_hz, twin_id


def test_world_and_road_positions_on_an_approach_lane_place_like_lane_positions(tmp_path, capsys):
    """The crossing template's ego as a RoadPosition (road 1, t = -1.75: lane -1's centre) and its target as a
    WorldPosition (road 2 runs east from x = -160: s = 120.45 is x = -39.55, lane -1 at y = -1.75): the same
    scenario. Off a lane's centre line, or heading out of the junction, is one line."""
    base = write_crossing(tmp_path)
    lanes = load_suite(base).scenarios[0]
    ego = '<LanePosition roadId="1" laneId="-1" s="${160 - 3.55 - $Ego_distance}"/>'
    target = '<LanePosition roadId="$Target_road" laneId="$Target_lane" s="$Target_s"/>'
    assert CROSSING.count(ego) == 1 and CROSSING.count(target) == 1
    text = CROSSING.replace(ego, '<RoadPosition roadId="1" s="${160 - 3.55 - $Ego_distance}" t="-1.75"/>')
    base.write_text(text.replace(target, '<WorldPosition x="-39.55" y="-1.75" h="0"/>'))
    assert load_suite(base).scenarios[0].content_hash() == lanes.content_hash()
    for where, reason in (('x="-39.55" y="-1.0" h="0"', "is not on the centre of an approach lane"),
                          ('x="-39.55" y="-1.75" h="3.14159"', "heads +180 deg off its approach lane")):
        base.write_text(text.replace(target, f"<WorldPosition {where}/>"))
        assert reason in one_line_error(capsys, ["scenarios", "validate", str(base)])


def test_crossing_positions_that_do_not_map_fail(tmp_path, capsys):
    base = write_crossing(tmp_path)
    base.write_text(CROSSING.replace('value="-1"/>\n    <ParameterDeclaration name="Target_s"',
                                     'value="1"/>\n    <ParameterDeclaration name="Target_s"'))
    line = one_line_error(capsys, ["scenarios", "validate", str(base)])
    assert "lane 1 of road 2 leaves the intersection" in line
    base.write_text(CROSSING.replace('name="Target_road" parameterType="string" value="2"',
                                     'name="Target_road" parameterType="string" value="1"'))
    line = one_line_error(capsys, ["scenarios", "validate", str(base)])
    assert "starts on the ego's own approach" in line


MUTANT_VALUES = ["", "-1", "0", "1e400", "nan", "$nope", "${1/0}", "${", "abc", "true", "99999999", "-0.5", "2"]


@pytest.mark.parametrize("template", ["ccr", "cut-in", "crossing", "road", "cpna", "cbna", "ccc2026", "ccftap"])
def test_mutated_files_load_or_fail_with_one_input_error(tmp_path, template):
    """Seeded mutations of every attribute kind: a file loads, or fails with an InputError naming the file
    (never another exception, never a traceback)."""
    import random
    import re

    rng = random.Random(template)
    base = write_crossing(tmp_path) if template == "crossing" else write_tree(tmp_path)
    if template == "cpna":
        base = write_cpna(tmp_path, parked=((140.0, -4.55),))
    if template == "cbna":
        base = write_cbna(tmp_path)
    if template == "ccc2026":
        base = write_ccc_2026(tmp_path)
    if template == "ccftap":
        base = write_ccftap(tmp_path, straight_m=89.37)
    if template == "cut-in":
        base = tmp_path / "cut.xosc"
        base.write_text(CUT_IN)
    target = tmp_path / "roads" / "straight.xodr" if template == "road" else base
    original = target.read_text()
    attrs = list(re.finditer(r'(\w+)="([^"]*)"', original))
    for k in range(60):
        m = rng.choice(attrs)
        text = original[:m.start(2)] + rng.choice(MUTANT_VALUES) + original[m.end(2):]
        target.write_text(text)
        try:
            load_suite(base)
        except InputError as err:
            assert str(err).startswith(str(tmp_path)) and "\n" not in str(err), (k, m.group(0), str(err))
    target.write_text(original)


@pytest.mark.parametrize("height_m, size", [(1.8, "adult"), (1.15, "child")])
def test_pedestrian_and_bicycle_entities_map_to_vru_actors(tmp_path, height_m, size):
    """A ``Pedestrian`` becomes our pedestrian (a child below 1.4 m), a bicycle our cyclist, placed as the file
    places them."""
    walker = (f'<Pedestrian name="p" mass="70" pedestrianCategory="pedestrian"><BoundingBox><Center x="0" y="0" '
              f'z="0.9"/><Dimensions width="0.5" length="0.3" height="{height_m}"/></BoundingBox></Pedestrian>')
    text = re.sub(r'<CatalogReference catalogName="Vehicles" entryName="TestCar">.*?</CatalogReference>\s*'
                  r'(</ScenarioObject>\s*</Entities>)', walker + r"\1", CCR, flags=re.S)
    assert text != CCR
    sc = load_suite(write_tree(tmp_path, ccr=text)).scenarios[0]
    target = sc.actors[0]
    assert (target.type, target.size, target.lane) == ("pedestrian", size, 0)
    bike = text.replace(walker, '<Vehicle name="b" vehicleCategory="bicycle"><BoundingBox><Center x="0" y="0" z="0.9"/>'
                                '<Dimensions width="0.6" length="1.9" height="1.8"/></BoundingBox>'
                                '<Performance maxSpeed="10" maxAcceleration="3" maxDeceleration="6"/><Axles>'
                                '<FrontAxle maxSteering="0.5" wheelDiameter="0.7" trackWidth="0.1" positionX="0.6" '
                                'positionZ="0.35"/><RearAxle maxSteering="0" wheelDiameter="0.7" trackWidth="0.1" '
                                'positionX="-0.6" positionZ="0.35"/></Axles><Properties/></Vehicle>')
    assert load_suite(write_tree(tmp_path / "bike", ccr=bike)).scenarios[0].actors[0].type == "cyclist"


# ------------------------------------------------------------------------------------------ VRU crossings

EGO_MS = 40 / 3.6
EGO_S, SYNC_S = 100.0, 4.0
CROSS_S = EGO_S + SYNC_S * EGO_MS + 1.3 + 2.25 + 0.25   # the CPNA template's _cross_s (tests/osc_support.py)
EGO_T, EGO_W = -1.75, 1.8                                # the ego's lane centre (lane -1) and our car's width


@pytest.mark.parametrize("heading, start_t, end_t, impact_t, side, pct", [
    (math.pi / 2, -5.75, 6.0, -1.75, "near", 50.0),      # CPNA-50: from the right, struck at the centre
    (math.pi / 2, -6.2, 6.0, -2.2, "near", 25.0),        # CPNA-25: 0.45 m right of the centreline
    (-math.pi / 2, 2.25, -9.0, -1.75, "far", 50.0),      # CPFA-50: from the left (the oncoming lane)
])
def test_a_synchronised_crossing_collides_at_its_impact_location(tmp_path, heading, start_t, end_t, impact_t, side,
                                                                  pct):
    """A CPNA-like file (a pedestrian standing at the kerb, a straight polyline across, a SynchronizeAction to the
    ego) imports to a path whose baseline makes first contact when the file synchronises it (the ego's front at
    the walker's near face after Sync_time_s) and where: the contact's lateral position is the target's offset
    from the ego's centreline."""
    path = write_cpna(tmp_path, params={"VRU_heading": heading, "VRU_start_t": start_t, "VRU_end_t": end_t,
                                        "Impact_t": impact_t})
    sc = load_suite(path).scenarios[0]
    ped = sc.actors[0]
    assert (sc.family, ped.type, ped.size, ped.path.side) == ("cpna", "pedestrian", "adult", side)
    assert ped.path.impact_pct == pytest.approx(pct, abs=1e-6)
    assert ped.path.angle_deg == pytest.approx(90.0) and ped.path.start_m == pytest.approx(abs(impact_t - start_t))
    assert ped.path.lead_s == pytest.approx(0.0, abs=1e-6) and ped.speed_kmh == pytest.approx(5.0)
    # a standstill start that arrives on time at its final speed: 4 m in 4 s ending at 5 km/h
    v = 5 / 3.6
    assert ped.path.accel_ms2 == pytest.approx(v / (2 * (SYNC_S - ped.path.start_m / v)), rel=1e-5)
    hit = rollout(sc)[-1].collision
    assert hit is not None and hit.actor_id == "VRU"
    assert abs(hit.time_s - SYNC_S) <= 1.0 / sc.physics_hz + 1e-9
    assert hit.contact_lateral_m == pytest.approx(EGO_T - impact_t, abs=0.1)   # + right of the centreline


def test_a_timed_trajectory_without_synchronisation_keeps_its_own_timing(tmp_path):
    """Vertex times give the speed; without a SynchronizeAction the conflict point is where the path crosses the
    ego's centreline and ``lead_s`` is the file's own timing against the ego (closed form)."""
    text = re.sub(r'<Action name="VRUSync">.*?</Action>', "", CPNA, flags=re.S)
    v = 5 / 3.6
    text = text.replace('<TimeReference><None/></TimeReference>',
                        '<TimeReference><Timing domainAbsoluteRelative="absolute" scale="1" offset="0"/></TimeReference>')
    text = text.replace('y="$VRU_start_t" z="0" h="$VRU_heading"/></Position></Vertex>',
                        'y="$VRU_start_t" z="0" h="$VRU_heading"/></Position></Vertex>'.replace("<Vertex>", "")
                        ).replace("<Vertex><Position><WorldPosition x=\"$_cross_s\" y=\"$VRU_start_t\"",
                                  "<Vertex time=\"0\"><Position><WorldPosition x=\"$_cross_s\" y=\"$VRU_start_t\"")
    text = text.replace('<Vertex><Position><WorldPosition x="$_cross_s" y="$VRU_end_t"',
                        f'<Vertex time="{11.75 / v!r}"><Position><WorldPosition x="$_cross_s" y="$VRU_end_t"')
    sc = load_suite(write_cpna(tmp_path, text=text)).scenarios[0]
    ped = sc.actors[0]
    assert ped.speed_kmh == pytest.approx(5.0) and ped.path.accel_ms2 is None
    assert (ped.path.impact_pct, ped.path.start_m) == (pytest.approx(50.0), pytest.approx(4.0))
    assert ped.path.lead_s == pytest.approx(SYNC_S - 4.0 / v, abs=1e-6)   # it arrives 2.88 s in, the ego at 4 s


def test_a_parked_car_beside_the_path_is_its_obstruction(tmp_path, capsys):
    """A stationary car at the kerb, its front 1 m short of the walker's path and its side 1 m beyond the ego's,
    is the CPNCO obstruction (gap and lateral in closed form); a second one in line behind it (Euro NCAP's own
    CPNCO parks two) is its ``behind`` vehicle, gap 6 - 4.5 m; one beside it off that line does not map."""
    front_gap, side_gap = 1.0, 1.0
    x = CROSS_S - 0.25 - front_gap - (1.3 + 2.25)          # its reference point (rear axle)
    y = EGO_T - (EGO_W / 2 + side_gap + 1.8 / 2)           # its centre (the catalog car is 1.8 m wide)
    path = write_cpna(tmp_path, parked=((x, y),))
    sc = load_suite(path).scenarios[0]
    assert len(sc.actors) == 1
    ob = sc.actors[0].obstruction
    assert (ob.type, ob.gap_m, ob.lateral_m) == ("car", pytest.approx(front_gap), pytest.approx(side_gap))
    assert rollout(sc)[-1].collision.actor_id == "VRU"
    twice = load_suite(write_cpna(tmp_path / "two", parked=((x, y), (x - 6.0, y)))).scenarios[0]
    (walker,) = twice.actors
    assert walker.obstruction.gap_m == pytest.approx(front_gap)
    assert (walker.obstruction.behind.type, walker.obstruction.behind.gap_m) == ("car", pytest.approx(1.5))
    first = rollout(twice)[0]
    parked = {a.actor_id: a for a in first.actors}
    assert parked["VRU-obstruction"].x_m - parked["VRU-obstruction-behind"].x_m == pytest.approx(6.0)
    assert parked["VRU-obstruction"].y_m == pytest.approx(parked["VRU-obstruction-behind"].y_m)
    off_line = write_cpna(tmp_path / "off", parked=((x, y), (x - 6.0, y - 3.0)))
    line = one_line_error(capsys, ["scenarios", "validate", str(off_line)])
    assert "the vehicles in line behind it" in line


@pytest.mark.parametrize("change, where, message", [
    ({"vertex": '<Vertex><Position><WorldPosition x="${$_cross_s + 0.5}" y="0" z="0" h="0"/></Position></Vertex>'},
     "FollowTrajectoryAction/Trajectory/Shape", "is not straight"),
    ({"shape": '<Clothoid curvature="0.01" curvatureDot="0" length="10"/>'},
     "Shape", "a Clothoid trajectory does not map"),
    ({"params": {"Impact_t": -3.5, "VRU_start_t": -7.5}}, "FollowTrajectoryAction", "outside its 1.8 m width"),
    ({"params": {"Sync_time_s": 2.0}}, "SynchronizeAction", "faster than its final speed"),
    ({"text": CPNA.replace('<TargetPosition><WorldPosition x="$_cross_s"',
                           '<TargetPosition><WorldPosition x="${$_cross_s + 0.5}"')},
     "SynchronizeAction", "TargetPosition lies 0.5 m off the entity's path"),
    ({"text": CPNA.replace('<AbsoluteSpeed value="${$VRU_speed_kph / 3.6}"/>',
                           '<RelativeSpeedToMaster value="0.1" speedTargetValueType="factor"/>')},
     "SynchronizeAction", "RelativeSpeedToMaster does not map"),
    ({"params": {"VRU_end_t": -20.0}}, "FollowTrajectoryAction", "the conflict point lies"),
])
def test_vru_paths_that_do_not_map_fail_with_one_line(tmp_path, capsys, change, where, message):
    """A trajectory that is not one straight line, a curve, an impact off the ego's front, a synchronisation
    the target cannot keep or that names a point off its path: one line naming the element, exit 2."""
    path = write_cpna(tmp_path, **change)
    line = one_line_error(capsys, ["scenarios", "validate", str(path)])
    assert str(path) in line and where in line and message in line, line


def test_a_walker_starting_on_a_sidewalk_lane_is_placed_at_its_centre(tmp_path, capsys):
    """A LanePosition on a sidewalk beside the driving lanes (lanes -1, -2 of 3.5 m, a 0.5 m border, a 2 m
    sidewalk: its centre at t = -8.5 m, 0.25 m in with the offset) starts the crossing there: the same scenario as
    the WorldPosition of that point. A vehicle that is no road user on a path may not stand there (one line)."""
    start = '<WorldPosition x="$_cross_s" y="$VRU_start_t" z="0" h="$VRU_heading"/>'
    kerb = '<LanePosition roadId="0" laneId="-4" s="$_cross_s" offset="0.25"/>'
    assert CPNA.count(start) == 2   # Init and the first vertex
    world = load_suite(write_cpna(tmp_path / "w", params={"VRU_start_t": -8.25, "Sync_time_s": 6})).scenarios[0]
    path = write_cpna(tmp_path / "s", params={"Sync_time_s": 6}, text=CPNA.replace(start, kerb))
    road = tmp_path / "s" / "roads" / "straight.xodr"
    sidewalk = '<lane id="-4" type="sidewalk"><width sOffset="0" a="2.0" b="0" c="0" d="0"/></lane>'
    road.write_text(road.read_text().replace("</right>", sidewalk + "</right>"))
    lane = load_suite(path).scenarios[0]
    assert lane.actors[0].path.start_m == pytest.approx(8.25 - 1.75)
    assert lane.content_hash() == world.content_hash()
    path.write_text(CPNA.replace("laneId=\"-1\" s=\"$_ego_s\"", "laneId=\"-4\" s=\"$_ego_s\""))
    line = one_line_error(capsys, ["scenarios", "validate", str(path)])
    assert "lane -4 of road 0 is not a driving lane" in line


def test_a_walker_on_a_trajectory_along_the_lane_is_an_actor_along_it(tmp_path, capsys):
    """CPLA written as a trajectory: the walker stands 0.45 m right of the ego's lane centre (25 % from the right)
    and follows a timed polyline 40 m along the road at 5 km/h. It maps onto an actor along lane 0 at that
    offset and speed, its gap from the file's boxes (the walker's 0.32 m depth lies along the road now), and the
    cruising ego reaches it when the gap closes at the speed difference. Against the ego's direction: one line."""
    text = re.sub(r'<Action name="VRUSync">.*?</Action>', "", CPNA, flags=re.S)
    end = '<WorldPosition x="$_cross_s" y="$VRU_end_t" z="0" h="$VRU_heading"/>'
    assert text.count(end) == 1
    timed = (text.replace(end, '<WorldPosition x="${$_cross_s + 40}" y="$VRU_start_t" z="0" h="$VRU_heading"/>')
             .replace("<Vertex>", '<Vertex time="T">', 2).replace('time="T"', 'time="0"', 1)
             .replace('time="T"', 'time="28.8"', 1)
             .replace("<TimeReference><None/></TimeReference>", '<TimeReference><Timing domainAbsoluteRelative='
                                                                '"relative" scale="1" offset="0"/></TimeReference>'))
    path = write_cpna(tmp_path, params={"VRU_heading": 0, "VRU_start_t": -2.2}, text=timed)
    sc = load_suite(path).scenarios[0]
    walker = sc.actors[0]
    cross_s = 100 + 4 * EGO_MS + 1.3 + 2.25 + 0.25
    gap = cross_s - (100 + 1.3) - (4.5 + 0.32) / 2
    assert (walker.type, walker.lane, walker.path) == ("pedestrian", 0, None)
    assert walker.lateral_m == pytest.approx(0.45) and walker.speed_kmh == pytest.approx(5.0)
    assert walker.gap_m == pytest.approx(gap, abs=1e-6) and walker.events == []
    hit = rollout(sc)[-1].collision
    assert hit is not None and abs(hit.time_s - walker.gap_m / (EGO_MS - 5 / 3.6)) <= 1.0 / sc.physics_hz + 1e-9
    walk = ('<Action name="Walk"><PrivateAction><LongitudinalAction><SpeedAction><SpeedActionDynamics '
            'dynamicsShape="linear" value="1" dynamicsDimension="rate"/><SpeedActionTarget><AbsoluteTargetSpeed '
            'value="${5 / 3.6}"/></SpeedActionTarget></SpeedAction></LongitudinalAction></PrivateAction></Action>')
    untimed = text.replace(end, '<WorldPosition x="${$_cross_s + 40}" y="$VRU_start_t" z="0" h="$VRU_heading"/>')
    path.write_text(untimed.replace('<Action name="VRUTrajectory">', walk + '<Action name="VRUTrajectory">'))
    [event] = load_suite(path).scenarios[0].actors[0].events   # sets off from standing: our accelerate event
    assert event.do.kind == "accelerate" and event.when.time_s == 0.0
    assert (event.do.accelerate.accel_ms2, event.do.accelerate.to_speed_kmh) == (1.0, pytest.approx(5.0))
    path.write_text(timed.replace("${$_cross_s + 40}", "${$_cross_s - 40}"))
    assert "against the ego's direction does not map" in one_line_error(capsys, ["scenarios", "validate", str(path)])


def test_a_bicycle_crossing_and_a_stop_after_the_ego_has_crossed_its_path(tmp_path, capsys):
    """A CBNA-like bicycle (reference point at its rear axle, 0.6 m behind its centre) maps to our cyclist: its
    centre, not its reference point, meets the ego, and its 0.6 m handlebar lies along the road; Euro NCAP's
    stop on the ego's traveled distance ends the test once the ego is past the path and fails before."""
    bike = ('<Vehicle name="EBTa" vehicleCategory="bicycle"><BoundingBox><Center x="0.6" y="0" z="0.9"/>'
            '<Dimensions width="0.6" length="1.9" height="1.8"/></BoundingBox>'
            '<Performance maxSpeed="10" maxAcceleration="3" maxDeceleration="6"/><Axles>'
            '<FrontAxle maxSteering="0.5" wheelDiameter="0.7" trackWidth="0.1" positionX="1.2" positionZ="0.35"/>'
            '<RearAxle maxSteering="0" wheelDiameter="0.7" trackWidth="0.1" positionX="0" positionZ="0.35"/>'
            '</Axles><Properties/></Vehicle>')
    text = re.sub(r"<Pedestrian .*?</Pedestrian>", bike, CPNA, flags=re.S)
    stop = ('<ConditionGroup><Condition name="past" delay="0" conditionEdge="none"><ByEntityCondition>'
            '<TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Ego"/></TriggeringEntities>'
            '<EntityCondition><TraveledDistanceCondition value="{d}"/></EntityCondition></ByEntityCondition>'
            '</Condition></ConditionGroup>')
    timed = re.search(r'<ConditionGroup><Condition name="time".*?</ConditionGroup>', text, flags=re.S).group(0)
    params = {"VRU_start_t": -17.35, "VRU_speed_kph": 15, "Impact_t": -2.35}
    path = write_cpna(tmp_path, params=params, text=text.replace(timed, stop.format(d=60)))
    sc = load_suite(path).scenarios[0]
    bike_cfg = sc.actors[0]
    assert (bike_cfg.type, bike_cfg.path.side, bike_cfg.speed_kmh) == ("cyclist", "near", pytest.approx(15.0))
    assert bike_cfg.path.impact_pct == pytest.approx(50.0)          # centre at -2.35 + 0.6 = the ego's centreline
    hit = rollout(sc)[-1].collision
    closed_form = (CROSS_S - 0.3 - (EGO_S + 1.3 + 2.25)) / EGO_MS   # ego front at the handlebar's near edge
    # the distance stop is an end of the test: the predicted contact plus the margin, in half seconds
    assert sc.duration_s == math.ceil((closed_form + 5.0) * 2) / 2
    assert abs(hit.time_s - closed_form) <= 1.0 / sc.physics_hz + 1e-9
    assert hit.contact_lateral_m == pytest.approx(0.0, abs=0.1)
    early = write_cpna(tmp_path / "early", params=params, text=text.replace(timed, stop.format(d=20)))
    line = one_line_error(capsys, ["scenarios", "validate", str(early)])
    assert "TraveledDistanceCondition" in line and "before the ego has passed" in line


def test_the_shipped_cpna_example_collides_at_25_and_75_percent():
    """scenarios/openscenario/cpna-variations.xosc: each baseline makes first contact 0.45 m right (25 %) or left
    (75 %) of the ego's centreline, when the file synchronises the walker (4 s)."""
    suite = load_openscenario(ROOT / "scenarios" / "openscenario" / "cpna-variations.xosc")
    assert len(suite.scenarios) == 4
    for sc in suite.scenarios:
        pct = sc.actors[0].path.impact_pct
        assert pct == pytest.approx(25.0) or pct == pytest.approx(75.0), sc.id
        hit = rollout(sc)[-1].collision
        assert abs(hit.time_s - SYNC_S) <= 1.0 / sc.physics_hz + 1e-9, sc.id
        assert hit.contact_lateral_m == pytest.approx(0.45 if pct < 50 else -0.45, abs=0.1), sc.id


# ----------------------------------------------------------------- a synchronised car at an X-intersection
# The crossing template (tests/osc_support.py): centre (0, 0), lanes 3.5 m; the ego drives north in lane -1 of road 1
# (x = +1.75), its TestCar reference point 1.3 + 2.25 m behind its front, 50 km/h, front 60 m from the centre. In the
# ego's frame (along its way from the centre, and to its right) a car from the left (road 2, driving east) crosses
# on x = -1.75, one from the right (road 4, driving west) on x = +1.75.
XING_EGO_MS, XING_V_MS, XING_FRONT_M, XING_REF_M = 50 / 3.6, 30 / 3.6, 3.55, 1.3


def xing_target(side: str, lateral_m: float) -> str:
    """A WorldPosition of the target's reference point whose box centre is ``lateral_m`` right of the ego's
    centreline (the ego frame's y = 1.75 + lateral_m = world x), on its lane across the ego's way."""
    if side == "left":
        return f'<WorldPosition x="{1.75 + lateral_m - XING_REF_M}" y="-1.75" h="0"/>'
    return f'<WorldPosition x="{1.75 + lateral_m + XING_REF_M}" y="1.75" h="3.141592653589793"/>'


SIDE_SETS = {"left": {}, "right": {"Target_road": "4", "Target_lane": "1", "Target_s": "29.55"}}
"""Distribution sets putting the template's target on the left (road 2) or the right (road 4), 36 m out."""


@pytest.mark.parametrize("side, pct, master", [
    ("left", 25.0, '<WorldPosition x="1.75" y="-6.2"/>'),           # the ego's front at the car's near side
    ("left", 75.0, '<LanePosition roadId="1" laneId="-1" s="140"/>'),  # 20 m out: the car still moves 1.3 s
    ("right", 25.0, '<LanePosition roadId="1" laneId="-1" s="140" offset="0.3"/>'),
    ("right", 60.0, '<WorldPosition x="1.75" y="-6.2"/>'),
])
def test_a_synchronised_car_at_an_intersection_collides_where_the_file_times_it(tmp_path, side, pct, master):
    """CCCscp-like: the target reaches TargetPosition when the ego's reference point reaches TargetPositionMaster.
    By hand, both holding their speeds: the ego's front reaches the car's near side ``τ`` after that instant, when
    the car's centre has moved ``v·τ`` on; placing it so that this is the impact location, the import says that
    location, and the baseline's first contact is at that time, the car's centre there (within one physics tick)."""
    from envs.sync import APPROACH_SIDE, impact_lateral_m

    sign = 1.0 if side == "left" else -1.0
    master_x = -6.2 if "WorldPosition" in master else -20.0
    arrive_s = (master_x + 60.0 + XING_FRONT_M) / XING_EGO_MS
    tau_s = (-sign * 1.75 - 0.9 - (master_x + XING_FRONT_M)) / XING_EGO_MS
    lateral = impact_lateral_m(pct, 1.8, APPROACH_SIDE[side])
    base = write_crossing(tmp_path)
    base.write_text(synced_crossing(master, xing_target(side, lateral - sign * XING_V_MS * tau_s)))
    (tmp_path / "x.xosc").write_text(distribution("crossing.xosc", {}, multi=[SIDE_SETS[side]]))
    sc = load_suite(tmp_path / "x.xosc").scenarios[0]
    car = sc.actors[0]
    assert (car.approach, car.turn, car.distance_m, car.speed_kmh) == (side, "straight", None, pytest.approx(30.0))
    assert car.sync.impact_pct == pytest.approx(pct, abs=1e-6) and car.sync.lead_s == 0.0
    assert sc.family == "crossing" and sc.expect.ncap.kpi == "v_impact"
    last = rollout(sc)[-1]
    hit = last.collision
    assert hit is not None and hit.actor_id == car.id
    assert abs(hit.time_s - (arrive_s + tau_s)) <= 1.0 / sc.physics_hz + 1e-9
    # the car's centre then lies on the impact location (the ego drives toward -y: its right is +x)
    assert abs(last.actor(car.id).x_m - last.ego.x_m - lateral) <= XING_V_MS / sc.physics_hz + 0.05


def test_a_synchronised_car_states_where_it_starts_and_one_past_the_ego_crosses_first(tmp_path):
    """The file's start (36 m out) is not in sync: our car holds its final speed from where it is, and the
    description says so; at the file's own in-sync start, nothing is said. A target position past the ego's width
    is a car that crosses first: impact location 50 % and the lead time, no contact."""
    base = write_crossing(tmp_path)
    master = '<WorldPosition x="1.75" y="-6.2"/>'
    arrive_s = (-6.2 + 60.0 + XING_FRONT_M) / XING_EGO_MS
    base.write_text(synced_crossing(master, xing_target("left", -0.45)))
    sc = load_suite(base).scenarios[0]
    assert "holds its synchronisation's final speed, 30 km/h" in sc.description and "36 m" in sc.description
    in_sync_m = arrive_s * XING_V_MS - (1.75 - 0.45) - 2.25   # centre at y = 1.3 m by then
    (tmp_path / "x.xosc").write_text(distribution("crossing.xosc", {}, multi=[{"Target_distance": str(in_sync_m)}]))
    twin = load_suite(tmp_path / "x.xosc").scenarios[0]
    assert "holds its synchronisation" not in twin.description and twin.actors[0].sync == sc.actors[0].sync
    again = parse_suite(yaml.safe_load(openscenario_yaml(base)), "again.yaml")   # `testbed scenarios import`
    assert [s.content_hash() for s in again.scenarios] == [sc.content_hash()]
    base.write_text(synced_crossing(master, xing_target("left", 4.0)))   # 4 m right of the centreline already
    early = load_suite(base).scenarios[0].actors[0].sync
    assert early.impact_pct == 50.0 and early.lead_s == pytest.approx(4.0 / XING_V_MS, abs=1e-6)
    assert rollout(load_suite(base).scenarios[0])[-1].collision is None


def test_a_straight_trajectory_through_the_junction_maps_and_a_turning_one_fails(tmp_path, capsys):
    """Beside its synchronisation, a polyline along the car's own lane straight through the junction (the road it
    starts on, a world point in the junction, the far arm's lane) is the way our car crosses: the same scenario.
    One that bends into another road, or a timed one, is one line."""
    base = write_crossing(tmp_path)
    master, target = '<WorldPosition x="1.75" y="-6.2"/>', xing_target("left", 0.0)
    base.write_text(synced_crossing(master, target))
    plain = load_suite(base).scenarios[0]
    straight = ('<LanePosition roadId="2" laneId="-1" s="${160 - 3.55 - $Target_distance}"/>',
                '<WorldPosition x="0" y="-1.75"/>', '<LanePosition roadId="4" laneId="-1" s="40"/>')
    base.write_text(synced_crossing(master, target, vertices=straight))
    assert load_suite(base).scenarios[0].content_hash() == plain.content_hash()
    turning = (straight[0], '<WorldPosition x="0" y="-1.75"/>', '<LanePosition roadId="3" laneId="-1" s="140"/>')
    base.write_text(synced_crossing(master, target, vertices=turning))
    line = one_line_error(capsys, ["scenarios", "validate", str(base)])
    assert "Vertex[2]" in line and "a turning trajectory at an intersection does not map" in line
    timed = synced_crossing(master, target, vertices=straight).replace(
        "<TimeReference><None/></TimeReference>", '<TimeReference><Timing domainAbsoluteRelative="relative" '
                                                  'scale="1" offset="0"/></TimeReference>')
    base.write_text(timed)
    assert "vertex times at an intersection do not map" in one_line_error(capsys, ["scenarios", "validate", str(base)])


@pytest.mark.parametrize("sets, master, target, speed, reason", [
    ({"Target_road": "3"}, None, '<WorldPosition x="-1.75" y="1.75"/>', None, "crossing straight from the left or"),
    ({}, None, None, '<RelativeSpeedToMaster value="0" speedTargetValueType="delta"/>', "needs FinalSpeed/Absolute"),
    ({}, None, '<WorldPosition x="0" y="-0.5"/>', None, "off the path of 'Target'"),
    ({}, None, '<RoadPosition roadId="2" s="150" t="0"/>', None, "lies 1.75 m off the path of 'Target'"),
    ({}, '<LanePosition roadId="10" laneId="-1" s="30"/>', None, None, "s = 30 m is off the road"),
    ({}, '<LanePosition roadId="1" laneId="-1" s="20"/>', None, None, "must drive towards TargetPositionMaster"),
    ({"Target_road": "4", "Target_lane": "1", "Target_s": "5.55", "Target_kph": "0", "Start_kph": "30"}, None,
     None, None, "also changes speed in the story"),
])
def test_synchronised_cars_that_do_not_map_fail_with_one_line(tmp_path, capsys, sets, master, target, speed, reason):
    """An oncoming or turning car, a speed relative to the ego, a target off the car's path, an unsupported
    position, a master point off its road or behind the ego, a car that sets off from a standstill: one line."""
    base = write_crossing(tmp_path)
    base.write_text(synced_crossing(master or '<WorldPosition x="1.75" y="-6.2"/>',
                                    target or xing_target("left", 0.0),
                                    speed or '<AbsoluteSpeed value="${$Target_kph / 3.6}"/>', set_off=True))
    (tmp_path / "x.xosc").write_text(distribution("crossing.xosc", {}, multi=[sets]))
    line = one_line_error(capsys, ["scenarios", "validate", str(tmp_path / "x.xosc")])
    assert reason in line and str(tmp_path) in line


# ------------------------------------------------------------------------------- step speed changes


STEP = ('<SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>'
        '<SpeedActionTarget><AbsoluteTargetSpeed value="{v}"/></SpeedActionTarget>')


def test_a_step_speed_change_in_the_story_is_our_set_speed_and_holds_from_the_next_tick(tmp_path):
    # CCRb's brake, written as a step from 50 km/h to 20 km/h one second after the placement
    ccr = CCR.replace('<SpeedActionDynamics dynamicsShape="linear" value="$Decel" dynamicsDimension="rate"/>\n'
                      '                <SpeedActionTarget><AbsoluteTargetSpeed value="0"/></SpeedActionTarget>',
                      STEP.format(v="${20 / 3.6}"))
    assert ccr != CCR
    write_tree(tmp_path, ccr=ccr)
    (tmp_path / "step.xosc").write_text(distribution("ccr.xosc", {
        "Scenario_ID": ["CCRb"], "Target_speed_kph": ["50"], "isBraking": ["true"], "Gap_m": ["12"]}))
    sc = load_openscenario(tmp_path / "step.xosc").scenarios[0]
    [event] = sc.actors[0].events
    assert event.do.kind == "set_speed" and event.do.set_speed.speed_kmh == pytest.approx(20)
    assert event.when.time_s == 1.0
    truths = rollout(sc)
    tick = 1.0 / sc.physics_hz
    for t in truths:
        v = t.actors[0].speed_ms
        if t.time_s <= 1.0 - 1e-9:
            assert v == pytest.approx(50 / 3.6), t.time_s
        elif t.time_s >= 1.0 + tick - 1e-9 and t.collision is None:
            assert v == pytest.approx(20 / 3.6), t.time_s
    # closed form: 12 m free space at t = 1 s, closing at 30 km/h from there
    hit = truths[-1].collision
    assert hit is not None and abs(hit.time_s - (1.0 + 12.0 / (30 / 3.6))) <= tick + 1e-9
    # the YAML written from it is the same scenario
    text = openscenario_yaml(tmp_path / "step.xosc")
    assert "set_speed" in text
    assert parse_suite(yaml.safe_load(text), "s.yaml").scenarios[0].content_hash() == sc.content_hash()


def test_a_step_start_of_a_crossing_walker_waits_then_walks_at_once(tmp_path, capsys):
    go = ('<Event name="Go" priority="parallel"><Action name="Step"><PrivateAction><LongitudinalAction><SpeedAction>'
          + STEP.format(v="${5 / 3.6}") + '</SpeedAction></LongitudinalAction></PrivateAction></Action>'
          '<StartTrigger><ConditionGroup><Condition name="t" delay="0" conditionEdge="none"><ByValueCondition>'
          '<SimulationTimeCondition value="1.5" rule="greaterThan"/></ByValueCondition></Condition>'
          '</ConditionGroup></StartTrigger></Event>')
    text = re.sub(r'<Action name="VRUSync">.*?</Action>', "", CPNA, flags=re.S)
    text = text.replace("</Event>\n          </Maneuver>", "</Event>" + go + "\n          </Maneuver>", 1)
    sc = load_suite(write_cpna(tmp_path, text=text)).scenarios[0]
    walker = sc.actors[0]
    assert walker.path is not None and walker.path.accel_ms2 is None and walker.path.delay_s == 1.5
    tick = 1.0 / sc.physics_hz
    for t in rollout(sc):
        if t.collision is not None:
            break
        v = next(a.speed_ms for a in t.actors if a.actor_id == walker.id)
        if t.time_s <= 1.5 - 1e-9:
            assert v == 0.0, t.time_s
        elif t.time_s >= 1.5 + tick - 1e-9:
            assert v == pytest.approx(5 / 3.6), t.time_s
    # at an intersection a step start has no mapping: one line
    (tmp_path / "x").mkdir()
    crossing = write_crossing(tmp_path / "x")
    linear = '<SpeedActionDynamics dynamicsShape="linear" value="3" dynamicsDimension="rate"/>'
    assert linear in crossing.read_text()
    crossing.write_text(crossing.read_text().replace(linear, STEP.split("<SpeedActionTarget>")[0]))
    (tmp_path / "x" / "d.xosc").write_text(distribution("crossing.xosc", {}, multi=[
        {"Target_road": "4", "Target_lane": "1", "Target_s": "5.55", "Target_kph": "0", "Start_time": "2.5"}]))
    assert "a step speed change does not map at an intersection" in one_line_error(
        capsys, ["scenarios", "validate", str(tmp_path / "x" / "d.xosc")])


HEAD_ON_TWIN = """
suite: twin
defaults: {fps: 20, physics_hz: 60, duration_s: 10.0, expect: {baseline: collision}}
scenarios:
  - id: ccfhos
    road: {kind: highway, lanes: 3, lane_width_m: 3.5, length_m: 1500}
    ego: {lane: 1, speed_kmh: 50}
    actors: [{id: target, lane: 1, oncoming: true, gap_m: GAP, speed_kmh: 50}]
"""


def head_on(ds: str, heading: str = "${pi}") -> str:
    """The CCR test scenario turned into a Euro NCAP CCFhos: the target ``ds`` ahead in the ego's lane, heading
    ``heading`` against the road, both at 50 km/h."""
    place = ('<RelativeLanePosition entityRef="Ego" dLane="0" ds="${{$Headway_s * ($_ego_ms - $_target_ms) + 4.5}}" '
             'offset="$Offset_m"/>')
    assert place in CCR
    return (CCR.replace(place, f'<RelativeRoadPosition entityRef="Ego" ds="{ds}" dt="0"><Orientation h="{heading}"/>'
                               '</RelativeRoadPosition>')
            .replace('name="Target_speed_kph" parameterType="double" value="0"',
                     'name="Target_speed_kph" parameterType="double" value="50"')
            .replace('value="CCRs"', 'value="CCFhos"'))


def test_a_head_on_target_maps_to_an_oncoming_actor_and_rolls_out_like_its_twin(tmp_path):
    """Euro NCAP's CCFhos: a target placed ahead in the ego's lane heading the other way (``h = pi``) is our
    ``oncoming`` actor; the road gets the file's lane of the other direction (our lane 0), the ego stays in its
    lane; the gap is front bumper to front bumper (the target's box lies behind its reference point, the file's
    rear axle); contact comes within one tick of the YAML twin's, at the summed speeds; the KPI is the speed
    reduction."""
    ds = 80.0
    sc = load_openscenario(write_tree(tmp_path, ccr=head_on(str(ds)))).scenarios[0]
    (target,) = sc.actors
    assert (sc.road.lanes, sc.ego.lane, target.lane, target.oncoming) == (3, 1, 1, True)
    # TestCar: reference point 1.3 m behind the box centre, 4.5 m long, for the ego and the target alike
    gap = ds - 2 * (1.3 + 4.5 / 2)
    assert target.gap_m == pytest.approx(gap) and target.speed_kmh == pytest.approx(50.0)
    assert (sc.family, sc.expect.ncap.kpi) == ("ccfhos", "v_reduction")
    twin = parse_suite(yaml.safe_load(HEAD_ON_TWIN.replace("GAP", str(gap))), "twin.yaml").get("ccfhos")
    assert abs(contact_time(sc) - contact_time(twin)) <= 1.0 / 60
    assert contact_time(sc) == pytest.approx(gap / (2 * 50 / 3.6), abs=1.0 / 60)
    hit = rollout(sc)[-1].collision
    assert hit.impact_speed_ms == pytest.approx(2 * 50 / 3.6, abs=1e-3)


def test_a_heading_neither_along_nor_against_the_road_still_fails(tmp_path, capsys):
    write_tree(tmp_path, ccr=head_on("80", "1.0"))
    message = one_line_error(capsys, ["scenarios", "validate", str(tmp_path / "ccr.xosc")])
    assert "a heading off the road does not map" in message and "RelativeRoadPosition" in message


# ------------------------------------------------- Euro NCAP's own file structure (Vector's OSC-NCAP-scenarios)
# Their VRU files place the road user by an Init FollowTrajectoryAction (no TeleportAction) along a catalog
# polyline of LanePositions, synchronise it to a TrajectoryPosition on that polyline, and give the final speed a
# TargetDistanceSteadyState: it accelerates, then holds its final speed for the last metres. The CPNA template
# turned into that structure: lane -1 (centre t = -1.75 m), the walker crossing from offset -4 m to +7.75 m.
def lane_vertex(offset: str) -> str:
    return (f'<Vertex><Position><LanePosition roadId="0" laneId="-1" s="$_cross_s" offset="{offset}">'
            '<Orientation h="${pi/2}" type="relative"/></LanePosition></Position></Vertex>')


WALK = (f'<Trajectory name="Walk" closed="false"><Shape><Polyline>{lane_vertex("-4")}{lane_vertex("7.75")}'
        '</Polyline></Shape></Trajectory>')


def ncap_style_cpna(steady_m: float) -> str:
    init = ('<PrivateAction><TeleportAction><Position>\n'
            '            <WorldPosition x="$_cross_s" y="$VRU_start_t" z="0" h="$VRU_heading"/>\n'
            '          </Position></TeleportAction></PrivateAction>')
    start = CPNA.index('<Action name="VRUTrajectory">')
    end = CPNA.index('<Action name="VRUSync">')
    assert init in CPNA
    text = CPNA[:start] + CPNA[end:]
    text = text.replace(init, f'<PrivateAction><RoutingAction><FollowTrajectoryAction>{WALK}<TimeReference><None/>'
                              '</TimeReference><TrajectoryFollowingMode followingMode="position"/>'
                              '</FollowTrajectoryAction></RoutingAction></PrivateAction>')
    target = '<TargetPosition><WorldPosition x="$_cross_s" y="$Impact_t" z="0" h="$VRU_heading"/></TargetPosition>'
    assert target in text
    text = text.replace(target, f'<TargetPosition><TrajectoryPosition s="4" t="0"><TrajectoryRef>{WALK}'
                                '</TrajectoryRef></TrajectoryPosition></TargetPosition>')
    final = '<FinalSpeed><AbsoluteSpeed value="${$VRU_speed_kph / 3.6}"/></FinalSpeed>'
    assert final in text
    return text.replace(final, '<FinalSpeed><AbsoluteSpeed value="${$VRU_speed_kph / 3.6}">'
                               f'<TargetDistanceSteadyState distance="{steady_m}"/></AbsoluteSpeed></FinalSpeed>')


def test_an_init_trajectory_a_trajectory_target_and_a_steady_state_map_like_euro_ncaps_files(tmp_path):
    """Placed at the first vertex of its Init trajectory, synchronised to the point 4 m along it (the ego's lane
    centre), holding 5 km/h for the last 3 m: it stands, accelerates at v²/(2·(4 - 3)) and sets off so that it
    arrives when the ego does (4 s): delay = 4 - (3 + 2·1) / v. Contact comes then, within one tick, at 50 %."""
    v, u, steady = 5 / 3.6, 4.0, 3.0
    sc = load_openscenario(write_cpna(tmp_path, text=ncap_style_cpna(steady))).scenarios[0]
    path = sc.actors[0].path
    assert (path.side, path.angle_deg, path.start_m) == ("near", 90.0, pytest.approx(u))
    assert path.impact_pct == pytest.approx(50.0)
    assert path.accel_ms2 == pytest.approx(v * v / (2 * (u - steady)), rel=1e-5)
    assert path.delay_s == pytest.approx(SYNC_S - (steady + 2 * (u - steady)) / v, rel=1e-5)
    truths = rollout(sc)
    hit = truths[-1].collision
    assert hit is not None and abs(hit.time_s - SYNC_S) <= 1.0 / sc.physics_hz + 1e-9
    walker = [t.actors[0] for t in truths]
    at_steady = next(w for t, w in zip(truths, walker) if t.time_s >= SYNC_S - steady / v - 1e-9)
    assert at_steady.speed_ms == pytest.approx(v, abs=0.02)


def test_a_steady_state_that_cannot_be_met_in_time_sets_off_at_once_harder_or_arrives_late(tmp_path):
    """Synchronised to 4.5 s while its profile (3 m steady, 1 m to accelerate) takes 3.6 s, it stands 0.9 s. To 3 s
    it would have to set off 0.6 s before the start: it sets off at once, harder, reaching its final speed sooner
    (a longer steady state), and still meets the ego (the constant acceleration covering 4 m in 3 s, closed form:
    v / (2 (3 - u / v))), and says so. To 2.5 s it cannot arrive even at its final speed from the start: it keeps the
    file's profile and arrives 1.1 s after the ego, and says so."""
    v, u, steady = 5 / 3.6, 4.0, 3.0
    profile = (steady + 2 * (u - steady)) / v
    cases = ((4.5, 4.5 - profile, 0.0, v * v / (2 * (u - steady)), ""),
             (3.0, 0.0, 0.0, v / (2 * (3.0 - u / v)), "sets off at 0 s, harder"),
             (2.5, 0.0, -(profile - 2.5), v * v / (2 * (u - steady)), "arrives 1.1 s late"))
    for sync_s, delay, lead, accel, said in cases:
        root = tmp_path / str(sync_s)
        root.mkdir()
        sc = load_openscenario(write_cpna(root, text=ncap_style_cpna(steady).replace(
            'name="Sync_time_s" parameterType="double" value="4"',
            f'name="Sync_time_s" parameterType="double" value="{sync_s}"'))).scenarios[0]
        path = sc.actors[0].path
        assert path.delay_s == pytest.approx(delay, abs=1e-5) and path.lead_s == pytest.approx(lead, abs=1e-5)
        assert path.accel_ms2 == pytest.approx(accel, rel=1e-5)
        assert (said in sc.description) if said else ("steady state" not in sc.description)


def test_a_variables_only_catalog_maneuver_in_the_targets_group_and_euro_ncap_end_conditions(tmp_path):
    """Euro NCAP's files put their LogAndSetVariables maneuver (variable setters on a collision and on the ego's
    speed) in the target's own maneuver group, and end the test when the target is faster than the ego by a margin
    (RelativeSpeedCondition) or when the ego has traveled past where the target started. The CCRb file so written
    imports to the same scenario as the plain one."""
    flags = CCR[CCR.index('<Story name="Flags">'):CCR.index('<Story name="Braking">')]
    catalog = flags[flags.index("<CatalogReference"):flags.index("</CatalogReference>") + len("</CatalogReference>")]
    group = '<Actors selectTriggeringEntities="false"><EntityRef entityRef="Target"/></Actors>'
    ends = """<ConditionGroup>
        <Condition name="faster" delay="0" conditionEdge="rising"><ByEntityCondition>
          <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Target"/></TriggeringEntities>
          <EntityCondition><RelativeSpeedCondition value="2" rule="greaterThan" entityRef="Ego"/></EntityCondition>
        </ByEntityCondition></Condition>
        <Condition name="far" delay="0" conditionEdge="none"><ByEntityCondition>
          <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Ego"/></TriggeringEntities>
          <EntityCondition><TraveledDistanceCondition value="5"/></EntityCondition>
        </ByEntityCondition></Condition>
      </ConditionGroup>
      <ConditionGroup><Condition name="past" delay="0" conditionEdge="none"><ByEntityCondition>
          <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Ego"/></TriggeringEntities>
          <EntityCondition><TraveledDistanceCondition value="400"/></EntityCondition>
      </ByEntityCondition></Condition></ConditionGroup>
    </StopTrigger>"""
    text = CCR.replace(flags, "").replace(group, group + catalog).replace("</StopTrigger>", ends)
    ccrb = {"Scenario_ID": ["CCRb"], "Target_speed_kph": ["50"], "isBraking": ["true"], "Gap_m": ["12"]}
    write_tree(tmp_path / "plain")
    write_tree(tmp_path / "ncap", ccr=text)
    for root in ("plain", "ncap"):
        (tmp_path / root / "ccrb.xosc").write_text(distribution("ccr.xosc", ccrb))
    plain, ncap = (load_openscenario(tmp_path / root / "ccrb.xosc").scenarios[0] for root in ("plain", "ncap"))
    assert ncap.actors == plain.actors and ncap.duration_s == plain.duration_s
    assert ncap.simulation_hash() == plain.simulation_hash()


def test_a_stop_on_the_egos_traveled_distance_before_the_target_fails(tmp_path, capsys):
    """Alone in its group, a stop after 5 m of the ego's travel (short of the target 40 m ahead) depends on the
    intervention: one line."""
    alone = """<ConditionGroup><Condition name="short" delay="0" conditionEdge="none"><ByEntityCondition>
          <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Ego"/></TriggeringEntities>
          <EntityCondition><TraveledDistanceCondition value="5"/></EntityCondition>
      </ByEntityCondition></Condition></ConditionGroup>
    </StopTrigger>"""
    write_tree(tmp_path, ccr=CCR.replace("</StopTrigger>", alone))
    message = one_line_error(capsys, ["scenarios", "validate", str(tmp_path / "ccr.xosc")])
    assert "traveled distance before it has passed where every actor ahead started" in message


def test_an_x_intersection_with_wider_outer_driving_lanes_maps_like_one_without(tmp_path, capsys):
    """Euro NCAP's own X-intersection has a 5.5 m driving lane outside each 3.5 m one: ours are the inner lanes,
    so the crossing imports to the same scenarios; starting on an outer lane is one line."""
    plain = tmp_path / "plain"
    plain.mkdir()
    write_crossing(plain)
    wide = tmp_path / "wide"
    wide.mkdir()
    write_crossing(wide)
    outer = '<lane id="{k}" type="driving"><width sOffset="0" a="5.5" b="0" c="0" d="0"/></lane>'
    road = (wide / "roads" / "x.xodr")
    assert road.exists()
    text = road.read_text()
    text = text.replace('<left><lane id="1"', '<left>' + outer.format(k=2) + '<lane id="1"')
    text = re.sub(r'(<right><lane id="-1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane>)'
                  r'(</right></laneSection></lanes></road><road id="(?:[1-4]|10)")',
                  lambda m: m.group(1) + outer.format(k=-2) + m.group(2), text)
    assert text.count('a="5.5"') == 8
    road.write_text(text)
    a, b = (load_openscenario(root / "crossing.xosc").scenarios[0] for root in (plain, wide))
    assert a.simulation_hash() == b.simulation_hash()
    crossing = (wide / "crossing.xosc").read_text()
    lane = re.search(r'laneId="(-?1)"', crossing)
    assert lane is not None
    (wide / "crossing.xosc").write_text(crossing.replace(lane.group(0), f'laneId="{2 * int(lane.group(1))}"', 1))
    message = one_line_error(capsys, ["scenarios", "validate", str(wide / "crossing.xosc")])
    assert "approach lane" in message


def test_night_with_lit_street_lamps_and_the_egos_low_beams(tmp_path, capsys):
    """A night environment (0.1 lux) on a road whose OpenDRIVE objects hold lit street lamps is our night_lit
    (unlit lamps do not count); the ego switching its low beams on maps to nothing (ours are on at night), switching
    them off is one line; a roadId given by an int parameter names the road."""
    lamps = ('<objects><object name="L1" type="streetLamp" subtype="Streetlight Single" id="1" s="90" t="-6" '
             'height="5" zOffset="0" hdg="0"/><object name="L2" type="streetLamp" subtype="Streetlight Single Off" '
             'id="2" s="120" t="-6" height="5" zOffset="0" hdg="0"/></objects>')
    beams = """<Story name="Beams"><Act name="Beams"><ManeuverGroup name="Beams" maximumExecutionCount="1">
          <Actors selectTriggeringEntities="false"><EntityRef entityRef="Ego"/></Actors>
          <Maneuver name="Beams"><Event name="Beams" priority="override"><Action name="Beams"><PrivateAction>
            <AppearanceAction><LightStateAction><LightType><VehicleLight vehicleLightType="lowBeam"/></LightType>
              <LightState mode="MODE"/></LightStateAction></AppearanceAction></PrivateAction></Action></Event>
          </Maneuver></ManeuverGroup>
        <StartTrigger><ConditionGroup><Condition name="go" delay="0" conditionEdge="none">
          <ByValueCondition><SimulationTimeCondition value="0" rule="greaterOrEqual"/></ByValueCondition>
        </Condition></ConditionGroup></StartTrigger></Act></Story>
    <StopTrigger>"""
    text = (CCR.replace('name="Environment" parameterType="string" value="Day"',
                        'name="Environment" parameterType="string" value="WetNight"')
            .replace('<LanePosition roadId="0" laneId="-1" s="{ego_s}"/>', '<LanePosition roadId="$Road" laneId="-1" '
                     's="{ego_s}"/>')
            .replace('<ParameterDeclaration name="Scenario_ID"', '<ParameterDeclaration name="Road" parameterType="int" '
                     'value="0"/><ParameterDeclaration name="Scenario_ID"')
            .replace("<StopTrigger>", beams.replace("MODE", "on"), 1))
    path = write_tree(tmp_path, ccr=text)
    xodr = tmp_path / "roads" / "straight.xodr"
    xodr.write_text(xodr.read_text().replace("</lanes>", "</lanes>" + lamps))
    sc = load_openscenario(path).scenarios[0]
    assert sc.conditions.lighting == "night_lit" and "1 lit street lamps" in sc.description
    assert "headlights are the camera's own" in sc.description
    xodr.write_text(xodr.read_text().replace('subtype="Streetlight Single"', 'subtype="Streetlight Single Off"'))
    assert load_openscenario(path).scenarios[0].conditions.lighting == "night_unlit"
    path.write_text(path.read_text().replace('<LightState mode="on"/>', '<LightState mode="off"/>'))
    message = one_line_error(capsys, ["scenarios", "validate", str(path)])
    assert "switching the ego's headlights off does not map" in message


def test_the_predicted_contact_follows_a_speed_change_triggered_by_the_egos_approach():
    """Euro NCAP's CBLA: the bicycle 44.63 m ahead sets off (2.48 m/s² to 15 km/h) once the ego (20 km/h) is within
    15.17 m: contact at (44.63 - 15.17) / v_e + t_acc + (15.17 - v_e t_acc + v_b t_acc / 2) / (v_e - v_b)."""
    from envs.openscenario.importer import _contact_time

    v_e, v_b, a, gap, below = 20 / 3.6, 15 / 3.6, 2.480159, 44.632, 15.166667
    t_acc = v_b / a
    expected = (gap - below) / v_e + t_acc + (below - v_e * t_acc + v_b * t_acc / 2) / (v_e - v_b)
    events = [{"when": {"gap_m_below": below, "ref": "ego"},
               "do": {"accelerate": {"accel_ms2": a, "to_speed_kmh": 15.0}}}]
    assert _contact_time(gap, v_e, 0.0, events) == pytest.approx(expected, abs=0.02)
    assert _contact_time(gap, v_e, 0.0, []) == pytest.approx(gap / v_e, abs=0.02)


def test_an_ego_set_on_a_trajectory_is_one_line_naming_the_turning_tests(tmp_path, capsys):
    """Euro NCAP's turning tests set the ego on a clothoid trajectory in Init instead of teleporting it."""
    teleport = ('<PrivateAction><TeleportAction><Position><LanePosition roadId="0" laneId="-1" s="{ego_s}"/>'
                '</Position></TeleportAction></PrivateAction>')
    assert teleport in CCR
    along = WALK.replace("$_cross_s", "100")
    write_tree(tmp_path, ccr=CCR.replace(teleport, f'<PrivateAction><RoutingAction><FollowTrajectoryAction>{along}'
                                                   '<TimeReference><None/></TimeReference><TrajectoryFollowingMode '
                                                   'followingMode="position"/></FollowTrajectoryAction></RoutingAction>'
                                                   '</PrivateAction>'))
    message = one_line_error(capsys, ["scenarios", "validate", str(tmp_path / "ccr.xosc")])
    assert "an ego that Init sets on a trajectory does not map" in message and "CCFtap" in message


def test_a_ccfhol_swerve_maps_to_an_oncoming_lane_change_and_the_ccfhol_grid_rolls_out(tmp_path):
    """The target starts in our lane 0 (the other direction's, drawn because it comes that way), heading at the ego;
    the synchronisation moves its start 0.2 s × v nearer (noted); its clothoid swerve (3.45 m across over 59.9 m,
    within 0.1 m of the next lane's centre) is our change_lane into the ego's lane over 59.9 m / v, from the time
    the ego reaches its sync point (6 s); the second car keeps 20 m freespace behind it at its speed. Contact comes
    head-on when the summed speeds close the front-to-front gap."""
    from envs.openscenario.importer import _clothoid_end

    v = 70 / 3.6
    sc = load_openscenario(write_ccfhol(tmp_path)).scenarios[0]
    gvt, sov = sc.actors
    # our lanes: the file's lane 1 (the other direction), then its -1 (the ego's) and -2
    assert (sc.road.lanes, sc.ego.lane, gvt.lane, gvt.oncoming, sov.lane, sov.oncoming) == (3, 1, 0, True, 0, True)
    (swerve,) = gvt.events
    along, left, _ = _clothoid_end([(0.004, 0.004, 24), (0, 0, 12), (-0.004, -0.004, 24)])
    assert swerve.when.time_s == pytest.approx(6.0, abs=1e-6)  # when the ego's reference point is at its sync point
    assert (swerve.do.change_lane.to_lane, swerve.do.change_lane.duration_s) == (1, pytest.approx(along / v, abs=1e-4))
    assert "starts" in sc.description and "nearer" in sc.description and f"{abs(left):.3g} m across" in sc.description
    assert sov.gap_m - gvt.gap_m == pytest.approx(20 + 4.5, abs=1e-6) and sov.speed_kmh == pytest.approx(70.0)
    (tmp_path / "in-sync").mkdir()
    in_sync = load_openscenario(write_ccfhol(tmp_path / "in-sync", late_s=0.0)).scenarios[0]
    assert in_sync.actors[0].gap_m == pytest.approx(gvt.gap_m, abs=1e-5)  # moved to where the sync has it
    assert "nearer" not in in_sync.description
    truths = rollout(sc)
    hit = truths[-1].collision
    assert hit is not None and hit.actor_id == "GVT"
    assert hit.time_s == pytest.approx(gvt.gap_m / (2 * v), abs=0.05)
    assert hit.impact_speed_ms == pytest.approx(2 * v, abs=0.05)


def test_a_swerve_that_ends_between_lanes_fails_with_one_line(tmp_path, capsys):
    write_ccfhol(tmp_path, kappa=0.003)
    message = one_line_error(capsys, ["scenarios", "validate", str(tmp_path / "ccr.xosc")])
    assert "the swerve ends" in message and "off a lane centre" in message


def test_validate_walks_a_tree_of_openscenario_files_leaving_catalogs_out(tmp_path, capsys):
    """`testbed scenarios validate -r DIR` (a clone of Euro NCAP's files, say): every scenario and distribution
    file below DIR, catalogs left out, one line each and a count; without -r only DIR's own files."""
    write_tree(tmp_path)  # ccr.xosc, catalogs/*/*.xosc, roads/
    (tmp_path / "grid").mkdir()
    (tmp_path / "grid" / "grid.xosc").write_text(distribution("../ccr.xosc", {"Ego_speed_kph": ["30", "50"]}))
    (tmp_path / "grid" / "broken.xosc").write_text("<OpenSCENARIO><FileHeader/></OpenSCENARIO>")
    assert cli(["scenarios", "validate", "-r", str(tmp_path)]) == 2
    out, err = capsys.readouterr()
    assert "ok " + str(tmp_path / "ccr.xosc") in out and "ok " + str(tmp_path / "grid" / "grid.xosc") in out
    assert "catalogs" not in out + err and len(err.strip().splitlines()) == 1 and "broken.xosc" in err
    assert out.strip().splitlines()[-1] == "2 of 3 files ok (3 scenarios), 1 refused"
    assert cli(["scenarios", "validate", str(tmp_path)]) == 0
    assert capsys.readouterr().out.strip().splitlines() == [f"ok {tmp_path / 'ccr.xosc'}: suite ccr, 1 scenarios"]
    (tmp_path / "empty").mkdir()
    message = one_line_error(capsys, ["scenarios", "validate", str(tmp_path / "empty")])
    assert "no suite files (*.yaml, *.yml, *.xosc) in this directory" in message


def test_a_relative_object_position_is_in_the_frame_of_an_oncoming_reference(tmp_path):
    """Without the distance action, the second car stands where its RelativeObjectPosition puts it: 20 m ahead of
    the target in the target's own frame, so 20 m nearer the ego, and facing the same way (oncoming)."""
    text = write_ccfhol(tmp_path, late_s=0.0).read_text()  # in sync: the target is not moved
    lda = text[text.index("<PrivateAction><LongitudinalAction><LongitudinalDistanceAction"):]
    lda = lda[:lda.index("</PrivateAction>") + len("</PrivateAction>")]
    (tmp_path / "ccr.xosc").write_text(text.replace(lda, ""))
    gvt, sov = load_openscenario(tmp_path / "ccr.xosc").scenarios[0].actors
    assert sov.oncoming and sov.lane == gvt.lane and sov.gap_m == pytest.approx(gvt.gap_m - 20.0, abs=1e-6)


# ------------------------------------------------------------------------------- a bicycle crossing at a junction

CBNA_V_E, CBNA_V_B = 30 / 3.6, 15 / 3.6


def test_a_bicycle_crossing_a_junction_maps_from_its_routes(tmp_path):
    """Euro NCAP's bicycle tests at a junction (CBNA, CBFA, CBNAO) place everyone by ``RoutePosition`` s on routes
    across the intersection and synchronise the bicycle by route distances: our ``path`` across the ego's approach
    with its stand-accelerate-hold profile and the parked cars beside it on the side road (``along: path``), all in
    closed form from the template's numbers (tests/osc_support.py: the ego's front 60 m short of the centre, the
    bicycle 20 m from the ego's centreline, steady over its last 10 m, the first parked car's rear 12 m beyond it),
    and a baseline whose first contact is when the file synchronises it."""
    sc = load_suite(write_cbna(tmp_path)).scenarios[0]
    assert (sc.road.kind, sc.family, sc.ego.distance_m, sc.ego.turn) == ("intersection", "cbna", 60.0, "straight")
    (bike,) = sc.actors
    sync_s = (160 + 1.75 - 0.3 - 3.55 - (160 - 60 - 3.55)) / CBNA_V_E   # the ego's reference point to the master
    accel = CBNA_V_B ** 2 / (2 * (20 - 10))                            # accelerates over 10 m, holds the last 10 m
    assert (bike.type, bike.path.side, bike.path.angle_deg) == ("cyclist", "near", pytest.approx(90.0))
    assert (bike.path.impact_pct, bike.path.start_m) == (pytest.approx(50.0), pytest.approx(20.0))
    assert bike.path.accel_ms2 == pytest.approx(accel, rel=1e-5)
    assert bike.path.delay_s == pytest.approx(sync_s - (10 + 2 * 10) / CBNA_V_B, abs=1e-3)
    assert bike.path.lead_s == 0.0 and bike.speed_kmh == pytest.approx(15.0)
    ob = bike.obstruction
    assert (ob.along, ob.type, ob.gap_m) == ("path", "car", pytest.approx(12.0))
    assert ob.lateral_m == pytest.approx(3.5 - 1.8 / 2 - 0.6 / 2)                 # lane centres 3.5 m apart
    assert (ob.behind.type, ob.behind.gap_m) == ("car", pytest.approx(0.2))
    hit = rollout(sc)[-1].collision
    assert hit is not None and hit.actor_id == "VRU"
    assert abs(hit.time_s - sync_s) <= 1.0 / sc.physics_hz + 1e-9


@pytest.mark.parametrize("change, reason", [
    (("FAR_ROUTE</RouteRef><InRoutePosition>", "BAD_ROUTE</RouteRef><InRoutePosition>"), "the route turns here"),
    (('dx="${4.5 + 0.2}" dy="0"', 'dx="${4.5 + 0.2}" dy="-8"'), "hides no road user"),
    (('name="Stop_travel" parameterType="double" value="26"', 'name="Stop_travel" parameterType="double" value="21"'),
     "before it has crossed the ego's way"),
    (('<FromLaneCoordinates laneId="-1" pathS="${158.25 - 20}"', '<FromLaneCoordinates laneId="-3" pathS="${158.25 - 20}"'),
     "the route has no lane -3"),
    (('name="Ego_distance" parameterType="double" value="60"', 'name="Ego_distance" parameterType="double" value="-40"'),
     "the road's arms are shorter or longer than the file's parameters assume"),
])
def test_a_junction_crossing_that_does_not_map_fails_in_one_line(tmp_path, capsys, change, reason):
    """A route that turns where an entity is placed on it, a parked car that hides nothing (8 m off the first one's
    line), a stop before the bicycle has crossed the ego's way, a lane the route does not have, an ego whose route
    distance puts it past the junction (what a road of another revision than the file's does): one line each."""
    text = CBNA.replace(*change)
    assert text != CBNA
    text = text.replace("BAD_ROUTE", '<Route name="turn" closed="false"><Waypoint routeStrategy="shortest"><Position>'
                                     '<LanePosition roadId="2" laneId="-1" s="0"/></Position></Waypoint>'
                                     '<Waypoint routeStrategy="shortest"><Position><LanePosition roadId="3" laneId="1" '
                                     's="0"/></Position></Waypoint></Route>')
    line = one_line_error(capsys, ["scenarios", "validate", str(write_cbna(tmp_path, text=text))])
    assert reason in line and "cbna.xosc" in line, line


# ------------------------------------------------------------------ a crossing car placed by its trajectory

def test_a_crossing_car_placed_by_trajectories_with_parked_cars_along_the_approach(tmp_path, capsys):
    """Euro NCAP's 2026 CCCscp: the ego and the target set on straight polylines by ``initialDistanceOffset``, the
    target synchronised by ``TrajectoryPosition`` s from 0.1 s, three parked cars in line along the ego's approach
    on the target's side (our obstruction and its ``behind`` chain, gaps and lateral distance in closed form from
    the template: front 15 m short of the target's near side, 2 m + half a lane beyond the ego's lane, 1 m apart),
    the third one deleted at the start by a ``ParameterCondition``; the baseline strikes the target."""
    sc = load_suite(write_ccc_2026(tmp_path)).scenarios[0]
    assert (sc.road.kind, sc.ego.distance_m, sc.ego.turn) == ("intersection", pytest.approx(60.0), "straight")
    (target,) = sc.actors
    assert (target.approach, target.turn, target.speed_kmh) == ("left", "straight", pytest.approx(20.0))
    assert target.sync.impact_pct == pytest.approx(50.0) and target.sync.lead_s == 0.0
    ob = target.obstruction
    assert (ob.along, ob.gap_m, ob.lateral_m) == ("road", pytest.approx(15.0), pytest.approx(4.65 - 0.9 - 0.9))
    assert [(car.type, car.gap_m) for car in ob.behind.chain()] == [("car", pytest.approx(1.0))] * 2
    assert "holds its synchronisation's final speed" in sc.description
    truths = rollout(sc)
    first = {a.actor_id: a for a in truths[0].actors}
    ids = ["Target-obstruction", "Target-obstruction-behind", "Target-obstruction-behind-2"]
    assert all(i in first for i in ids)
    ego = truths[0].ego
    e = (math.cos(ego.heading_rad), math.sin(ego.heading_rad))
    along = [(first[i].x_m - ego.x_m) * e[0] + (first[i].y_m - ego.y_m) * e[1] for i in ids]
    assert along[0] - along[1] == pytest.approx(4.5 + 1.0, abs=0.05) and along[1] - along[2] == pytest.approx(5.5, abs=0.05)
    across = [-(first[i].x_m - ego.x_m) * e[1] + (first[i].y_m - ego.y_m) * e[0] for i in ids]
    assert across[0] == pytest.approx(across[1]) == pytest.approx(across[2])
    assert truths[-1].collision is not None and truths[-1].collision.actor_id == "Target"
    two = load_suite(write_ccc_2026(tmp_path / "deleted", text=CCC_2026.replace(
        'name="Delete_third" parameterType="int" value="0"', 'name="Delete_third" parameterType="int" value="1"'))).scenarios[0]
    assert two.actors[0].obstruction.behind.behind is None and "P3 is deleted at the start" in two.description


@pytest.mark.parametrize("change, reason", [
    (('offset="$Parked_offset"', 'offset="${-$Parked_offset}"'), "hides no road user crossing"),
    (('<TraveledDistanceCondition value="${1.5 * ($Target_syncS - $Target_initS)}"/>',
      '<TraveledDistanceCondition value="${($Target_syncS - $Target_initS) + 2}"/>'), "before it has crossed"),
    (('<SimulationTimeCondition value="0" rule="greaterThan"/>', '<SimulationTimeCondition value="2" rule="greaterThan"/>'),
     "deleted during the test"),
    (('name="Target_initS" parameterType="double" value="120"', 'name="Target_initS" parameterType="double" value="900"'),
     "lies off its trajectory"),
])
def test_a_crossing_placed_by_trajectories_that_does_not_map_fails_in_one_line(tmp_path, capsys, change, reason):
    """A parked car on the other side (it hides nothing), a stop before the target has crossed, a deletion during
    the test, an ``initialDistanceOffset`` past the trajectory's end: one line each."""
    text = CCC_2026.replace(*change)
    assert text != CCC_2026
    if "Delete_third" not in change[0]:
        text = text.replace('name="Delete_third" parameterType="int" value="0"',
                            'name="Delete_third" parameterType="int" value="1"')
    line = one_line_error(capsys, ["scenarios", "validate", str(write_ccc_2026(tmp_path, text=text))])
    assert reason in line and "ccc2026.xosc" in line, line


def test_an_ego_turning_spline_that_does_not_begin_straight_is_one_line(tmp_path, capsys):
    """An ego that Init sets on a clothoid spline turning from its first metre (Euro NCAP's turning tests begin with a
    straight run in along the approach): one line."""
    clothoid = ('<Trajectory name="turn" closed="false"><Shape><ClothoidSpline><ClothoidSplineSegment curvatureStart="0" '
                'curvatureEnd="0.1" length="20"><PositionStart><LanePosition roadId="1" laneId="-1" s="0"/>'
                '</PositionStart></ClothoidSplineSegment></ClothoidSpline></Shape></Trajectory>')
    text = CCC_2026.replace("<TrajectoryRef>EGO_TRAJECTORY</TrajectoryRef>", f"<TrajectoryRef>{clothoid}</TrajectoryRef>", 1)
    line = one_line_error(capsys, ["scenarios", "validate", str(write_ccc_2026(tmp_path, text=text))])
    assert "the ego's turning spline must begin with a straight segment" in line, line


def test_a_stop_on_the_egos_traveled_distance_at_an_intersection_needs_a_crossing(tmp_path, capsys):
    """At an intersection without a road user on a path or a synchronised car, the ego's traveled distance has no
    crossing to be past: one line (on a straight road it maps against where the actors started)."""
    stop = '<ByValueCondition><SimulationTimeCondition value="8" rule="greaterThan"/></ByValueCondition>'
    assert stop in CROSSING
    path = write_crossing(tmp_path)
    path.write_text(CROSSING.replace(stop, '<ByEntityCondition><TriggeringEntities triggeringEntitiesRule="any">'
                                           '<EntityRef entityRef="Ego"/></TriggeringEntities><EntityCondition>'
                                           '<TraveledDistanceCondition value="80"/></EntityCondition></ByEntityCondition>'))
    line = one_line_error(capsys, ["scenarios", "validate", str(path)])
    assert "a stop on the ego's traveled distance at an intersection maps beside" in line, line


# -------------------------------------------------------------------------------- a turn across an oncoming car

def test_a_turn_on_the_files_clothoids_across_an_oncoming_car(tmp_path):
    """Euro NCAP's CCFtap: the ego set on a clothoid spline turning left becomes our ``turn: left`` with the file's
    ``turn_shape`` (the spline after its straight run in, the body's centre 1.3 m ahead of the rear axle); the
    oncoming target, standing 100 m out and synchronised from 0.5 s, stays where the file puts it and sets off with a
    ``cross`` event. Its steady-state profile (20 m at 30 km/h) would have to start 3.2 s before the synchronisation
    does, so it sets off at 0.5 s, harder, to cover its 96.2 m in the 16.96 s left (closed form, the ego 97 m along
    its spline at 20 km/h); the ego's own indicator is left out; the baseline strikes the target."""
    import math

    advance = 12.379767735812528  # the turn's advance (= its offset across): tests/envs/test_env_scripting.py
    straight = 160 - (advance - 1.75) - 60  # so that the turn ends on the west arm's lane
    sc = load_suite(write_ccftap(tmp_path, straight_m=straight)).scenarios[0]
    ego, (target,) = sc.ego, sc.actors
    assert (ego.turn, ego.distance_m) == ("left", pytest.approx(100 - 1.3 - 2.25))
    shape = ego.turn_shape
    assert shape.start_m == pytest.approx(advance - 1.75, abs=1e-5) and shape.reference_m == pytest.approx(1.3)
    assert [(g.curvature_start_1pm, g.curvature_end_1pm, g.length_m) for g in shape.segments] == [
        (pytest.approx(k0, abs=1e-8), pytest.approx(k1, abs=1e-8), pytest.approx(length, abs=1e-5))
        for k0, k1, length in ncap_turn_segments()]
    v, u, arrive = 30 / 3.6, 156.2 - 60, 97 / (20 / 3.6)
    assert (target.approach, target.turn, target.speed_kmh) == ("oncoming", "straight", 0.0)
    assert target.distance_m == pytest.approx(100 - 1.3 - 2.25)
    (go,) = target.events
    assert go.when.time_s == pytest.approx(0.5) and go.do.cross.speed_kmh == pytest.approx(30.0)
    assert go.do.cross.accel_ms2 == pytest.approx(v / (2 * (arrive - 0.5 - u / v)), rel=1e-5)
    assert "sets off at 0.5 s, harder" in sc.description and "indicator" in sc.description
    assert math.isclose(v / (2 * (arrive - 0.5 - u / v)), 0.7693, rel_tol=1e-3)
    hit = rollout(sc)[-1].collision
    assert hit is not None and hit.actor_id == "Target"


def ccftap_walker(start: tuple[float, float], target: tuple[float, float]) -> str:
    """:data:`CCFTAP` with a pedestrian in place of its target car: standing at ``start`` heading south,
    synchronised to ``target`` (world points [m] of the template's junction)."""
    walker = ('<ScenarioObject name="Target"><Pedestrian name="p" mass="70" pedestrianCategory="pedestrian">'
              '<BoundingBox><Center x="0" y="0" z="0.9"/><Dimensions width="0.5" length="0.3" height="1.8"/>'
              '</BoundingBox></Pedestrian></ScenarioObject>')
    text = re.sub(r'<ScenarioObject name="Target">.*?</ScenarioObject>', walker, CCFTAP, flags=re.S)
    text = re.sub(r'<Private entityRef="Target">.*?</Private>',
                  f'<Private entityRef="Target"><PrivateAction><TeleportAction><Position><WorldPosition x="{start[0]!r}" '
                  f'y="{start[1]!r}" h="-1.5707963267948966"/></Position></TeleportAction></PrivateAction></Private>',
                  text, flags=re.S)
    return re.sub(r'<TargetPosition>.*?</TargetPosition>', f'<TargetPosition><WorldPosition x="{target[0]!r}" '
                                                           f'y="{target[1]!r}"/></TargetPosition>', text, flags=re.S)


def test_a_road_user_crossing_beside_a_turning_ego_needs_a_master_on_its_spline(tmp_path, capsys):
    """Beside an ego on a turning spline (Euro NCAP's CPTA) a crossing road user's path is mapped in the frame of the
    ego where the synchronisation meets them, so its TargetPositionMaster must be a point on that spline: one line."""
    advance = 12.379767735812528
    text = ccftap_walker((-15.0, 6.0), (-15.0, 0.0))
    text = re.sub(r'<TargetPositionMaster>.*?</TargetPositionMaster>', '<TargetPositionMaster><WorldPosition x="-5" '
                                                                       'y="0"/></TargetPositionMaster>', text, flags=re.S)
    assert "Pedestrian" in text and 'WorldPosition x="-15.0" y="0.0"' in text
    path = write_ccftap(tmp_path, straight_m=160 - (advance - 1.75) - 60, text=text)
    line = one_line_error(capsys, ["scenarios", "validate", str(path)])
    assert "TargetPositionMaster maps as a TrajectoryPosition on that spline" in line, line


def test_a_pedestrian_crossing_the_road_the_ego_turns_into(tmp_path):
    """Euro NCAP's CPTA: the ego turns left on its spline and a pedestrian crosses the road it turns into,
    synchronised to the ego's position on the spline. The path is mapped in the frame of the ego where the two meet
    (there the ego heads west along the exit lane, its front at x = -20): straight across from the ego's right, at
    the centre of its front, 10 m to walk; the environment places it against the turning ego's pose at that time,
    and the baseline strikes it."""
    advance = 12.379767735812528
    straight = 160 - (advance - 1.75) - 60
    turn_m = 2 * 2 * math.radians(ALPHA_DEG) / (1 / 9 + 1 / 1500) + math.radians(BETA_DEG) * 9
    master = straight + turn_m + (20 - (advance - 1.75) - (1.3 + 2.25))   # the ego's front at x = -20, on the exit lane
    text = ccftap_walker((-20.15, 11.75), (-20.15, 1.75))
    text = text.replace('<AbsoluteSpeed value="${30 / 3.6}"><TargetDistanceSteadyState distance="20"/>',
                        '<AbsoluteSpeed value="${5 / 3.6}"><TargetDistanceSteadyState distance="4"/>')
    text = text.replace('name="Ego_syncS" parameterType="double" value="97"',
                        f'name="Ego_syncS" parameterType="double" value="{master!r}"')
    sc = load_suite(write_ccftap(tmp_path, straight_m=straight, text=text)).scenarios[0]
    (ped,) = sc.actors
    assert (ped.type, ped.path.side) == ("pedestrian", "near")
    assert ped.path.angle_deg == pytest.approx(90.0, abs=0.05) and ped.path.impact_pct == pytest.approx(50.0, abs=0.5)
    assert ped.path.start_m == pytest.approx(10.0, abs=1e-3) and ped.path.lead_s == pytest.approx(0.0, abs=0.05)
    hit = rollout(sc)[-1].collision
    assert hit is not None and hit.actor_id == "Target"

"""Suite files: defaults merge, sweeps, id templating, every bad-input case as one FILE: FIELD: REASON line,
the scenarios CLI and the published JSON schema."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from envs.errors import InputError
from envs.suite import deep_merge, load_suite, load_suites
from testbed.cli import main
from testbed.commands.scenarios import schema_text

ROOT = Path(__file__).resolve().parents[2]

BASE = {
    "suite": "t",
    "defaults": {"fps": 20, "physics_hz": 60, "ego": {"lane": 1, "speed_kmh": 50}, "expect": {"baseline": "collision"}},
    "scenarios": [{"id": "a", "actors": [{"id": "target", "lane": 1, "gap_m": 20, "speed_kmh": 0}]}],
}


def cli(argv: list[str]) -> int:
    """Exit code of the testbed CLI run in-process."""
    try:
        return main(argv)
    except SystemExit as exit_:
        return int(exit_.code)


def write(tmp_path: Path, data, name: str = "suite.yaml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return path


def with_entry(**entry) -> dict:
    data = json.loads(json.dumps(BASE))
    data["scenarios"][0].update(entry)
    return data


def test_defaults_merge_deeply_and_lists_replace():
    assert deep_merge({"a": {"b": 1, "c": [1]}, "d": 1}, {"a": {"c": [2]}, "e": 2}) == {"a": {"b": 1, "c": [2]}, "d": 1, "e": 2}


def test_an_entry_expect_replaces_the_default_expect(tmp_path):
    """``expect`` is stated as a whole per entry; other mappings (``ego``) still merge."""
    data = json.loads(json.dumps(BASE))
    data["defaults"]["expect"] = {"baseline": "collision", "warning": True, "warning_lead_s": {"min": 1.0}}
    data["scenarios"].append({"id": "b", "ego": {"speed_kmh": 30}, "expect": {"baseline": "safe", "warning": False},
                              "actors": [{"id": "target", "lane": 0, "gap_m": 20, "speed_kmh": 0}]})
    a, b = load_suite(write(tmp_path, data)).scenarios
    assert a.expect.model_dump(exclude_none=True) == data["defaults"]["expect"]
    assert b.expect.model_dump(exclude_none=True) == {"baseline": "safe", "warning": False}
    assert (b.ego.lane, b.ego.speed_kmh) == (1, 30)


def test_load_and_defaults(tmp_path):
    suite = load_suite(write(tmp_path, with_entry(ego={"speed_kmh": 30})))
    (sc,) = suite.scenarios
    assert (suite.suite, sc.id, sc.suite, sc.ego.lane, sc.ego.speed_kmh, sc.fps) == ("t", "a", "t", 1, 30, 20)
    assert sc.ticks_per_step == 3 and sc.camera.width == 224
    same = load_suite(write(tmp_path, with_entry(ego={"speed_kmh": 30}), "b.yaml")).scenarios[0]
    assert sc.content_hash() == same.content_hash()
    assert sc.content_hash() != suite.scenarios[0].model_copy(update={"duration_s": 9.0}).content_hash()


def test_hashes_are_stable_across_later_fields():
    """A scenario's hashes are what they were before later fields (:data:`envs.scenario.HASH_NEUTRAL`) existed —
    these literals are the hashes of the code before ``sync`` — so clips, baseline caches and archives stay valid;
    a scenario that sets such a field hashes otherwise."""
    from envs.scenario import HASH_NEUTRAL, Scenario

    data = {"id": "x", "fps": 20, "physics_hz": 60, "duration_s": 6.0, "road": {"kind": "highway", "lanes": 2},
            "ego": {"lane": 1, "speed_kmh": 50}, "actors": [{"id": "t", "lane": 1, "gap_m": 30, "speed_kmh": 0}],
            "expect": {"baseline": "collision"}}
    sc = Scenario.model_validate(data)
    assert (sc.simulation_hash(), sc.content_hash()) == ("b3f94ae3f3089321", "b57258a7dea6fcca")
    assert "sync" in HASH_NEUTRAL["actors"] and "sync" in sc.actors[0].model_dump()
    crossing = {"id": "x", "road": {"kind": "intersection"}, "ego": {"speed_kmh": 40, "distance_m": 60},
                "expect": {"baseline": "collision"},
                "actors": [{"id": "t", "approach": "left", "turn": "straight", "speed_kmh": 30}]}
    synced = Scenario.model_validate({**crossing, "actors": [{**crossing["actors"][0], "sync": {}}]})
    placed = Scenario.model_validate({**crossing, "actors": [{**crossing["actors"][0], "distance_m": 30}]})
    assert synced.simulation_hash() != placed.simulation_hash()


def test_matrix_grid_templated_ids_and_params(tmp_path):
    data = with_entry(id="ccrs-{speed_kmh}kmh-{actors.target.lateral_m}m",
                      matrix={"ego.speed_kmh": [20, 40.0], "actors.target.lateral_m": [0.0, -0.45]})
    suite = load_suite(write(tmp_path, data))
    assert suite.ids == ["ccrs-20kmh-0m", "ccrs-20kmh--0.45m", "ccrs-40kmh-0m", "ccrs-40kmh--0.45m"]
    last = suite.scenarios[-1]
    assert last.ego.speed_kmh == 40 and last.actors[0].lateral_m == -0.45
    assert last.params == {"ego.speed_kmh": 40, "actors.target.lateral_m": -0.45}


def test_matrix_without_placeholders_and_linked_paths(tmp_path):
    data = with_entry(id="ccrb", actors=[{"id": "lead", "lane": 1, "headway_s": 1.0, "speed_kmh": 30}],
                      matrix={"ego.speed_kmh|actors[0].speed_kmh": [30, 60]})
    suite = load_suite(write(tmp_path, data))
    assert suite.ids == ["ccrb-30", "ccrb-60"]
    assert [(s.ego.speed_kmh, s.actors[0].speed_kmh) for s in suite.scenarios] == [(30, 30), (60, 60)]


def test_sample_is_seeded_and_typed(tmp_path):
    data = with_entry(id="s-{speed_kmh}", sample={"n": 5, "seed": 3, "ranges": {
        "ego.speed_kmh": [30, 80], "actors.target.lateral_m": [-0.5, 0.5], "conditions.surface": {"choice": ["dry", "wet"]}}})
    a = load_suite(write(tmp_path, data)).scenarios
    b = load_suite(write(tmp_path, data, "again.yaml")).scenarios
    assert [s.model_dump() for s in a] == [s.model_dump() for s in b]
    assert all(isinstance(s.params["ego.speed_kmh"], int) and 30 <= s.ego.speed_kmh <= 80 for s in a)
    assert all(-0.5 <= s.actors[0].lateral_m <= 0.5 and s.conditions.surface in ("dry", "wet") for s in a)
    untemplated = with_entry(id="s", sample={"n": 3, "ranges": {"ego.speed_kmh": [30.0, 80.0]}})
    assert load_suite(write(tmp_path, untemplated, "plain.yaml")).ids == ["s-000", "s-001", "s-002"]


def test_perturb_one_at_a_time_with_defaults_as_nominal(tmp_path):
    data = with_entry(id="r", perturb={"ego.speed_kmh": [-5, 5], "actors.target.lateral_m": [0.5],
                                       "conditions.lighting": ["night_unlit"]})
    suite = load_suite(write(tmp_path, data))
    assert suite.ids == ["r", "r~speed_kmh-5", "r~speed_kmh+5", "r~lateral_m+0.5", "r~lighting-night_unlit"]
    by_id = {s.id: s for s in suite.scenarios}
    assert by_id["r~speed_kmh-5"].ego.speed_kmh == 45 and by_id["r~speed_kmh-5"].actors[0].lateral_m == 0.0
    assert by_id["r~lateral_m+0.5"].actors[0].lateral_m == 0.5  # nominal 0.0 is the model default
    assert by_id["r~lighting-night_unlit"].conditions.lighting == "night_unlit"
    assert by_id["r"].params == {}


BAD_CASES = [
    ("unknown key", with_entry(ego={"speedkmh": 50}), "scenarios[0].ego.speedkmh: unknown key"),
    ("wrong type", with_entry(ego={"speed_kmh": "fast"}), "scenarios[0].ego.speed_kmh: must be a number (got 'fast')"),
    ("negative speed", with_entry(actors=[{"id": "x", "lane": 1, "gap_m": 20, "speed_kmh": -5}]),
     "scenarios[0].actors[0].speed_kmh: must be >= 0 (got -5)"),
    ("overlap at start", with_entry(actors=[{"id": "x", "lane": 1, "offset_m": 3.0}]),
     "scenarios[0].actors[0].offset_m: the actor overlaps the ego at start"),
    ("overlap across lanes", with_entry(actors=[{"id": "x", "lane": 2, "offset_m": 0.0, "lateral_m": -2.5}]),
     "scenarios[0].actors[0].offset_m: the actor overlaps the ego at start"),
    ("event to unknown lane", with_entry(actors=[{"id": "x", "lane": 0, "gap_m": 20, "events": [
        {"when": {"time_s": 1}, "do": {"change_lane": {"to_lane": 5}}}]}]),
     "scenarios[0].actors[0].events[0].do.change_lane.to_lane: unknown lane 5 (the road has lanes 0..2)"),
    ("event naming unknown actor", with_entry(actors=[{"id": "x", "lane": 0, "gap_m": 20, "events": [
        {"when": {"gap_m_below": 10, "ref": "ghost"}, "do": {"brake": {"decel_ms2": 3}}}]}]),
     "scenarios[0].actors[0].events[0].when.ref: unknown actor 'ghost'"),
    ("duplicate scenario ids", {**BASE, "scenarios": BASE["scenarios"] * 2},
     "scenarios[1].id: duplicate scenario id 'a' (first at scenarios[0])"),
    ("duplicate actor ids", with_entry(actors=[{"id": "x", "lane": 0, "gap_m": 20}, {"id": "x", "lane": 2, "gap_m": 20}]),
     "scenarios[0].actors[1].id: duplicate actor id 'x'"),
    ("physics not a multiple of fps", with_entry(physics_hz=50),
     "scenarios[0].physics_hz: must be a multiple of fps=20 (got 50)"),
    ("unknown ego lane", with_entry(ego={"lane": 3}), "scenarios[0].ego.lane: unknown lane 3 (the road has lanes 0..2)"),
    ("missing baseline", {**with_entry(expect={"warning": True}), "defaults": {"ego": {"lane": 1, "speed_kmh": 50}}},
     "scenarios[0].expect.baseline: required"),
    ("unknown expect key", with_entry(expect={"baseline": "safe", "ttc_warn": {"min": 1}}),
     "scenarios[0].expect.ttc_warn: unknown key"),
    ("bad literal", with_entry(conditions={"surface": "mud"}),
     "scenarios[0].conditions.surface: must be one of 'dry', 'wet', 'snow' or 'ice' (got 'mud')"),
    ("two triggers", with_entry(actors=[{"id": "x", "lane": 1, "gap_m": 20, "events": [
        {"when": {"time_s": 1, "ttc_s_below": 2}, "do": {"brake": {"decel_ms2": 3}}}]}]),
     "scenarios[0].actors[0].events[0].when: must give exactly one of time_s, gap_m_below, ttc_s_below, "
     "ego_speed_kmh_below (got time_s, ttc_s_below)"),
    ("placement missing", with_entry(actors=[{"id": "x", "lane": 1}]),
     "scenarios[0].actors[0]: must give exactly one of gap_m, headway_s, ttc_s, offset_m (got none)"),
    ("ttc placement without closing", with_entry(actors=[{"id": "x", "lane": 1, "ttc_s": 4, "speed_kmh": 60}]),
     "scenarios[0].actors[0].ttc_s: needs the ego faster than the actor"),
    ("cross on a highway", with_entry(actors=[{"id": "x", "lane": 0, "gap_m": 20, "events": [
        {"when": {"time_s": 1}, "do": {"cross": {"speed_kmh": 30}}}]}]),
     "scenarios[0].actors[0].events[0].do.cross: cross needs an intersection road or a path (got highway, no path)"),
    ("unknown placeholder", with_entry(id="a-{speed}", matrix={"ego.speed_kmh": [10]}),
     "scenarios[0].id: unknown placeholder {speed} (sweep parameters: ego.speed_kmh)"),
    ("bad matrix path", with_entry(matrix={"actors.nobody.gap_m": [10]}),
     "scenarios[0].matrix.actors.nobody.gap_m: no such parameter path 'actors.nobody.gap_m' (no item with id 'nobody')"),
    ("ego field of another road kind", with_entry(ego={"distance_m": 30}),
     "scenarios[0].ego.distance_m: only on an intersection road (got highway)"),
    ("unknown top-level key", {**BASE, "defualts": {}}, "defualts: unknown key"),
    ("variant failing", with_entry(id="v", matrix={"ego.speed_kmh": [50, -10]}),
     "scenarios[0].ego.speed_kmh: must be >= 0 (got -10) (in v--10)"),
]


@pytest.mark.parametrize("name, data, expected", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_input_is_one_line_naming_file_and_field(tmp_path, name, data, expected):
    path = write(tmp_path, data)
    with pytest.raises(InputError) as info:
        load_suite(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {expected}"), message
    assert "\n" not in message


def test_invalid_yaml_and_missing_file(tmp_path):
    path = write(tmp_path, "suite: t\nscenarios: [\n")
    with pytest.raises(InputError, match=r"suite\.yaml: invalid YAML: line 3"):
        load_suite(path)
    with pytest.raises(InputError, match="no such file"):
        load_suite(tmp_path / "nope.yaml")


def test_load_suites_directory_and_duplicate_suite_ids(tmp_path):
    write(tmp_path, BASE, "a.yaml")
    write(tmp_path, {**BASE, "suite": "u"}, "b.yaml")
    assert [s.suite for s in load_suites([tmp_path])] == ["t", "u"]
    write(tmp_path, BASE, "c.yaml")
    with pytest.raises(InputError, match=r"c\.yaml: suite: duplicate suite id 't'"):
        load_suites([tmp_path])


def test_cli_validate_exit_codes_and_one_line_errors(tmp_path, capsys):
    good = write(tmp_path, BASE, "good.yaml")
    bad = write(tmp_path, with_entry(ego={"speed_kmh": -1}), "bad.yaml")
    assert cli(["scenarios", "validate", str(good)]) == 0
    assert "ok" in capsys.readouterr().out
    assert cli(["scenarios", "validate", str(good), str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {bad}: scenarios[0].ego.speed_kmh: must be >= 0 (got -1)"]
    assert cli(["scenarios", "list", str(bad)]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_cli_list_and_show(tmp_path, capsys):
    path = write(tmp_path, with_entry(id="c-{speed_kmh}", matrix={"ego.speed_kmh": [10, 20]}))
    assert cli(["scenarios", "list", str(path), "--ids"]) == 0
    assert capsys.readouterr().out.split() == ["c-10", "c-20"]
    assert cli(["scenarios", "show", str(path), "c-20"]) == 0
    shown = yaml.safe_load(capsys.readouterr().out)
    assert shown["ego"]["speed_kmh"] == 20 and shown["road"]["lanes"] == 3 and len(shown["content_hash"]) == 16
    assert cli(["scenarios", "show", str(path), "c-30"]) == 2


def test_published_schema_is_up_to_date():
    published = (ROOT / "scenarios" / "schema.json").read_text(encoding="utf-8")
    assert published == schema_text(), "regenerate: testbed scenarios schema --out scenarios/schema.json"
    schema = json.loads(published)
    entry = schema["$defs"]["ScenarioEntry"]["properties"]
    assert {"matrix", "sample", "perturb", "ego", "actors", "expect"} <= set(entry)
    assert schema["$defs"]["Expect"]["additionalProperties"] is False

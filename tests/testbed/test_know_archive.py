"""The SQLite accident archive: migrations, dedup, anonymisation, concurrent writers, merge, export, observer."""

from __future__ import annotations

import multiprocessing as mp
import pickle

import pytest
from know_support import episode, follow_safely, rear_end

from envs.errors import InputError
from model.reports import accident_report, non_accident_report
from model.reports.importers import read_corpus
from testbed.archive import SCHEMA_VERSION, Archive, ArchivedReport
from testbed.archive.anonymise import pseudonym
from testbed.archive.observer import ArchiveObserver

SCENARIO = "ccrs-v50-secret"


def _reports(scenario_id: str = SCENARIO, seed: int = 7) -> list[ArchivedReport]:
    ep = episode(scenario_id, seed)
    acc = accident_report(rear_end(), ep)
    acc = acc.model_copy(update={"narrative": acc.narrative + f" Logged as {scenario_id} / lead-17."})
    alert = {"message": "BRAKE NOW! lead-17 ahead.", "agents": [{"actor_id": "lead-17", "kind": "car"}]}
    return [ArchivedReport("warning", acc, alert), ArchivedReport("baseline_collision", acc),
            ArchivedReport("safe", non_accident_report(follow_safely(), ep))]


SUITE = "suite-secret"
SIM_HASH = "a1b2c3d4e5f60718"
MODELS = {"anticipator": "f" * 64}


def _add(archive: Archive, scenario_id: str = SCENARIO, seed: int = 7, policy: str = "warning-aeb",
         suite: str = SUITE, scenario_hash: str = SIM_HASH, models: dict | None = None) -> bool:
    return archive.add_episode(suite=suite, scenario_id=scenario_id, seed=seed, policy=policy,
                               scenario_hash=scenario_hash, models=MODELS if models is None else models,
                               family="ccrs", outcome="avoided", reports=_reports(scenario_id, seed),
                               identifiers=[f"{scenario_id}#{seed}", "lead-17"])


def test_new_archive_is_wal_at_current_version(tmp_path):
    with Archive(tmp_path / "a.sqlite") as archive:
        assert archive.version == SCHEMA_VERSION == 3
        assert archive.conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_same_episodes_same_archive_content(tmp_path):
    dumps = []
    for name in ("x.sqlite", "y.sqlite"):
        with Archive(tmp_path / name) as archive:
            _add(archive, seed=1), _add(archive, seed=2)
            dumps.append(list(archive.conn.iterdump()))
    assert dumps[0] == dumps[1]


def test_migration_from_v1_keeps_rows(tmp_path):
    path = tmp_path / "old.sqlite"
    with Archive(path, upto=1) as old:
        assert old.version == 1
        old.conn.execute("INSERT INTO episodes (episode_key, scenario, family, policy, outcome) "
                         "VALUES ('k', 's', 'ccrs', 'p', 'safe')")
        old.conn.execute("INSERT INTO reports (episode_id, origin, ordinal, kind, report_json) "
                         "VALUES (1, 'safe', 0, 'non_accident', '{\"kind\": \"non_accident\"}')")
    with Archive(path) as new:
        assert new.version == 3
        assert new.conn.execute("SELECT kind, alert_json FROM reports").fetchall() == [("non_accident", None)]
        assert [r.kind for r in new.reports()] == ["non_accident"]
        # version 3: the old row keeps its key, its suite, simulation hash and model digests are unknown
        assert new.conn.execute("SELECT episode_key, suite, scenario_hash, models FROM episodes").fetchall() == [
            ("k", None, None, None)]


def test_migration_from_v2_archives_a_rerun_anew(tmp_path):
    path = tmp_path / "v2.sqlite"
    with Archive(path, upto=2) as old:
        old_key = pseudonym(f"{SCENARIO}\x1f7\x1fwarning-aeb", old.salt)  # the version-2 key: scenario, seed, policy
        old.conn.execute("INSERT INTO episodes (episode_key, scenario, family, policy, outcome) VALUES (?,?,?,?,?)",
                         (old_key, pseudonym(SCENARIO, old.salt), "ccrs", "warning-aeb", "avoided"))
    with Archive(path) as new:
        assert _add(new) is True  # not matched against a record of unknown scenario hash and model
        assert _add(new) is False
        stats = new.stats()
    assert stats["episodes"] == 2 and stats["duplicates_skipped"] == 1


def test_dedup_key_holds_suite_scenario_hash_and_model_digests(tmp_path):
    with Archive(tmp_path / "a.sqlite") as archive:
        assert _add(archive) is True
        assert _add(archive) is False  # the same episode again
        assert _add(archive, seed=8) is True
        assert _add(archive, policy="ttc-aeb") is True
        assert _add(archive, suite="other-suite") is True
        assert _add(archive, scenario_hash="ffffffffffffffff") is True  # the scenario changed
        assert _add(archive, models={"anticipator": "e" * 64}) is True  # retrained at the same path
        assert _add(archive, models={}) is True
        assert _add(archive, models={"anticipator": "e" * 64}) is False
        stats = archive.stats()
        assert archive.conn.execute("SELECT models FROM episodes ORDER BY id").fetchall()[-2:] == [
            ('{"anticipator":"' + "e" * 64 + '"}',), ("{}",)]
    assert stats["episodes"] == 7 and stats["reports"] == 21 and stats["duplicates_skipped"] == 2
    assert stats["origins"] == {"baseline_collision": 7, "safe": 7, "warning": 7}
    assert stats["collision_types"] == {"rear_end": 14} and stats["severities"] == {"major": 14}


def test_anonymisation_leaves_no_raw_id(tmp_path):
    path = tmp_path / "a.sqlite"
    with Archive(path, salt="s3cret") as archive:
        _add(archive)
        reports = list(archive.reports())
        alert = archive.conn.execute("SELECT alert_json FROM reports WHERE origin = 'warning'").fetchone()[0]
    raw = b"".join(p.read_bytes() for p in tmp_path.iterdir())
    for ident in (SCENARIO, SUITE, SIM_HASH, "lead-17", f"{SCENARIO}#7"):
        assert ident.encode() not in raw
    assert pseudonym(SCENARIO, "s3cret").encode() in raw
    assert pseudonym("lead-17", "s3cret") in alert
    for r in reports:
        assert r.seed is None and r.source == "archive"
        assert all(c % 10.0 == 0.0 for c in r.location_m)  # coarsened to the 10 m grid
        assert r.time_s % 0.5 == 0.0


def _writer(path: str, seeds: list[int], start) -> None:
    with Archive(path) as archive:
        start.wait(60)  # both processes begin writing at the same instant
        for seed in seeds:
            _add(archive, seed=seed)


@pytest.mark.slow
def test_two_processes_writing_at_once_lose_nothing(tmp_path):
    path = str(tmp_path / "shared.sqlite")
    Archive(path).close()
    ctx = mp.get_context("spawn")
    start = ctx.Barrier(2)
    procs = [ctx.Process(target=_writer, args=(path, list(range(0, 40)), start)),
             ctx.Process(target=_writer, args=(path, list(range(30, 70)), start))]  # seeds 30–39 written by both
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    assert [p.exitcode for p in procs] == [0, 0]
    with Archive(path) as archive:
        stats = archive.stats()
        rows = archive.conn.execute("SELECT COUNT(DISTINCT episode_key) FROM episodes").fetchone()[0]
    assert stats["episodes"] == rows == 70 and stats["reports"] == 70 * 3
    assert stats["duplicates_skipped"] == 10  # seeds 30–39: one of the two writes of each


def test_merge_and_export(tmp_path):
    a, b, c = (tmp_path / n for n in ("a.sqlite", "b.sqlite", "c.sqlite"))
    with Archive(a) as x:
        _add(x, seed=1), _add(x, seed=2)
    with Archive(b) as y:
        _add(y, seed=2), _add(y, seed=3)
    with Archive(a) as x:
        assert x.merge_from(b) == (1, 1)
        assert x.stats()["episodes"] == 3
        n = x.export_jsonl(tmp_path / "out.jsonl", ("baseline_collision",))
    assert n == 3 and [r.collision_type for r in read_corpus([tmp_path / "out.jsonl"])] == ["rear_end"] * 3
    Archive(c, salt="other").close()
    with Archive(a) as x, pytest.raises(InputError, match="different salt"):
        x.merge_from(c)
    with Archive(a) as x, pytest.raises(InputError, match="no such archive"):
        x.merge_from(tmp_path / "missing.sqlite")


def test_not_an_archive_is_input_error(tmp_path):
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(InputError, match="not a usable archive"):
        Archive(junk)


def test_archive_observer_archives_an_avoided_collision(tmp_path, caplog):
    path = tmp_path / "run" / "archive.sqlite"
    observer = pickle.loads(pickle.dumps(ArchiveObserver(path, policy="warning-aeb@ttc-oracle")))
    ep = episode()
    baseline = rear_end(v_ms=20.0, gap0_m=30.0)
    intervention = follow_safely(steps=20)
    observer.on_warning(ep, intervention[3], 0.8)
    result = {"episode_id": f"{SUITE}/{SCENARIO}", "suite": SUITE, "scenario_id": SCENARIO, "seed": 7,
              "family": "ccrs", "simulation_hash": SIM_HASH, "files_sha256": MODELS, "outcome": "avoided",
              "alerts": [{"step": 3, "time_s": 0.3, "alert": {"message": "Brake", "agents": []}}]}
    observer.commit(result, observer.on_episode_end(result, ep, baseline, intervention))
    assert not caplog.records
    with caplog.at_level("WARNING", logger="testbed.archive.observer"):
        # the same episode again: deduplicated, and said so
        observer.commit(result, observer.on_episode_end(result, ep, baseline, intervention))
    assert [r.getMessage() for r in caplog.records] == [
        f"archive {path}: {SUITE}/{SCENARIO} is archived already (same suite, scenario, seed, policy, simulation and "
        "model files): kept the earlier record"]
    with Archive(path) as archive:
        assert archive.stats()["episodes"] == 1 and archive.stats()["duplicates_skipped"] == 1
        rows = archive.conn.execute("SELECT origin, kind, alert_json IS NOT NULL FROM reports ORDER BY id").fetchall()
        assert archive.conn.execute("SELECT outcome FROM episodes").fetchone()[0] == "avoided"
    assert rows == [("warning", "accident", 1), ("safe", "non_accident", 0), ("baseline_collision", "accident", 0)]
    assert observer._archive is not None
    assert pickle.loads(pickle.dumps(observer))._archive is None  # each process opens its own connection
    changed = {**result, "files_sha256": {"anticipator": "e" * 64}}
    observer.commit(changed, observer.on_episode_end(changed, ep, baseline, intervention))
    with Archive(path) as archive:  # a retrained model (same spec, other file) is a new episode
        assert archive.stats()["episodes"] == 2 and archive.stats()["duplicates_skipped"] == 1

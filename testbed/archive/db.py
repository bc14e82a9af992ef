"""The SQLite accident archive (paper, post-step): one row per archived episode, one per report.

stdlib ``sqlite3`` in WAL mode, so several worker processes append at once (each write is one ``BEGIN
IMMEDIATE`` transaction, waiting up to ``busy_timeout``). The schema version is SQLite's ``user_version``;
:data:`MIGRATIONS` upgrades an older file on open. Episodes are deduplicated by what determines them — suite,
scenario, seed, ``POLICY@ANTICIPATOR``, the scenario's simulation hash and the digests of the model files the
run's specs name — so a changed scenario or a retrained model at the same path is archived anew; a second write
of the same episode is skipped whole and counted (``duplicates_skipped`` in :meth:`Archive.stats`). Episodes
archived before version 3 keep their older key (without suite, hash and digests; those columns are NULL): a
re-run of one is archived anew rather than matched against a record of unknown scenario and model. Everything
stored passes through :mod:`testbed.archive.anonymise` first.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from envs.errors import InputError
from model.reports.importers import write_corpus
from model.reports.schema import Report
from testbed.archive.anonymise import anonymise_alert, anonymise_report, archive_salt, pseudonym

ORIGINS = ("warning", "collision", "baseline_collision", "safe")
BUSY_TIMEOUT_MS = 60_000

# Migration n takes a file from version n-1 to n.
MIGRATIONS: tuple[str, ...] = (
    # 1: episodes and their reports
    """
    CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
    CREATE TABLE episodes (
        id INTEGER PRIMARY KEY,
        episode_key TEXT NOT NULL UNIQUE,
        scenario TEXT NOT NULL,
        family TEXT,
        policy TEXT NOT NULL,
        outcome TEXT NOT NULL
    );
    CREATE TABLE reports (
        id INTEGER PRIMARY KEY,
        episode_id INTEGER NOT NULL REFERENCES episodes(id),
        origin TEXT NOT NULL,
        ordinal INTEGER NOT NULL,
        kind TEXT NOT NULL,
        collision_type TEXT,
        severity TEXT,
        report_json TEXT NOT NULL,
        UNIQUE (episode_id, origin, ordinal)
    );
    """,
    # 2: the alert behind a warning report, and an index for stats by class
    """
    ALTER TABLE reports ADD COLUMN alert_json TEXT;
    CREATE INDEX reports_by_class ON reports (kind, collision_type, severity);
    """,
    # 3: what the dedup key now also holds: suite and scenario simulation hash (pseudonyms), model file digests
    """
    ALTER TABLE episodes ADD COLUMN suite TEXT;
    ALTER TABLE episodes ADD COLUMN scenario_hash TEXT;
    ALTER TABLE episodes ADD COLUMN models TEXT;
    """,
)
EPISODE_COLUMNS = "episode_key, scenario, family, policy, outcome, suite, scenario_hash, models"
SCHEMA_VERSION = len(MIGRATIONS)


@dataclass(frozen=True)
class ArchivedReport:
    """A report to archive with its origin (``warning``, ``collision``, ``baseline_collision``, ``safe``) and,
    for warnings, the alert built for it."""

    origin: str
    report: Report
    alert: dict | None = None


def models_text(models: Mapping[str, str]) -> str:
    """Canonical text of the model digests of an episode (role → sha256), as keyed and stored."""
    return json.dumps(dict(models), sort_keys=True, separators=(",", ":"))


def episode_key(suite: str, scenario_id: str, seed: int, policy: str, scenario_hash: str,
                models: Mapping[str, str], salt: str) -> str:
    """Dedup key of an episode: keyed hash of (suite, scenario, seed, policy, simulation hash, model digests)."""
    return pseudonym("\x1f".join([suite, scenario_id, str(seed), policy, scenario_hash, models_text(models)]), salt)


class Archive:
    """An open archive file (created and migrated as needed).

    :param path: the SQLite file
    :param salt: salt of a new archive (default ``$TESTBED_ARCHIVE_SALT`` or the built-in one); an existing
        archive keeps its own
    :param upto: migrate only this far (tests of the migrations); default the current version
    """

    def __init__(self, path: str | Path, salt: str | None = None, *, upto: int = SCHEMA_VERSION) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.conn = sqlite3.connect(self.path, timeout=BUSY_TIMEOUT_MS / 1000, isolation_level=None)
            self.conn.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")
            self.conn.execute("PRAGMA journal_mode = WAL")
            self.conn.execute("PRAGMA foreign_keys = ON")
            self._migrate(upto, salt)
        except sqlite3.DatabaseError as err:
            raise InputError(f"not a usable archive: {err}", file=str(self.path)) from None
        salt_set = self.meta("salt")
        assert salt_set is not None  # every migrated archive holds its salt
        self.salt: str = salt_set

    # -- schema -----------------------------------------------------------------------------------------
    @property
    def version(self) -> int:
        return self.conn.execute("PRAGMA user_version").fetchone()[0]

    def _migrate(self, upto: int, salt: str | None) -> None:
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            current = self.version
            if current > SCHEMA_VERSION:
                raise InputError(f"schema version {current} is newer than this testbed's {SCHEMA_VERSION}",
                                 file=str(self.path))
            for n in range(current, upto):
                for statement in MIGRATIONS[n].split(";"):
                    if statement.strip():
                        self.conn.execute(statement)
                if n == 0:
                    self.conn.execute("INSERT INTO meta VALUES ('salt', ?)", (archive_salt(salt),))
                self.conn.execute(f"PRAGMA user_version = {n + 1}")
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise

    def meta(self, key: str) -> str | None:
        row = self.conn.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return row[0] if row else None

    # -- writing ----------------------------------------------------------------------------------------
    def add_episode(self, *, suite: str, scenario_id: str, seed: int, policy: str, scenario_hash: str,
                    models: Mapping[str, str], family: str | None, outcome: str,
                    reports: Sequence[ArchivedReport], identifiers: Sequence[str] = ()) -> bool:
        """Archive one episode and its reports in one transaction; False (and ``duplicates_skipped`` counted)
        when it was already archived.

        :param scenario_hash: the scenario's :meth:`~envs.scenario.Scenario.simulation_hash`
        :param models: sha256 of the model files the run's specs name, by role (``anticipator``, ``driver``;
            the episode's ``files_sha256``); empty when they name none
        :param identifiers: further raw ids (episode, actors) to scrub from free text
        """
        for r in reports:
            if r.origin not in ORIGINS:
                raise ValueError(f"unknown origin {r.origin!r}")
        idents = [scenario_id, *identifiers]
        key = episode_key(suite, scenario_id, seed, policy, scenario_hash, models, self.salt)
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            cur = self.conn.execute(
                f"INSERT OR IGNORE INTO episodes ({EPISODE_COLUMNS}) VALUES (?,?,?,?,?,?,?,?)",
                (key, pseudonym(scenario_id, self.salt), family, policy, outcome, pseudonym(suite, self.salt),
                 pseudonym(scenario_hash, self.salt), models_text(models)))
            if cur.rowcount == 0:
                self.conn.execute("INSERT INTO meta VALUES ('duplicates_skipped', '1') ON CONFLICT (key) "
                                  "DO UPDATE SET value = CAST(value AS INTEGER) + 1")
                self.conn.execute("COMMIT")
                return False
            episode_id = cur.lastrowid
            counts: dict[str, int] = {}
            for r in reports:
                ordinal = counts.get(r.origin, 0)
                counts[r.origin] = ordinal + 1
                report = anonymise_report(r.report, self.salt, idents).model_copy(update={"source": "archive"})
                alert = anonymise_alert(r.alert, self.salt, idents) if r.alert is not None else None
                self.conn.execute(
                    "INSERT INTO reports (episode_id, origin, ordinal, kind, collision_type, severity, report_json,"
                    " alert_json) VALUES (?,?,?,?,?,?,?,?)",
                    (episode_id, r.origin, ordinal, report.kind, report.collision_type, report.severity,
                     report.to_json(), json.dumps(alert, sort_keys=True) if alert is not None else None))
            self.conn.execute("COMMIT")
            return True
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise

    def merge_from(self, source: str | Path) -> tuple[int, int]:
        """Copy the episodes of another archive that this one lacks; returns (added, skipped as duplicates).

        :raises InputError: when the source uses another salt (its hashed keys could not be deduplicated)
        """
        if not Path(source).is_file():
            raise InputError("no such archive", file=str(source))
        src = Archive(source)
        try:
            if src.salt != self.salt:
                raise InputError("archive uses a different salt; merge needs archives made with the same "
                                 "TESTBED_ARCHIVE_SALT", file=str(source))
            added = skipped = 0
            episodes = src.conn.execute(f"SELECT id, {EPISODE_COLUMNS} FROM episodes ORDER BY id").fetchall()
            self.conn.execute("BEGIN IMMEDIATE")
            try:
                for src_id, *row in episodes:
                    cur = self.conn.execute(f"INSERT OR IGNORE INTO episodes ({EPISODE_COLUMNS}) "
                                            "VALUES (?,?,?,?,?,?,?,?)", row)
                    if cur.rowcount == 0:
                        skipped += 1
                        continue
                    added += 1
                    for rep in src.conn.execute(
                            "SELECT origin, ordinal, kind, collision_type, severity, report_json, alert_json"
                            " FROM reports WHERE episode_id = ? ORDER BY id", (src_id,)):
                        self.conn.execute(
                            "INSERT INTO reports (episode_id, origin, ordinal, kind, collision_type, severity,"
                            " report_json, alert_json) VALUES (?,?,?,?,?,?,?,?)", (cur.lastrowid, *rep))
                self.conn.execute("COMMIT")
            except BaseException:
                self.conn.execute("ROLLBACK")
                raise
            return added, skipped
        finally:
            src.close()

    # -- reading ----------------------------------------------------------------------------------------
    def reports(self, origins: Sequence[str] = ORIGINS) -> Iterator[Report]:
        """Archived reports of the given origins, in archive order."""
        marks = ",".join("?" * len(origins))
        for (text,) in self.conn.execute(f"SELECT report_json FROM reports WHERE origin IN ({marks}) ORDER BY id",
                                         tuple(origins)):
            yield Report.from_json(text, file=str(self.path))

    def stats(self) -> dict:
        """Counts: episodes by outcome (and the repeated writes skipped as duplicates), reports by origin, and
        accident reports by collision type and severity."""

        def grouped(sql: str) -> dict:
            return {(k if k is not None else "unknown"): n for k, n in self.conn.execute(sql)}

        return {
            "schema_version": self.version,
            "episodes": self.conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0],
            "duplicates_skipped": int(self.meta("duplicates_skipped") or 0),
            "outcomes": grouped("SELECT outcome, COUNT(*) FROM episodes GROUP BY outcome ORDER BY outcome"),
            "reports": self.conn.execute("SELECT COUNT(*) FROM reports").fetchone()[0],
            "origins": grouped("SELECT origin, COUNT(*) FROM reports GROUP BY origin ORDER BY origin"),
            "collision_types": grouped("SELECT collision_type, COUNT(*) FROM reports WHERE kind = 'accident'"
                                       " GROUP BY collision_type ORDER BY collision_type"),
            "severities": grouped("SELECT severity, COUNT(*) FROM reports WHERE kind = 'accident'"
                                  " GROUP BY severity ORDER BY severity"),
        }

    def export_jsonl(self, path: str | Path, origins: Sequence[str] = ORIGINS) -> int:
        """Write the archived reports as a corpus (JSON lines); returns how many."""
        reports = list(self.reports(origins))
        write_corpus(reports, path)
        return len(reports)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> "Archive":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

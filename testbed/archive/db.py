"""The SQLite accident archive (paper, post-step): one row per archived episode, one per report.

stdlib ``sqlite3`` in WAL mode, so several worker processes append at once (each write is one ``BEGIN
IMMEDIATE`` transaction, waiting up to ``busy_timeout``). The schema version is SQLite's ``user_version``;
:data:`MIGRATIONS` upgrades an older file on open. Episodes are deduplicated by (scenario, seed, policy): a
second write of the same episode is skipped whole. Everything stored passes through
:mod:`testbed.archive.anonymise` first.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from envs.errors import InputError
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
)
SCHEMA_VERSION = len(MIGRATIONS)


@dataclass(frozen=True)
class ArchivedReport:
    """A report to archive with its origin (``warning``, ``collision``, ``baseline_collision``, ``safe``) and,
    for warnings, the alert built for it."""

    origin: str
    report: Report
    alert: dict | None = None


def episode_key(scenario_id: str, seed: int, policy: str, salt: str) -> str:
    """Dedup key of an episode: keyed hash of (scenario, seed, policy)."""
    return pseudonym(f"{scenario_id}\x1f{seed}\x1f{policy}", salt)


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
        self.salt = self.meta("salt")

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
    def add_episode(self, *, scenario_id: str, seed: int, policy: str, family: str | None, outcome: str,
                    reports: Sequence[ArchivedReport], identifiers: Sequence[str] = ()) -> bool:
        """Archive one episode and its reports in one transaction; False when it was already archived.

        :param identifiers: further raw ids (episode, actors) to scrub from free text
        """
        for r in reports:
            if r.origin not in ORIGINS:
                raise ValueError(f"unknown origin {r.origin!r}")
        idents = [scenario_id, *identifiers]
        key = episode_key(scenario_id, seed, policy, self.salt)
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            cur = self.conn.execute(
                "INSERT OR IGNORE INTO episodes (episode_key, scenario, family, policy, outcome) VALUES (?,?,?,?,?)",
                (key, pseudonym(scenario_id, self.salt), family, policy, outcome))
            if cur.rowcount == 0:
                self.conn.execute("ROLLBACK")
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
            episodes = src.conn.execute(
                "SELECT id, episode_key, scenario, family, policy, outcome FROM episodes ORDER BY id").fetchall()
            self.conn.execute("BEGIN IMMEDIATE")
            try:
                for src_id, *row in episodes:
                    cur = self.conn.execute("INSERT OR IGNORE INTO episodes (episode_key, scenario, family, policy,"
                                            " outcome) VALUES (?,?,?,?,?)", row)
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
        """Counts: episodes by outcome, reports by origin, and accident reports by collision type and severity."""

        def grouped(sql: str) -> dict:
            return {(k if k is not None else "unknown"): n for k, n in self.conn.execute(sql)}

        return {
            "schema_version": self.version,
            "episodes": self.conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0],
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
        from model.reports.importers import write_corpus

        reports = list(self.reports(origins))
        write_corpus(reports, path)
        return len(reports)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> "Archive":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

"""The SQLite accident archive: anonymised, deduplicated reports of every warning and collision of a run."""

from testbed.archive.db import SCHEMA_VERSION, Archive, ArchivedReport

__all__ = ["SCHEMA_VERSION", "Archive", "ArchivedReport"]

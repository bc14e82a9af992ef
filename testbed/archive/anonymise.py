"""Anonymisation of what goes into the accident archive (paper, post-step: "strict anonymization").

* identifiers (scenario, episode and actor ids) become keyed hashes (HMAC-SHA256 with the archive's salt);
* seeds are dropped from stored reports (the dedup key hashes them);
* positions are coarsened to a 10 m grid and times to 0.5 s;
* free text is scrubbed of every raw identifier the archive was told about.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import re
from collections.abc import Iterable

from model.reports.schema import Report

DEFAULT_SALT = "anticipation-testbed-archive"
SALT_ENV = "TESTBED_ARCHIVE_SALT"  # set it for deployments: the default salt only pseudonymises
POSITION_GRID_M = 10.0
TIME_GRID_S = 0.5


def archive_salt(explicit: str | None = None) -> str:
    """The salt for a new archive: explicit, else ``$TESTBED_ARCHIVE_SALT``, else the default."""
    return explicit or os.environ.get(SALT_ENV) or DEFAULT_SALT


def pseudonym(value: str, salt: str) -> str:
    """Keyed hash of an identifier: 16 hex digits, stable for one salt."""
    return hmac.new(salt.encode(), value.encode(), hashlib.sha256).hexdigest()[:16]


def coarsen(value: float, grid: float) -> float:
    """``value`` rounded to the nearest multiple of ``grid``."""
    return round(round(value / grid) * grid, 6)


def scrub(text: str, identifiers: Iterable[str], salt: str) -> str:
    """Replace every occurrence of each identifier in free text by its pseudonym (longest first)."""
    for ident in sorted({i for i in identifiers if i}, key=len, reverse=True):
        text = re.sub(re.escape(ident), pseudonym(ident, salt), text)
    return text


def anonymise_report(report: Report, salt: str, identifiers: Iterable[str] = ()) -> Report:
    """The report as archived: hashed scenario id, no seed, coarse position and time, scrubbed narrative."""
    idents = [*identifiers, *([report.scenario_id] if report.scenario_id else [])]
    return report.model_copy(update={
        "scenario_id": pseudonym(report.scenario_id, salt) if report.scenario_id else None,
        "seed": None,
        "time_s": coarsen(report.time_s, TIME_GRID_S) if report.time_s is not None else None,
        "location_m": tuple(coarsen(c, POSITION_GRID_M) for c in report.location_m) if report.location_m else None,
        "narrative": scrub(report.narrative, idents, salt),
    })


def anonymise_alert(alert: dict, salt: str, identifiers: Iterable[str] = ()) -> dict:
    """An alert dict as archived: agent ids hashed, free text scrubbed."""
    idents = list(identifiers)
    out = dict(alert)
    out["agents"] = [{**a, "actor_id": pseudonym(str(a["actor_id"]), salt)} for a in alert.get("agents", [])]
    idents += [str(a["actor_id"]) for a in alert.get("agents", [])]
    if isinstance(out.get("message"), str):
        out["message"] = scrub(out["message"], idents, salt)
    return out

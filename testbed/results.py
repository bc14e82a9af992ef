"""Run outputs on disk: ``results.json`` (schema in ``docs/results.md``), incremental progress, per-episode step
logs, and the baseline cache.

Crash safety: each finished episode is appended (and fsynced) to ``DIR/episodes.jsonl`` as soon as it is scored;
the final ``results.json`` is written atomically (temporary file + ``os.replace``), so a reader never sees a
half-written file. ``--resume`` reloads ``episodes.jsonl`` and skips the episodes it holds that finished without
an error (a torn last line from a kill is cut off first, so the next record starts on a line of its own); a fresh
run first deletes the outputs of the previous one. Baselines (the no-intervention runs) are cached as gzipped
JSON keyed by the scenario's simulation hash, the seed, the nominal driver and a hash of the simulator's source,
so changing any of them re-simulates.
"""

from __future__ import annotations

import csv
import dataclasses
import gzip
import hashlib
import io
import json
import math
import os
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import envs
from envs.errors import InputError
from envs.truth import Collision, StepTruth, VehicleState
from testbed.scoring import EpisodeResult, StepLog, outcome_of

SCHEMA_VERSION = 2
"""Version of ``results.json`` this code writes (2: every episode holds its ``outcome``)."""
READABLE_SCHEMA_VERSIONS = (1, 2)
"""Versions :func:`load_results` reads (a version-1 episode gets its ``outcome`` derived on load)."""
BASELINE_CACHE_FORMAT = 1
"""Version of the baseline cache's records (part of every cache key; independent of the results schema)."""
_UMASK = os.umask(0)
os.umask(_UMASK)
PROGRESS_FILE = "episodes.jsonl"
RUN_FILE = "run.json"
OUTPUT_FILES = ("results.json", "junit.xml", "report.html")  # a fresh run deletes these of the previous run
EPISODE_FILES = ("*.csv.gz", "*.mp4")  # ... and these under episodes/


def json_safe(value: Any) -> Any:
    """``value`` with non-finite floats replaced by None (JSON has no inf/NaN) and tuples as lists."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def dumps(doc: Any) -> str:
    """Canonical JSON text (sorted keys off: field order is part of readability; ``allow_nan`` off)."""
    return json.dumps(json_safe(doc), indent=2, allow_nan=False) + "\n"


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the new one, never a torn one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the file the permissions open() would
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def file_stem(episode_id: str) -> str:
    """File-name-safe form of an episode id."""
    return "".join(c if c.isalnum() or c in "._-+~@" else "_" for c in episode_id)


class RunDir:
    """The output folder of one ``testbed run``.

    :param out: the folder
    :param run: the run's identity (suites, policy, anticipator, driver, seed, digests of the files they name);
        ``--resume`` requires it unchanged
    :param resume: keep and reuse finished episodes instead of starting over; needs the ``run.json`` of an
        interrupted run (:class:`InputError` otherwise)
    """

    def __init__(self, out: Path, run: Mapping[str, Any], resume: bool) -> None:
        self.out = Path(out)
        self.run = dict(run)
        self.progress = self.out / PROGRESS_FILE
        run_file = self.out / RUN_FILE
        if resume:
            self.require_resumable(self.out)
            before = json.loads(run_file.read_text())
            changed = [k for k in self.run if before.get(k) != json_safe(self.run[k])]
            if changed:
                raise InputError(
                    f"cannot resume: {', '.join(changed)} differ from the interrupted run "
                    f"({', '.join(f'{k}={before.get(k)!r}' for k in changed)})",
                    file=str(run_file), field="--resume",
                )
            self._trim_torn_tail()
        else:
            self._clear_previous()
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "episodes").mkdir(exist_ok=True)
        atomic_write(run_file, dumps(self.run).encode())

    @staticmethod
    def require_resumable(out: Path) -> None:
        """Raise :class:`InputError` unless ``out`` holds the ``run.json`` of a run to resume (checked before
        anything is written there)."""
        if not (Path(out) / RUN_FILE).is_file():
            raise InputError(f"cannot resume: no {RUN_FILE} in this folder, so no interrupted run to continue "
                             "(run without --resume to start one)", file=str(out), field="--resume")

    def _clear_previous(self) -> None:
        """Delete what a previous run left here (progress, results, JUnit, report, step logs and clips), so that
        nothing stale sits beside the new ``run.json``; anything else in the folder (the archive) stays."""
        for name in (PROGRESS_FILE, *OUTPUT_FILES):
            (self.out / name).unlink(missing_ok=True)
        for pattern in EPISODE_FILES:
            for path in (self.out / "episodes").glob(pattern):
                path.unlink(missing_ok=True)

    def _trim_torn_tail(self) -> None:
        """Cut a torn last line (a write killed mid-record) off the progress file, durably."""
        if not self.progress.exists():
            return
        data = self.progress.read_bytes()
        keep = data.rfind(b"\n") + 1
        if keep < len(data):
            with open(self.progress, "r+b") as fh:
                fh.truncate(keep)
                fh.flush()
                os.fsync(fh.fileno())

    def finished(self) -> dict[str, EpisodeResult]:
        """Episodes recorded so far (episode id → its last record, errored ones included)."""
        done: dict[str, EpisodeResult] = {}
        if not self.progress.exists():
            return done
        for line in self.progress.read_text().splitlines():
            try:
                result = json.loads(line)
            except json.JSONDecodeError:
                continue  # a write cut short (resume has cut it off already); that episode runs again
            done[result["episode_id"]] = result
        return done

    def append(self, result: Mapping[str, Any]) -> None:
        """Record one finished episode durably."""
        line = json.dumps(json_safe(result), allow_nan=False) + "\n"
        with open(self.progress, "a") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())

    def episode_csv(self, episode_id: str) -> Path:
        return self.out / "episodes" / f"{file_stem(episode_id)}.csv.gz"

    def write_results(self, doc: Mapping[str, Any]) -> Path:
        path = self.out / "results.json"
        atomic_write(path, dumps(doc).encode())
        return path


def upgrade_episode(entry: Mapping[str, Any]) -> EpisodeResult:
    """An episode entry of any readable schema as the current one: a version-1 entry gets its ``outcome``
    (:func:`testbed.scoring.outcome_of`)."""
    if "outcome" not in entry:
        entry = {**entry, "outcome": outcome_of(entry)}
    return entry  # type: ignore[return-value]  # a JSON object with the entry's keys


def load_results(path: Path) -> dict:
    """Read a ``results.json`` of a readable schema version (:data:`READABLE_SCHEMA_VERSIONS`), its episodes
    brought up to the current one (:func:`upgrade_episode`); a missing file or another version is an
    :class:`InputError`."""
    path = Path(path)
    if path.is_dir():
        path = path / "results.json"
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError("no such file", file=str(path)) from None
    except json.JSONDecodeError as err:
        raise InputError(f"not valid JSON ({err.msg} at line {err.lineno})", file=str(path)) from None
    if not isinstance(doc, dict) or doc.get("schema_version") not in READABLE_SCHEMA_VERSIONS:
        got = doc.get("schema_version") if isinstance(doc, dict) else None
        want = " or ".join(str(v) for v in READABLE_SCHEMA_VERSIONS)
        raise InputError(f"expected schema_version {want} (got {got!r})", file=str(path), field="schema_version")
    doc["episodes"] = [upgrade_episode(e) for e in doc.get("episodes") or []]
    return doc


# ------------------------------------------------------------------------------------------- step logs (CSV)

CSV_COLUMNS = (
    "run", "step", "time_s", "ego_x_m", "ego_speed_ms", "ego_accel_ms2", "lead_id", "lead_speed_ms", "gap_m",
    "ttc_s", "probability", "warning", "brake_demand_ms2", "brake_decel_ms2", "driver_decel_ms2", "collided", "alert",
)


def _csv_rows(run: str, log: StepLog) -> Iterable[list]:
    alerts = {a["step"]: a for a in log.alerts}
    for i, t in enumerate(log.truths):
        lead = t.lead
        alert = alerts.get(t.step)
        yield [
            run, t.step, repr(t.time_s), repr(t.ego.x_m), repr(t.ego.speed_ms), repr(t.ego.accel_ms2),
            t.lead_id or "", repr(lead.speed_ms) if lead else "", repr(t.gap_m), repr(t.ttc_s),
            repr(log.probability[i]), int(log.warning[i]), repr(log.brake_demand_ms2[i]), repr(t.brake_decel_ms2),
            repr(t.driver_decel_ms2), int(t.collided), json.dumps(alert["alert"], sort_keys=True) if alert else "",
        ]


def episode_csv_bytes(baseline: StepLog, intervention: StepLog) -> bytes:
    """The gzipped ``episodes/<id>.csv.gz``: one row per decision step of both runs (``run`` = baseline |
    intervention). Byte-identical for identical logs (gzip header time fixed at 0)."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for run, log in (("baseline", baseline), ("intervention", intervention)):
        writer.writerows(_csv_rows(run, log))
    buf = io.BytesIO()
    with gzip.GzipFile(fileobj=buf, mode="wb", mtime=0, filename="") as gz:
        gz.write(text.getvalue().encode())
    return buf.getvalue()


def write_episode_csv(path: Path, baseline: StepLog, intervention: StepLog) -> None:
    """Write :func:`episode_csv_bytes` to ``path`` atomically."""
    atomic_write(path, episode_csv_bytes(baseline, intervention))


def read_episode_csv(path: Path) -> list[dict[str, str]]:
    """Rows of an episode CSV as dicts of strings."""
    with gzip.open(path, "rt") as fh:
        return list(csv.DictReader(fh))


# ------------------------------------------------------------------------------------------- baseline cache


def truth_to_dict(truth: StepTruth) -> dict:
    """A step's truth as plain JSON-able data (the baseline cache's record)."""
    return dataclasses.asdict(truth)


def _vehicle(d: Mapping[str, Any]) -> VehicleState:
    return VehicleState(**{**d, "lane_index": tuple(d["lane_index"]), "color_rgb": tuple(d["color_rgb"])})


def truth_from_dict(d: Mapping[str, Any]) -> StepTruth:
    """The inverse of :func:`truth_to_dict`."""
    collision = d["collision"]
    return StepTruth(**{
        **d,
        "ego": _vehicle(d["ego"]),
        "actors": tuple(_vehicle(a) for a in d["actors"]),
        "collision": Collision(**collision) if collision else None,
    })


def _source_hash(package_dir: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        digest.update(path.relative_to(package_dir).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


class BaselineCache:
    """No-intervention runs on disk, keyed by what determines them.

    :param root: cache folder (created on first write)
    """

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self._sim_hash = _source_hash(Path(envs.__file__).parent)

    def key(self, simulation_hash: str, seed: int, driver: str | None) -> str:
        """Cache key of the baseline of a scenario (by :meth:`~envs.scenario.Scenario.simulation_hash`) at a seed
        with a nominal driver spec."""
        text = json.dumps([BASELINE_CACHE_FORMAT, simulation_hash, seed, driver, self._sim_hash])
        return hashlib.sha256(text.encode()).hexdigest()[:32]

    def get(self, key: str) -> list[StepTruth] | None:
        path = self.root / f"{key}.json.gz"
        try:
            with gzip.open(path, "rt") as fh:
                return [truth_from_dict(d) for d in json.load(fh)]
        except (FileNotFoundError, EOFError, OSError, json.JSONDecodeError):
            return None

    def put(self, key: str, truths: Iterable[StepTruth]) -> None:
        text = json.dumps([truth_to_dict(t) for t in truths])  # inf survives as Infinity: a private format
        buf = io.BytesIO()
        with gzip.GzipFile(fileobj=buf, mode="wb", mtime=0, filename="") as gz:
            gz.write(text.encode())
        atomic_write(self.root / f"{key}.json.gz", buf.getvalue())

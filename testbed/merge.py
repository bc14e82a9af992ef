"""``testbed merge OUT1 OUT2 ... --out OUT``: shard outputs (``testbed run --shard I/N``) joined into one run.

The merged folder holds what the unsharded run would have written: ``results.json`` (episodes in plan order, the
summary recomputed over all of them, NHTSA FCW verdicts across the shards' trials), ``run.json`` (the plan's
identity without the shard), ``episodes.jsonl``, the step logs and clips, ``junit.xml``, ``report.html`` and
``archive.sqlite`` (the shards' archives copied in, deduplicated).

Refused with an :class:`InputError` (one line, exit 2), before anything is written:

* a folder that is not a finished sharded run (no ``run.json``, no ``results.json``, no ``shard`` section);
* shards of different plans: any field of ``run.json`` other than the shard differs (suite scenario hashes,
  policy / anticipator / driver specs, seed, alert backend, the checkpoints' sha256), or the plan digest, size or
  shard count; archives with different salts, or an archive in some shards only;
* overlapping shards (an index twice, or one episode in two shards) and missing ones.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from envs.errors import InputError
from testbed.results import PROGRESS_FILE, RUN_FILE, RunDir, atomic_write, dumps, load_results
from testbed.scoring import summarize
from testbed.shards import plan_digest

ARCHIVE_FILE = "archive.sqlite"


def _load_shard(folder: Path) -> tuple[dict, dict]:
    """A shard folder's ``run.json`` and ``results.json`` (with its ``shard`` section), or :class:`InputError`."""
    run_file = folder / RUN_FILE
    if not run_file.is_file():
        raise InputError(f"no {RUN_FILE}: not the output folder of a testbed run", file=str(folder))
    doc = load_results(folder / "results.json")
    if not isinstance(doc.get("shard"), dict):
        raise InputError("not a sharded run (no shard section: run with --shard I/N)",
                         file=str(folder / "results.json"), field="shard")
    return json.loads(run_file.read_text()), doc


def _check_same_plan(folders: Sequence[Path], runs: Sequence[dict], docs: Sequence[dict]) -> None:
    """Every shard has the first one's identity (but the shard), plan digest, size and count."""
    first = {k: v for k, v in runs[0].items() if k != "shard"}
    for folder, run, doc in zip(folders[1:], runs[1:], docs[1:]):
        this = {k: v for k, v in run.items() if k != "shard"}
        for key in dict.fromkeys([*first, *this]):
            if first.get(key) != this.get(key):
                raise InputError(f"a shard of a different plan: {key} differs from {folders[0]}'s",
                                 file=str(folder / RUN_FILE), field=key)
        for key in ("count", "planned", "plan_sha256"):
            if doc["shard"][key] != docs[0]["shard"][key]:
                raise InputError(f"a shard of a different plan: shard.{key} is {doc['shard'][key]!r}, "
                                 f"{folders[0]}'s {docs[0]['shard'][key]!r}", file=str(folder / "results.json"),
                                 field=f"shard.{key}")


def _check_complete(folders: Sequence[Path], docs: Sequence[dict]) -> list[int]:
    """Each index 1..N exactly once and every planned position exactly once; returns the positions in order of
    the merged episodes (the concatenated shards)."""
    count = docs[0]["shard"]["count"]
    seen: dict[int, Path] = {}
    for folder, doc in zip(folders, docs):
        index = doc["shard"]["index"]
        if index in seen:
            raise InputError(f"overlapping shards: shard {index}/{count} is also {seen[index]}", file=str(folder),
                             field="shard")
        seen[index] = folder
    missing = [i for i in range(1, count + 1) if i not in seen]
    if missing:
        raise InputError(f"missing shard{'s' if len(missing) > 1 else ''} "
                         + ", ".join(f"{i}/{count}" for i in missing), file="testbed merge", field="shards")
    owner: dict[int, Path] = {}
    positions: list[int] = []
    for folder, doc in zip(folders, docs):
        if len(doc["shard"]["positions"]) != len(doc["episodes"]):
            raise InputError("shard.positions and episodes differ in length (an unfinished run?)",
                             file=str(folder / "results.json"), field="shard.positions")
        for position in doc["shard"]["positions"]:
            if position in owner:
                raise InputError(f"overlapping shards: plan position {position} is also in {owner[position]}",
                                 file=str(folder), field="shard.positions")
            owner[position] = folder
            positions.append(position)
    planned = docs[0]["shard"]["planned"]
    if sorted(positions) != list(range(planned)):
        raise InputError(f"the shards hold {len(positions)} of the plan's {planned} episodes", file="testbed merge",
                         field="shards")
    return positions


def _check_archives(folders: Sequence[Path]) -> list[Path]:
    """The shards' archives: in all shards or in none, all with one salt."""
    from testbed.archive import Archive  # opens SQLite: only when merging

    paths = [folder / ARCHIVE_FILE for folder in folders]
    present = [p.is_file() for p in paths]
    if any(present) and not all(present):
        lacking = folders[present.index(False)]
        raise InputError(f"no {ARCHIVE_FILE} here, while other shards have one (archive all or none)",
                         file=str(lacking))
    if not any(present):
        return []
    salts = []
    for path in paths:
        with Archive(path) as archive:
            salts.append(archive.salt)
    for path, salt in zip(paths[1:], salts[1:]):
        if salt != salts[0]:
            raise InputError(f"archive salt differs from {paths[0]}'s (shards must share TESTBED_ARCHIVE_SALT)",
                             file=str(path), field="salt")
    return paths


def merge_runs(shard_folders: Sequence[str | Path], out: str | Path, *, report: bool = True, workers: int = 1,
               progress: Callable[[], None] | None = None) -> dict[str, Any]:
    """Merge shard folders into ``out`` (see the module docstring); returns the merged results document.

    :param report: write ``report.html``
    :param workers: processes drawing the report's figures
    :param progress: called once per report figure
    """
    from testbed.archive import Archive
    from testbed.junit import write_junit
    from testbed.report import build_report

    folders = [Path(f) for f in shard_folders]
    out = Path(out)
    if not folders:
        raise InputError("give the shard folders to merge", file="testbed merge", field="OUT")
    if any(f.resolve() == out.resolve() for f in folders):
        raise InputError("--out must not be one of the shard folders", file=str(out), field="--out")
    loaded = [_load_shard(f) for f in folders]
    runs, docs = [r for r, _ in loaded], [d for _, d in loaded]
    _check_same_plan(folders, runs, docs)
    positions = _check_complete(folders, docs)
    archives = _check_archives(folders)

    by_position = {p: e for doc in docs for p, e in zip(doc["shard"]["positions"], doc["episodes"])}
    episodes = [by_position[p] for p in range(len(positions))]
    if plan_digest([e["episode_id"] for e in episodes]) != docs[0]["shard"]["plan_sha256"]:
        raise InputError("the merged episodes are not the plan's (episode ids do not match its digest)",
                         file="testbed merge", field="shard.plan_sha256")
    expects = {(s, i): {"nhtsa_fcw": fcw} for s, i, fcw in docs[0]["shard"]["nhtsa_fcw_expects"]}
    doc = {k: v for k, v in docs[0].items() if k != "shard"}
    doc.update({"created": max(d["created"] for d in docs), "episodes": episodes,
                "summary": summarize(episodes, expects)})

    identity = {k: v for k, v in runs[0].items() if k != "shard"}
    run_dir = RunDir(out, identity, resume=False)  # clears a previous run's outputs there, writes run.json
    for folder in folders:
        for path in sorted((folder / "episodes").glob("*")):
            if path.is_file():
                shutil.copyfile(path, run_dir.out / "episodes" / path.name)
    atomic_write(out / PROGRESS_FILE, "".join(json.dumps(e, allow_nan=False) + "\n" for e in episodes).encode())
    if archives:
        with Archive(archives[0]) as first:
            salt = first.salt
        (out / ARCHIVE_FILE).unlink(missing_ok=True)
        with Archive(out / ARCHIVE_FILE, salt=salt) as merged:
            for path in archives:
                merged.merge_from(path)
    atomic_write(out / "results.json", dumps(doc).encode())
    write_junit(doc, out / "junit.xml")
    if report:
        build_report(out, progress=progress, workers=workers)
    return doc

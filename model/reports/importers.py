"""Reading and writing report corpora.

A corpus is a JSON-lines file, one :class:`Report` per line (what ``testbed reports import`` writes and the
archive exports). Three foreign formats are imported:

* the paper's ``accident.json`` / ``non_accident.json``: a JSON list of narratives (strings, or objects holding
  one text field); the class comes from the file name or from ``kind``;
* DMV-style records (OL 316 fields) as a JSON list of objects or a CSV file with one row per collision. Column
  names and values may use the form's wording (``"Type of Collision": "Rear End"``); columns the form does not
  define (manufacturer, addresses, dates, ...) are ignored, so no identifiers are carried over.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from envs.errors import InputError
from model.reports.schema import (
    CollisionType,
    DamageArea,
    Lighting,
    Movement,
    OtherFactor,
    Party,
    PartyKind,
    Report,
    RoadwayCondition,
    RoadwaySurface,
    Severity,
    Weather,
    _key,
    parse_value,
)

# Normalised column name → report field.
_COLUMNS: dict[str, str] = {
    "weather": "weather",
    "lighting": "lighting",
    "roadway_surface": "roadway_surface",
    "roadway": "roadway_surface",
    "surface": "roadway_surface",
    "roadway_conditions": "roadway_conditions",
    "road_conditions": "roadway_conditions",
    "movement_preceding_collision": "movements",
    "movement": "movements",
    "movements": "movements",
    "type_of_collision": "collision_type",
    "collision_type": "collision_type",
    "damage_area": "damage_areas",
    "damaged_area": "damage_areas",
    "damage_areas": "damage_areas",
    "severity": "severity",
    "damage_severity": "severity",
    "damage": "severity",
    "other_associated_factors": "other_factors",
    "other_factors": "other_factors",
    "narrative": "narrative",
    "description": "narrative",
    "accident_description": "narrative",
    "kinds": "party_kinds",  # "Party Kinds", "Vehicle Kinds" (prefix stripped)
    "types": "party_kinds",
}
_PARTY_SUFFIX = ("_1", "_2", "_3")  # "Movement Preceding Collision (Vehicle 2)" → movement..._2
_TEXT_KEYS = ("narrative", "text", "report", "description", "ADDRESS_2.1.0.1")


def _split(value: object) -> list[str]:
    if value is None:
        return []
    if isinstance(value, (list, tuple)):
        return [str(v) for v in value if str(v).strip()]
    return [part.strip() for part in str(value).replace(";", ",").replace("|", ",").split(",") if part.strip()]


def report_from_record(record: dict, *, file: str | None = None, index: int = 0) -> Report:
    """One DMV-style record (OL 316 fields, form wording or codes) → accident report.

    :raises InputError: on an unknown value, naming ``records[index].<column>``
    """
    fields: dict[str, object] = {}
    per_party: dict[str, dict[int, str]] = {"movements": {}, "damage_areas": {}, "party_kinds": {}}
    for column, value in record.items():
        key = _key(str(column)).replace("vehicle_", "").replace("party_", "")
        party = None
        for n, suffix in enumerate(_PARTY_SUFFIX):
            if key.endswith(suffix):
                key, party = key[: -len(suffix)], n
        target = _COLUMNS.get(key)
        if target is None or value is None or str(value).strip() == "":
            continue
        where = f"records[{index}].{column}"
        if target in per_party:
            vocab = {"movements": Movement, "damage_areas": DamageArea, "party_kinds": PartyKind}[target]
            items = [str(value)] if party is not None else _split(value)
            for offset, item in enumerate(items):
                slot = party if party is not None else offset
                per_party[target][slot] = parse_value(item, vocab, file=file, field=where)
        elif target == "roadway_conditions":
            fields[target] = tuple(parse_value(v, RoadwayCondition, file=file, field=where) for v in _split(value))
        elif target == "other_factors":
            fields[target] = tuple(parse_value(v, OtherFactor, file=file, field=where) for v in _split(value))
        elif target == "narrative":
            fields[target] = str(value).strip()
        else:
            vocab = {"weather": Weather, "lighting": Lighting, "roadway_surface": RoadwaySurface,
                     "collision_type": CollisionType, "severity": Severity}[target]
            fields[target] = parse_value(str(value), vocab, file=file, field=where)
    n_parties = max((max(d) + 1 for d in per_party.values() if d), default=0)
    fields["parties"] = tuple(
        Party(kind=per_party["party_kinds"].get(i, "car"), movement=per_party["movements"].get(i),
              damage_area=per_party["damage_areas"].get(i))
        for i in range(n_parties)
    )
    return Report(kind="accident", source="dmv", **fields)


def read_dmv_records(path: str | Path) -> list[Report]:
    """DMV-style records from a ``.csv`` file or a ``.json`` list of objects."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    else:
        rows = _load_json(path)
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise InputError("expected a JSON list of records (objects)", file=str(path))
    return [report_from_record(row, file=str(path), index=i) for i, row in enumerate(rows)]


def read_paper_json(path: str | Path, kind: str | None = None) -> list[Report]:
    """The paper's ``accident.json`` / ``non_accident.json``: a list of narratives → narrative-only reports.

    :param kind: ``accident`` or ``non_accident``; default from the file name (``non`` in it → non-accident)
    """
    path = Path(path)
    if kind is None:
        kind = "non_accident" if "non" in path.stem.lower() else "accident"
    items = _load_json(path)
    if isinstance(items, dict):  # {"reports": [...]} or a similar single-key wrapper
        lists = [v for v in items.values() if isinstance(v, list)]
        if len(lists) != 1:
            raise InputError("expected a JSON list of narratives", file=str(path))
        items = lists[0]
    if not isinstance(items, list):
        raise InputError("expected a JSON list of narratives", file=str(path))
    reports = []
    for i, item in enumerate(items):
        text = _text_of(item)
        if text is None:
            raise InputError("a narrative must be a string or an object with a text field "
                             f"({', '.join(_TEXT_KEYS)})", file=str(path), field=f"[{i}]")
        if text:
            reports.append(Report(kind=kind, source="paper", narrative=text))
    return reports


def _text_of(item: object) -> str | None:
    if isinstance(item, str):
        return item.strip()
    if isinstance(item, dict):
        for key in _TEXT_KEYS:
            if isinstance(item.get(key), str):
                return item[key].strip()
        strings = [v for v in item.values() if isinstance(v, str)]
        if len(strings) == 1:
            return strings[0].strip()
    return None


def _load_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("no such file", file=str(path)) from None
    except json.JSONDecodeError as err:
        raise InputError(f"invalid JSON: {err.msg} (line {err.lineno})", file=str(path)) from None


def read_corpus_file(path: str | Path) -> list[Report]:
    """Any supported file: ``.jsonl`` corpus, ``.csv`` DMV records, or ``.json`` (a report list, DMV records or the
    paper's narrative list, told apart by content)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file", file=str(path))
    suffix = path.suffix.lower()
    if suffix == ".jsonl":
        reports = []
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            if line.strip():
                reports.append(Report.from_json(line, file=str(path), field=f"line {n}"))
        return reports
    if suffix == ".csv":
        return read_dmv_records(path)
    if suffix == ".json":
        data = _load_json(path)
        if isinstance(data, list) and data and all(isinstance(d, dict) for d in data):
            if all("kind" in d for d in data):
                return [Report.from_dict(d, file=str(path), field=f"[{i}]") for i, d in enumerate(data)]
            if any(_COLUMNS.get(_key(k)) not in (None, "narrative") for d in data for k in d):
                return read_dmv_records(path)
        return read_paper_json(path)
    raise InputError("unsupported corpus file (expected .jsonl, .json or .csv)", file=str(path))


def read_corpus(paths: Iterable[str | Path]) -> list[Report]:
    """All reports of the given files and folders (a folder: its ``.jsonl``, ``.json`` and ``.csv`` files, sorted)."""
    reports: list[Report] = []
    for p in paths:
        p = Path(p)
        if p.is_dir():
            files = sorted(f for f in p.iterdir() if f.suffix.lower() in (".jsonl", ".json", ".csv"))
            if not files:
                raise InputError("folder holds no .jsonl, .json or .csv corpus files", file=str(p))
            for f in files:
                reports.extend(read_corpus_file(f))
        else:
            reports.extend(read_corpus_file(p))
    return reports


def write_corpus(reports: Sequence[Report], path: str | Path) -> None:
    """Write a JSON-lines corpus (one report per line, fixed key order)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(r.to_json() + "\n" for r in reports), encoding="utf-8")

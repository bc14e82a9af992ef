"""The knowledge commands end to end: reports import/stats, textbank build (real MiniLM), alerts rules, archive."""

from __future__ import annotations

import json

import numpy as np
import torch
from know_support import episode, follow_safely, rear_end

from model.reports import accident_report, non_accident_report
from model.textbank import TextBank
from testbed.archive import Archive, ArchivedReport
from testbed.cli import main

DMV_CSV = (
    "Weather,Lighting,Roadway Surface,Type of Collision,Damage Area,Severity,Movement Preceding Collision\n"
    "Clear,Daylight,Dry,Rear End,Rear Bumper,Minor,Stopped\n"
    "Clear,Daylight,Dry,Rear End,Rear Bumper,Moderate,Stopped\n"
    "Raining,Dusk-Dawn,Wet,Broadside,Front Driver Side,Major,Proceeding Straight\n"
)


def _archive(path, seeds=(1, 2)):
    with Archive(path) as archive:
        for seed in seeds:
            ep = episode(seed=seed)
            archive.add_episode(suite="s", scenario_id=ep.scenario_id, seed=seed, policy="warning-aeb",
                                scenario_hash="0123456789abcdef", models={}, family="ccrs", outcome="avoided", reports=[
                                    ArchivedReport("baseline_collision",
                                                   accident_report(rear_end(v_ms=10.0 + seed), ep)),
                                    ArchivedReport("safe", non_accident_report(follow_safely(), ep))])


def test_reports_import_and_stats(tmp_path, capsys):
    (tmp_path / "dmv.csv").write_text(DMV_CSV)
    (tmp_path / "non_accident.json").write_text(json.dumps(["The car kept a safe gap."]))
    assert main(["reports", "import", str(tmp_path / "dmv.csv"), str(tmp_path / "non_accident.json"),
                 "--out", str(tmp_path / "c.jsonl")]) == 0
    assert main(["reports", "stats", str(tmp_path / "c.jsonl"), "--json", str(tmp_path / "t.json")]) == 0
    out = capsys.readouterr().out
    assert "3 accident reports, 1 not counted" in out and "Rear Bumper" in out and "66.67%" not in out
    doc = json.loads((tmp_path / "t.json").read_text())
    weather = {r["value"]: r for r in doc["factors"]["Weather"]}
    assert weather["clear"]["counts"] == {"none": 0, "minor": 1, "moderate": 1, "major": 0}
    assert weather["clear"]["percent"]["minor"] == 50.0 and weather["raining"]["total"] == 1


def test_input_errors_exit_2_with_one_line(tmp_path, capsys):
    assert main(["reports", "stats", str(tmp_path / "missing.jsonl")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: {tmp_path / 'missing.jsonl'}: no such file"
    bad = tmp_path / "rules.yaml"
    bad.write_text("rules: []\n")
    assert main(["alerts", "rules", "--rules", str(bad)]) == 2
    assert capsys.readouterr().err.strip() == f"error: {bad}: rules: must be a mapping with a non-empty 'rules' list"
    assert main(["archive", "stats", str(tmp_path / "none.sqlite")]) == 2


def test_archive_stats_export_merge(tmp_path, capsys):
    _archive(tmp_path / "a.sqlite", (1, 2))
    _archive(tmp_path / "b.sqlite", (2, 3))
    assert main(["archive", "merge", str(tmp_path / "m.sqlite"), str(tmp_path / "a.sqlite"),
                 str(tmp_path / "b.sqlite")]) == 0
    rows = [line.split("│")[-3:-1] for line in capsys.readouterr().out.splitlines() if line.count("│") == 4]
    assert [[cell.strip() for cell in row] for row in rows] == [["2", "0"], ["1", "1"]]  # added, duplicates
    assert main(["archive", "stats", str(tmp_path / "m.sqlite"), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["episodes"] == 3 and stats["origins"] == {"baseline_collision": 3, "safe": 3}
    assert main(["archive", "export", str(tmp_path / "m.sqlite"), "--origin", "safe",
                 "--out", str(tmp_path / "safe.jsonl")]) == 0
    lines = (tmp_path / "safe.jsonl").read_text().splitlines()
    assert len(lines) == 3 and all(json.loads(x)["kind"] == "non_accident" for x in lines)
    assert main(["archive", "export", str(tmp_path / "m.sqlite"), "--origin", "bogus", "--out", "x"]) == 2


def test_textbank_build_from_corpus_and_archive(tmp_path, capsys):
    torch.set_num_threads(1)  # real MiniLM weights on a shared CPU
    narratives = {",Minor,": ",The AV was rear-ended while stopped.,", ",Moderate,": ",A car hit the stopped AV.,",
                  ",Major,": ",A crossing car broadsided the AV.,"}
    csv_text = DMV_CSV.replace("Severity", "Narrative")
    for severity, text in narratives.items():
        csv_text = csv_text.replace(severity, text)
    (tmp_path / "dmv.csv").write_text(csv_text)
    _archive(tmp_path / "a.sqlite", (1,))
    cache = tmp_path / "cache"
    argv = ["textbank", "build", str(tmp_path / "dmv.csv"), "--from-archive", str(tmp_path / "a.sqlite"),
            "--per-type", "--cache-dir", str(cache), "--out", str(tmp_path / "bank.npz")]
    assert main(argv) == 0
    bank = TextBank.load(tmp_path / "bank.npz")
    assert bank.class_names == ("non_accident", "accident", "accident:rear_end", "accident:broadside")
    assert bank.embeddings.shape == (4, 384) and bank.encoder == "minilm"
    assert len(list(cache.iterdir())) == 1
    assert main(argv[:-1] + [str(tmp_path / "again.npz")]) == 0  # cache hit: same content hash, same rows
    again = TextBank.load(tmp_path / "again.npz")
    assert again.content_hash == bank.content_hash and np.array_equal(again.embeddings, bank.embeddings)
    assert main(["textbank", "build", "--out", str(tmp_path / "x.npz")]) == 2

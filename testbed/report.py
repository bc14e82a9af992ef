"""``report.html``: one self-contained page (plots as inline SVG, clips as base64 MP4) per run.

Built only from the run folder (``results.json`` and ``episodes/<id>.csv.gz``), so it can be rebuilt later.
Contents: the verdict, summary tables per suite and family, the NHTSA FCW verdicts, an episode table, and per
episode the speed, gap, TTC and probability over time, baseline (grey, dashed) beside intervention (blue), with
the first warning (orange), brake onset (red) and contact (black cross) marked, and the episode's alerts
(urgency, message, recommendations, legality check).

Plots: by default only the episodes that failed (an unmet expectation or an error) are drawn; the passing ones
are summarised in the episode table and a collapsed section each (alerts included), and ``plots="all"``
(``testbed run --plots all``) draws them too. Wide tables scroll sideways inside their own box instead of running
off the page's right edge.

Speed: the figures are inline SVG (:mod:`testbed.figures`, about a millisecond each; the browser draws them), the
key is drawn once per report, and a passing episode's collapsed section is laid out only when opened.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from envs.errors import InputError
from testbed.figures import TTC_PLOT_MAX_S, episode_svg, key_svg
from testbed.pool import Executor, run_pool
from testbed.results import atomic_write, file_stem, load_results, read_episode_csv
from testbed.scoring import outcome_label

MAX_EMBEDDED_VIDEO_BYTES = 8 * 2**20
PLOTS = ("failing", "all")
"""Which episodes get their figure: ``failing`` (unmet expectations and errors; the default) or ``all``."""
POOL_MIN_EPISODES = 400
"""Fewer episodes are drawn in-process: a spawned worker needs about a second to start, hundreds of figures' worth."""

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:1.5em auto;max-width:1200px;color:#222}
h1{font-size:1.5em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.8em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}th,td{border:1px solid #ddd;padding:.25em .5em;text-align:right}
th{background:#f3f3f3}td.l,th.l{text-align:left}tr.fail td{background:#fdecea}tr.error td{background:#fff4d6}
.pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}.muted{color:#777}
.band{display:inline-block;width:.9em;height:.9em;border-radius:2px;vertical-align:middle;margin-right:.3em}
section.ep,details.ep{border-top:1px solid #eee;padding-top:.6em}img{max-width:100%;height:auto}
table.alerts td{vertical-align:top;max-width:32em}
div.wide{overflow-x:auto;max-width:100%}div.plot svg.fig{max-width:100%;height:auto}svg.key{max-width:100%}
details.ep summary{cursor:pointer;font-weight:600;margin:.3em 0}
section.ep{content-visibility:auto;contain-intrinsic-size:auto 560px}
"""
_URGENCY_COLOURS = {"low": "#2e7d32", "medium": "#f9a825", "high": "#ef6c00", "critical": "#c62828"}
_BAND_COLOURS = {"green": "#2e7d32", "yellow": "#f9d71c", "orange": "#f57c00", "brown": "#795548", "red": "#c62828"}


def _f(value: Any, digits: int = 2, unit: str = "") -> str:
    if value is None:
        return '<span class="muted">–</span>'
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}{unit}"
    return html.escape(str(value)) + unit


def _pct(value: float | None) -> str:
    return _f(None) if value is None else f"{100 * value:.0f}%"


def _table(headers: list[str], rows: list[list[str]], row_classes: list[str] | None = None) -> str:
    head = "".join(f'<th class="{"l" if i == 0 else ""}">{h}</th>' for i, h in enumerate(headers))
    body = []
    for r, row in enumerate(rows):
        cls = f' class="{row_classes[r]}"' if row_classes and row_classes[r] else ""
        body.append(f"<tr{cls}>" + "".join(f'<td class="{"l" if i < 2 else ""}">{c}</td>' for i, c in enumerate(row)) + "</tr>")
    return f"<div class='wide'><table><tr>{head}</tr>{''.join(body)}</table></div>"  # scrolls sideways when too wide


def _summary_rows(summary: Mapping[str, Any]) -> list[list[str]]:
    rows = []

    def row(name: str, group: str, s: Mapping[str, Any]) -> list[str]:
        lead = s["warning_lead_s"]
        return [
            name, group, str(s["episodes"]), str(s["passed"]), str(s["failed"]), str(s["errors"]),
            str(s["baseline_collisions"]), str(s["avoided"]), _pct(s["avoidance_rate"]),
            f"{s['false_warnings']}/{s['baseline_safe']}", _pct(s["false_warning_rate"]), str(s["false_activations"]),
            _f(lead["mean"]), _f(lead["median"]), _f(lead["p10"]), _f(s["impact_speed_reduction_ms"]["mean"]),
            f"{s['ncap_points']['sum']:.2f}/{s['ncap_points']['max']:.0f}", _f(s["neuroncap_score"]),
        ]

    rows.append(row("all", "", summary["overall"]))
    for suite, s in summary["suites"].items():
        rows.append(row(html.escape(suite), "<b>suite</b>", s))
        for family, fs in s["families"].items():
            rows.append(row("", html.escape(family), fs))
    return rows


SUMMARY_HEADERS = [
    "suite", "family", "episodes", "passed", "failed", "errors", "baseline collisions", "avoided", "avoidance",
    "false warnings", "FW rate", "false activations ≥0.25 g", "lead mean [s]", "lead median [s]", "lead p10 [s]",
    "Δv impact mean [m/s]", "NCAP points", "NeuroNCAP",
]


def episode_figure(out: Path, episode: Mapping[str, Any]) -> str | None:
    """The SVG figure of one episode from its CSV under ``out`` (None when the CSV is missing)."""
    csv_path = Path(out) / "episodes" / f"{file_stem(episode['episode_id'])}.csv.gz"
    if episode.get("status") != "ok" or not csv_path.exists():
        return None
    return episode_svg(read_episode_csv(csv_path), episode)


def _outcome(e: Mapping[str, Any]) -> str:
    label = outcome_label(e)
    return f'<span class="fail">{label}</span>' if label == "error" else label


def _alerts_cell(alerts: list[Mapping[str, Any]] | None) -> str:
    """Number of alerts and the highest urgency."""
    if not alerts:
        return _f(None)
    levels = [str((a.get("alert") or {}).get("urgency", "")) for a in alerts]
    top = max(levels, key=lambda u: list(_URGENCY_COLOURS).index(u) if u in _URGENCY_COLOURS else -1)
    return f'{len(alerts)} <b style="color:{_URGENCY_COLOURS.get(top, "#777")}">{html.escape(top)}</b>'


def _band(e: Mapping[str, Any]) -> str:
    band = e.get("ncap_band")
    if band is None:
        return _f(None)
    return f'<span class="band" style="background:{_BAND_COLOURS[band]}"></span>{band} {e["ncap_points"]:.2f}'


def _legality(legality: Mapping[str, Any] | None) -> str:
    """Verdict of the legality stage, the rules it applied and what it replaced or dropped."""
    if not legality:
        return _f(None)
    checks = legality.get("checks", [])
    text = '<span class="pass">legal</span>' if legality.get("passed") else '<span class="fail">corrected</span>'
    rules = sorted({str(c.get("rule")) for c in checks})
    text += (f' <span class="muted">({html.escape(", ".join(rules)) if rules else "no rule applies"}; '
             f'rule base {html.escape(str(legality.get("rule_base", "")))})</span>')
    for c in checks:
        if c.get("verdict") != "ok":
            text += (f"<br>{html.escape(str(c.get('action')))}: {html.escape(str(c.get('rule')))} → "
                     f"{html.escape(str(c.get('verdict')))}"
                     + (f" ({html.escape(str(c['replacement']))})" if c.get("replacement") else ""))
    if legality.get("message_rewritten"):
        text += "<br>message rewritten from the verified recommendations"
    return text


def _alerts_table(alerts: list[Mapping[str, Any]]) -> str:
    """The episode's alerts: time, urgency, message, recommendations, legality check, backend."""
    rows = []
    for entry in alerts:
        a = entry.get("alert") or {}
        urgency = str(a.get("urgency", ""))
        colour = _URGENCY_COLOURS.get(urgency, "#777")
        recs = ", ".join(html.escape(str(r.get("action"))) + (f" ≤ {r['target_speed_ms']:.1f} m/s"
                                                               if r.get("target_speed_ms") is not None else "")
                         for r in a.get("recommendations", []))
        backend = html.escape(str(a.get("backend", "")))
        if a.get("fallback_reason"):
            backend += f'<br><span class="muted">fallback: {html.escape(str(a["fallback_reason"]))}</span>'
        rows.append([_f(entry.get("time_s")), f'<b style="color:{colour}">{html.escape(urgency)}</b>',
                     f'{html.escape(str(a.get("message", "")))}<br><span class="muted">'
                     f'{html.escape("; ".join(str(r) for r in a.get("reasons", [])))}'
                     + (f' · class {html.escape(str(a["accident_class"]))}' if a.get("accident_class") else "")
                     + "</span>",
                     recs or _f(None), _legality(a.get("legality")), _f(a.get("ttc_s")), backend])
    head = "".join(f"<th class='l'>{h}</th>" for h in
                   ("time [s]", "urgency", "alert", "recommendations", "legality", "TTC [s]", "backend"))
    body = "".join("<tr>" + "".join(f"<td class='l'>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table class='alerts'><tr>{head}</tr>{body}</table>"


def _indexed_figure(job: tuple[Path, int, dict]) -> tuple[int, str | None]:
    out, index, episode = job
    return index, episode_figure(out, episode)


def _figures(out: Path, episodes: list[dict], workers: int, progress: Callable[[], None] | None,
             executor: Executor | None = None) -> list[str | None]:
    """Every episode's figure, in episode order (drawn by :func:`testbed.pool.run_pool`; on ``executor`` when
    given: the campaign's warm local pool)."""
    figures: list[str | None] = [None] * len(episodes)

    def done(item: tuple[int, str | None]) -> None:
        figures[item[0]] = item[1]
        if progress:
            progress()

    workers = workers if workers > 1 and len(episodes) >= POOL_MIN_EPISODES else 1
    run_pool(_indexed_figure, [(out, i, e) for i, e in enumerate(episodes)], workers, done,
             executor=executor if workers > 1 else None)
    return figures


def check_plots(plots: str) -> None:
    """InputError unless ``plots`` is one of :data:`PLOTS` (``testbed run --plots``)."""
    if plots not in PLOTS:
        raise InputError(f"unknown choice {plots!r} (use {' or '.join(PLOTS)})", file="--plots")


def wants_plot(episode: Mapping[str, Any], plots: str) -> bool:
    """Whether the report draws this episode's figure: every episode with ``plots="all"``, else the failing ones
    (an unmet expectation or an error)."""
    return plots == "all" or not episode.get("passed", False)


def _learned_policy_note(info: Mapping[str, Any] | None) -> str:
    """`` · learned ppo policy, ground truth in its observation: no`` for a learned policy's results, else ''."""
    if not info:
        return ""
    gt = "<b>yes</b>" if info.get("ground_truth") else "no"
    return f" · learned {html.escape(str(info.get('algo')))} policy, ground truth in its observation: {gt}"


def build_report(out: Path, progress: Callable[[], None] | None = None, workers: int = 1,
                 plots: str = "failing", executor: Executor | None = None) -> Path:
    """Write ``out/report.html`` from ``out/results.json`` and the episode CSVs; returns its path.

    :param progress: called once per episode figure drawn
    :param workers: processes drawing the figures (reading the gzipped CSVs is most of their cost)
    :param plots: :data:`PLOTS`: ``failing`` (figures of the failing episodes only) or ``all``
    :param executor: a local executor to draw them on (a campaign passes its warm pool), else one of ``workers``
    """
    check_plots(plots)
    out = Path(out)
    doc = load_results(out / "results.json")
    summary, episodes = doc["summary"], doc["episodes"]
    overall = summary["overall"]
    verdict = '<span class="pass">ALL PASSED</span>' if overall["all_passed"] else '<span class="fail">FAILURES</span>'
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>testbed report: {html.escape(doc['policy'])}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>Closed-loop report — {verdict}</h1>",
        "<p>",
        f"policy <code>{html.escape(doc['policy'])}</code> · anticipator <code>{html.escape(doc['anticipator'])}</code>"
        + (f" · driver <code>{html.escape(doc['driver'])}</code>" if doc.get("driver") else "")
        + _learned_policy_note(doc.get("policy_info"))
        + f" · seed offset {doc['seed']} · {len(episodes)} episodes · created {html.escape(doc['created'])}</p>",
        "<p class='muted'>Every episode is run twice with the same seed: the <i>baseline</i> without intervention "
        "and the <i>intervention</i> run. Avoidance is over baseline collisions, false warnings over baseline-safe "
        "episodes; lead = baseline contact time − first warning; NCAP = Euro NCAP 2026 colour band on the relative "
        "impact speed; NeuroNCAP: 5 if avoided, else 4·max(0, 1 − v/v<sub>baseline</sub>).</p>",
        "<h2>Summary</h2>",
        _table(SUMMARY_HEADERS, _summary_rows(summary)),
    ]
    if summary["nhtsa_fcw"]:
        parts.append("<h2>NHTSA FCW (warning TTC criterion over trials)</h2>")
        parts.append(_table(
            ["scenario", "suite", "criterion", "trials met", "required", "verdict"],
            [[html.escape(v["scenario_id"]), html.escape(v["suite"]), f"TTC ≥ {v['ttc_s']:g} s", f"{v['met']}/{v['trials']}",
              str(v["required"]), '<span class="pass">pass</span>' if v["passed"] else '<span class="fail">fail</span>']
             for v in summary["nhtsa_fcw"]],
        ))
    parts.append("<h2>Episodes</h2>")
    rows, classes = [], []
    for e in episodes:
        ok = e.get("status") == "ok"
        anchor = f'<a href="#{file_stem(e["episode_id"])}">{html.escape(e["episode_id"])}</a>'
        if ok:
            base = f'collision {e["baseline"]["impact_speed_ms"]:.1f} m/s' if e["baseline"]["collision"] else "safe"
            rows.append([anchor, html.escape(e["family"]), base, _outcome(e), _f(e["first_warning_time_s"]),
                         _f(e["ttc_at_warning_s"]), _f(e["warning_lead_s"]), _f(e["brake_onset_time_s"]), _f(e["min_gap_m"]),
                         _f(e["max_decel_ms2"], 1), _band(e), _f(e["neuroncap_score"]),
                         _alerts_cell(e.get("alerts")),
                         '<span class="pass">pass</span>' if e["passed"] else '<span class="fail">fail</span>',
                         f'<span style="text-align:left">{html.escape("; ".join(e["failures"]))}</span>'])
        else:
            rows.append([anchor, html.escape(e["family"])] + [_f(None)] * 11 + ['<span class="fail">error</span>',
                                                                           html.escape(e.get("error") or "")])
        classes.append("" if ok and e["passed"] else ("error" if not ok else "fail"))
    parts.append(_table(["episode", "family", "baseline", "intervention", "warning [s]", "TTC at warning [s]", "lead [s]",
                         "brake onset [s]", "min gap [m]", "max decel [m/s²]", "NCAP", "NeuroNCAP", "alerts", "verdict",
                         "reasons"],
                        rows, classes))
    if episodes:
        parts.append("<h2>Episode plots</h2>")
        parts.append(f"<p>{key_svg()}<br><span class='muted'>TTC clipped at {TTC_PLOT_MAX_S:g} s; crosses on "
                     "the time axis mark contact.</span></p>")
    drawn = [i for i, e in enumerate(episodes) if wants_plot(e, plots)]
    figures: list[str | None] = [None] * len(episodes)
    for i, figure in zip(drawn, _figures(out, [episodes[i] for i in drawn], workers, progress, executor)):
        figures[i] = figure
    passing = len(episodes) - sum(1 for e in episodes if not e.get("passed", False))
    if passing and plots != "all":
        parts.append(f"<p class='muted'>{passing} passing episodes are summarised without their plots (collapsed "
                     "below; <code>testbed run --plots all</code> draws every episode).</p>")
    for e, figure in zip(episodes, figures):
        stem = file_stem(e["episode_id"])
        title = f"{html.escape(e['episode_id'])} — {_outcome(e)}"
        if e.get("passed", False):  # summarised: collapsed, opened on demand
            parts.append(f'<details class="ep" id="{stem}"><summary>{title}</summary>')
        else:
            parts.append(f'<section class="ep" id="{stem}"><h3>{title}</h3>')
        close = "</details>" if e.get("passed", False) else "</section>"
        params = ", ".join(f"{html.escape(str(k))}={html.escape(str(v))}" for k, v in e.get("params", {}).items())
        parts.append(f"<p class='muted'>family {html.escape(e['family'])} · seed {e['seed']}"
                     + (f" · {params}" if params else "") + "</p>")
        if e.get("status") != "ok":
            parts.append(f"<pre>{html.escape(e.get('traceback') or e.get('error') or '')}</pre>{close}")
            continue
        if e["failures"]:
            parts.append("<ul>" + "".join(f"<li class='fail'>{html.escape(f)}</li>" for f in e["failures"]) + "</ul>")
        if e.get("alerts"):
            parts.append(_alerts_table(e["alerts"]))
        if figure is not None:
            parts.append(f'<div class="plot">{figure}</div>')
        video = out / e["video"] if e.get("video") else None
        if video is not None and video.exists():
            if video.stat().st_size <= MAX_EMBEDDED_VIDEO_BYTES:
                data = base64.b64encode(video.read_bytes()).decode()
                parts.append(f'<p><video controls muted width="448" src="data:video/mp4;base64,{data}"></video></p>')
            else:
                parts.append(f'<p><a href="{html.escape(e["video"])}">dashcam clip</a> (too large to embed)</p>')
        parts.append(close)
    parts.append("</body></html>\n")
    path = out / "report.html"
    atomic_write(path, "\n".join(parts).encode())
    return path

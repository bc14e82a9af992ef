"""``report.html``: one self-contained page (plots embedded as base64 PNG, clips as base64 MP4) per run.

Built only from the run folder (``results.json`` and ``episodes/<id>.csv.gz``), so it can be rebuilt later.
Contents: the verdict, summary tables per suite and family, the NHTSA FCW verdicts, an episode table, and per
episode the speed, gap, TTC and probability over time, baseline (grey, dashed) beside intervention (blue), with
the first warning (orange), brake onset (red) and contact (black cross) marked, and the episode's alerts
(urgency, message, recommendations, legality check).

Speed: one :class:`EpisodePlot` figure per process is redrawn for every episode (line data swapped, limits set
from the data), axis-label positions are fixed so matplotlib need not measure tick labels, the key is drawn once
per report instead of inside every figure, and the PNGs are 64-colour palette images (~15 KiB each).
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator
from PIL import Image

from testbed.pool import Executor, run_pool
from testbed.results import atomic_write, file_stem, load_results, read_episode_csv
from testbed.scoring import outcome_label

TTC_PLOT_MAX_S = 10.0
MAX_EMBEDDED_VIDEO_BYTES = 8 * 2**20
POOL_MIN_EPISODES = 60
"""Fewer episodes are drawn in-process: a spawned worker needs seconds to import matplotlib, ~40 episodes' worth."""

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:1.5em auto;max-width:1200px;color:#222}
h1{font-size:1.5em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.8em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}th,td{border:1px solid #ddd;padding:.25em .5em;text-align:right}
th{background:#f3f3f3}td.l,th.l{text-align:left}tr.fail td{background:#fdecea}tr.error td{background:#fff4d6}
.pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}.muted{color:#777}
.band{display:inline-block;width:.9em;height:.9em;border-radius:2px;vertical-align:middle;margin-right:.3em}
section.ep{border-top:1px solid #eee;padding-top:.6em}img{max-width:100%}table.alerts td{vertical-align:top;max-width:32em}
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
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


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


def _column(rows: list[dict[str, str]], run: str, name: str) -> np.ndarray:
    return np.array([float(r[name]) if r[name] != "" else math.nan for r in rows if r["run"] == run], dtype=float)


def _ylim(*series: np.ndarray, min_span: float = 2.0) -> tuple[float, float]:
    """Data limits of the finite values with matplotlib's 5% margins, at least ``min_span`` wide (short tick labels
    that fit beside the fixed axis label); (0, 1) when there are none."""
    finite = [s[np.isfinite(s)] for s in series]
    finite = [s for s in finite if s.size]
    if not finite:
        return (0.0, 1.0)
    lo, hi = min(float(s.min()) for s in finite), max(float(s.max()) for s in finite)
    if hi - lo < min_span:
        mid = 0.5 * (hi + lo)
        lo, hi = mid - 0.5 * min_span, mid + 0.5 * min_span
    pad = 0.05 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    return (lo, hi)


PANELS = (("ego speed [m/s]", "ego_speed_ms"), ("gap to lead [m]", "gap_m"), ("TTC [s]", "ttc_s"),
          ("P(accident)", "probability"))
_STYLES: dict[str, dict[str, Any]] = {"baseline": dict(color="0.55", ls="--", lw=1.4),
                                      "intervention": dict(color="#1565c0", lw=1.8)}
_MARKS = (("first_warning_time_s", "#ef6c00", "warning"), ("brake_onset_time_s", "#c62828", "brake onset"))
_HIT_COLOURS = {"baseline": "0.4", "intervention": "black"}


class EpisodePlot:
    """The 4-panel episode figure, built once and redrawn per episode (matplotlib's figure set-up is most of
    the cost of a fresh figure per episode).

    Panels: ego speed, gap to the in-path lead, TTC (clipped at :data:`TTC_PLOT_MAX_S`), and the anticipator's
    probability with the brake demand on a second axis; baseline grey dashed, intervention blue; first warning
    (orange) and brake onset (red) dotted; contact of each run a thin vertical line with a cross on the time axis.

    :param dpi: raster resolution (80: an 880×416 PNG)
    """

    def __init__(self, dpi: int = 80) -> None:
        self.dpi = dpi
        fig = self.fig = Figure(figsize=(11, 5.2), dpi=dpi)
        self.canvas = FigureCanvasAgg(fig)
        fig.subplots_adjust(left=0.06, right=0.94, bottom=0.09, top=0.92, wspace=0.22, hspace=0.12)
        self.axes = list(fig.subplots(2, 2, sharex=True).ravel())
        self.lines: dict[tuple[str, str], Any] = {}
        self.marks: list[tuple[str, Any]] = []
        self.hits: list[tuple[str, Any, Any]] = []
        self.notes: dict[str, Any] = {}
        for ax, (label, col) in zip(self.axes, PANELS):
            for run, style in _STYLES.items():
                if not (col == "probability" and run == "baseline"):
                    self.lines[(col, run)] = ax.plot([], [], label=run, **style)[0]
            if col in ("gap_m", "ttc_s"):
                self.notes[col] = ax.text(0.5, 0.5, "no in-path lead" if col == "gap_m" else "never closing",
                                          transform=ax.transAxes, ha="center", va="center", color="0.5", visible=False)
            ax.set_ylabel(label, fontsize=9)
            ax.grid(alpha=0.3)
            for key, colour, name in _MARKS:
                self.marks.append((key, ax.axvline(0, color=colour, lw=1.2, ls=":", label=name, visible=False)))
            for run, colour in _HIT_COLOURS.items():
                line = ax.axvline(0, color=colour, lw=0.8, alpha=0.6, visible=False)
                cross = ax.plot([0], [0], marker="x", ls="", color=colour, ms=9, mew=2, clip_on=False, visible=False,
                                transform=ax.get_xaxis_transform())[0]
                self.hits.append((run, line, cross))
        self.axes[2].set_ylim(0, TTC_PLOT_MAX_S)
        self.axes[3].set_ylim(-0.03, 1.03)
        self.brake_ax = self.axes[3].twinx()
        self.brake_line = self.brake_ax.plot([], [], drawstyle="steps-post", color="#c62828", lw=1.0, alpha=0.6,
                                             label="brake demand")[0]
        self.brake_ax.set_ylabel("brake demand [m/s²]", color="#c62828", fontsize=8)
        for ax in self.axes[2:]:
            ax.set_xlabel("time [s]")
            ax.xaxis.set_label_coords(0.5, -0.12)
        for ax in [*self.axes, self.brake_ax]:  # fixed label positions: matplotlib need not measure the tick labels
            ax.yaxis.set_label_coords(1.1 if ax is self.brake_ax else -0.1, 0.5)
            ax.yaxis.set_major_locator(MaxNLocator(5))
        self.axes[3].set_yticks([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
        self.title = fig.suptitle("", fontsize=11)

    def update(self, rows: list[dict[str, str]], episode: Mapping[str, Any]) -> None:
        """Set the figure to one episode from its CSV rows."""
        data = {run: {c: _column(rows, run, c) for c in ("time_s", "ego_speed_ms", "gap_m", "ttc_s", "probability",
                                                          "brake_demand_ms2")} for run in _STYLES}
        for run in _STYLES:
            d = data[run]
            d["gap_m"][~np.isfinite(d["gap_m"])] = math.nan
            d["ttc_s"][~(d["ttc_s"] <= TTC_PLOT_MAX_S)] = math.nan
        for (col, run), line in self.lines.items():
            line.set_data(data[run]["time_s"], data[run][col])
        t_end = max([float(data[r]["time_s"].max()) for r in _STYLES if data[r]["time_s"].size] or [1.0])
        self.axes[0].set_xlim(-0.05 * t_end, 1.05 * t_end)
        self.axes[0].set_ylim(*_ylim(data["baseline"]["ego_speed_ms"], data["intervention"]["ego_speed_ms"]))
        self.axes[1].set_ylim(*_ylim(data["baseline"]["gap_m"], data["intervention"]["gap_m"]))
        for col, note in self.notes.items():
            note.set_visible(not any(np.isfinite(data[r][col]).any() for r in _STYLES))
        brake = data["intervention"]["brake_demand_ms2"]
        self.brake_line.set_data(data["intervention"]["time_s"], brake)
        self.brake_ax.set_ylim(0, max(1.0, float(np.nanmax(brake, initial=0.0)) * 1.15))
        for key, line in self.marks:
            at = episode.get(key)
            line.set_visible(at is not None)
            if at is not None:
                line.set_xdata([at, at])
        for run, line, cross in self.hits:
            at = (episode["baseline"] if run == "baseline" else episode).get("collision_time_s")
            line.set_visible(at is not None)
            cross.set_visible(at is not None)
            if at is not None:
                line.set_xdata([at, at])
                cross.set_xdata([at])
        self.title.set_text(episode["episode_id"])

    def png(self, rows: list[dict[str, str]], episode: Mapping[str, Any]) -> bytes:
        """The PNG of one episode."""
        self.update(rows, episode)
        self.canvas.draw()
        return _png(self.canvas)


def _png(canvas: FigureCanvasAgg) -> bytes:
    """A palette PNG of a drawn canvas: a third of the RGB PNG's size, quicker to encode, and no visible loss
    for line plots."""
    rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3])
    buf = io.BytesIO()
    rgb.quantize(colors=64, method=Image.Quantize.FASTOCTREE).save(buf, format="png", compress_level=6)
    return buf.getvalue()


def legend_png(dpi: int = 80) -> bytes:
    """The key of the episode figures, drawn once per report (a legend inside every figure costs ~40% of its
    drawing time)."""
    fig = Figure(figsize=(11, 0.32), dpi=dpi)
    handles = [Line2D([], [], **style) for style in _STYLES.values()]
    handles += [Line2D([], [], color=colour, lw=1.2, ls=":") for _, colour, _ in _MARKS]
    handles += [Line2D([], [], color="#c62828", lw=1.0, alpha=0.6),
                Line2D([], [], marker="x", ls="", color="black", ms=8, mew=2)]
    labels = ["baseline (no intervention)", "intervention", "first warning", "brake onset",
              "brake demand (right axis)", "contact (grey: baseline)"]
    fig.legend(handles, labels, loc="center", ncol=len(labels), fontsize=8, frameon=False, handlelength=2.2)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return _png(canvas)


_PLOT: EpisodePlot | None = None


def episode_png(out: Path, episode: Mapping[str, Any]) -> bytes | None:
    """The PNG of one episode's figure, from its CSV under ``out`` (None when the CSV is missing)."""
    global _PLOT
    csv_path = Path(out) / "episodes" / f"{file_stem(episode['episode_id'])}.csv.gz"
    if episode.get("status") != "ok" or not csv_path.exists():
        return None
    if _PLOT is None:
        _PLOT = EpisodePlot()  # one per process, reused for every episode
    return _PLOT.png(read_episode_csv(csv_path), episode)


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


def _indexed_png(job: tuple[Path, int, dict]) -> tuple[int, bytes | None]:
    out, index, episode = job
    return index, episode_png(out, episode)


def _pngs(out: Path, episodes: list[dict], workers: int, progress: Callable[[], None] | None,
          executor: Executor | None = None) -> list[bytes | None]:
    """Every episode's figure, in episode order (drawn by :func:`testbed.pool.run_pool`; on ``executor`` when
    given: the campaign's warm local pool)."""
    pngs: list[bytes | None] = [None] * len(episodes)

    def done(item: tuple[int, bytes | None]) -> None:
        pngs[item[0]] = item[1]
        if progress:
            progress()

    workers = workers if workers > 1 and len(episodes) >= POOL_MIN_EPISODES else 1
    run_pool(_indexed_png, [(out, i, e) for i, e in enumerate(episodes)], workers, done,
             executor=executor if workers > 1 else None)
    return pngs


def _learned_policy_note(info: Mapping[str, Any] | None) -> str:
    """`` · learned ppo policy, ground truth in its observation: no`` for a learned policy's results, else ''."""
    if not info:
        return ""
    gt = "<b>yes</b>" if info.get("ground_truth") else "no"
    return f" · learned {html.escape(str(info.get('algo')))} policy, ground truth in its observation: {gt}"


def build_report(out: Path, progress: Callable[[], None] | None = None, workers: int = 1,
                 executor: Executor | None = None) -> Path:
    """Write ``out/report.html`` from ``out/results.json`` and the episode CSVs; returns its path.

    :param progress: called once per episode figure
    :param workers: processes drawing the figures (matplotlib is the slow part: ~0.1 s per episode)
    :param executor: a local executor to draw them on (a campaign passes its warm pool), else one of ``workers``
    """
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
        key_png = base64.b64encode(legend_png()).decode()
        parts.append(f'<p><img alt="key to the episode plots" class="key" src="data:image/png;base64,{key_png}">'
                     f"<br><span class='muted'>TTC clipped at {TTC_PLOT_MAX_S:g} s; crosses on the time axis mark "
                     "contact.</span></p>")
    for e, png in zip(episodes, _pngs(out, episodes, workers, progress, executor)):
        stem = file_stem(e["episode_id"])
        parts.append(f'<section class="ep" id="{stem}"><h3>{html.escape(e["episode_id"])} — {_outcome(e)}</h3>')
        params = ", ".join(f"{html.escape(str(k))}={html.escape(str(v))}" for k, v in e.get("params", {}).items())
        parts.append(f"<p class='muted'>family {html.escape(e['family'])} · seed {e['seed']}"
                     + (f" · {params}" if params else "") + "</p>")
        if e.get("status") != "ok":
            parts.append(f"<pre>{html.escape(e.get('traceback') or e.get('error') or '')}</pre></section>")
            continue
        if e["failures"]:
            parts.append("<ul>" + "".join(f"<li class='fail'>{html.escape(f)}</li>" for f in e["failures"]) + "</ul>")
        if e.get("alerts"):
            parts.append(_alerts_table(e["alerts"]))
        if png is not None:
            parts.append(f'<img alt="{html.escape(e["episode_id"])} plots" src="data:image/png;base64,'
                         f'{base64.b64encode(png).decode()}">')
        video = out / e["video"] if e.get("video") else None
        if video is not None and video.exists():
            if video.stat().st_size <= MAX_EMBEDDED_VIDEO_BYTES:
                data = base64.b64encode(video.read_bytes()).decode()
                parts.append(f'<p><video controls muted width="448" src="data:video/mp4;base64,{data}"></video></p>')
            else:
                parts.append(f'<p><a href="{html.escape(e["video"])}">dashcam clip</a> (too large to embed)</p>')
        parts.append("</section>")
    parts.append("</body></html>\n")
    path = out / "report.html"
    atomic_write(path, "\n".join(parts).encode())
    return path

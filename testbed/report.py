"""``report.html``: one self-contained page (plots embedded as base64 PNG, clips as base64 MP4) per run.

Built only from the run folder (``results.json`` and ``episodes/<id>.csv.gz``), so it can be rebuilt later.
Contents: the verdict, summary tables per suite and family, the NHTSA FCW verdicts, an episode table, and per
episode the speed, gap, TTC and probability over time, baseline (grey, dashed) beside intervention (blue), with
the first warning (orange), brake onset (red) and contact (black cross) marked.
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from testbed.results import atomic_write, file_stem, load_results, read_episode_csv

TTC_PLOT_MAX_S = 10.0
MAX_EMBEDDED_VIDEO_BYTES = 8 * 2**20

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:1.5em auto;max-width:1200px;color:#222}
h1{font-size:1.5em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.8em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0}th,td{border:1px solid #ddd;padding:.25em .5em;text-align:right}
th{background:#f3f3f3}td.l,th.l{text-align:left}tr.fail td{background:#fdecea}tr.error td{background:#fff4d6}
.pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}.muted{color:#777}
.band{display:inline-block;width:.9em;height:.9em;border-radius:2px;vertical-align:middle;margin-right:.3em}
section.ep{border-top:1px solid #eee;padding-top:.6em}img{max-width:100%}
"""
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


def _column(rows: list[dict[str, str]], run: str, name: str) -> list[float]:
    return [float(r[name]) if r[name] != "" else math.nan for r in rows if r["run"] == run]


def episode_figure(rows: list[dict[str, str]], episode: Mapping[str, Any]) -> Figure:
    """The 4-panel figure of one episode from its CSV rows."""
    fig = Figure(figsize=(11, 5.2), dpi=80)
    fig.subplots_adjust(left=0.06, right=0.94, bottom=0.09, top=0.92, wspace=0.22, hspace=0.12)
    axes = fig.subplots(2, 2, sharex=True).ravel()
    panels = [("ego speed [m/s]", "ego_speed_ms"), ("gap to lead [m]", "gap_m"), ("TTC [s]", "ttc_s"),
              ("P(accident)", "probability")]
    for ax, (label, col) in zip(axes, panels):
        if col in ("gap_m", "ttc_s") and not any(
            math.isfinite(v) and (col == "gap_m" or v <= TTC_PLOT_MAX_S)
            for run in ("baseline", "intervention") for v in _column(rows, run, col)
        ):
            ax.text(0.5, 0.5, "no in-path lead" if col == "gap_m" else "never closing", transform=ax.transAxes,
                    ha="center", va="center", color="0.5")
        for run, style in (("baseline", dict(color="0.55", ls="--", lw=1.4)), ("intervention", dict(color="#1565c0", lw=1.8))):
            t = _column(rows, run, "time_s")
            y = _column(rows, run, col)
            if col == "ttc_s":
                y = [v if v <= TTC_PLOT_MAX_S else math.nan for v in y]
            if col == "probability" and run == "baseline":
                continue
            ax.plot(t, y, label=run, **style)
        if col == "probability":
            ax.set_ylim(-0.03, 1.03)
            t = _column(rows, "intervention", "time_s")
            brake = _column(rows, "intervention", "brake_demand_ms2")
            ax2 = ax.twinx()
            ax2.step(t, brake, where="post", color="#c62828", lw=1.0, alpha=0.6, label="brake demand")
            ax2.set_ylabel("brake demand [m/s²]", color="#c62828", fontsize=8)
            ax2.set_ylim(bottom=0, top=max(1.0, max(brake) * 1.15))
        if col == "ttc_s":
            ax.set_ylim(0, TTC_PLOT_MAX_S)
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
        for key, colour, name in (("first_warning_time_s", "#ef6c00", "warning"), ("brake_onset_time_s", "#c62828", "brake")):
            if episode.get(key) is not None:
                ax.axvline(episode[key], color=colour, lw=1.2, ls=":", label=name)
        for run, marker_colour in (("baseline", "0.4"), ("intervention", "black")):
            hit = (episode["baseline"] if run == "baseline" else episode).get("collision_time_s")
            if hit is not None:
                ax.axvline(hit, color=marker_colour, lw=0.8, alpha=0.6)
                ax.plot([hit], [ax.get_ylim()[0]], marker="x", color=marker_colour, ms=9, mew=2, clip_on=False)
    for ax in axes[2:]:
        ax.set_xlabel("time [s]")
    axes[0].legend(fontsize=8, loc="best")
    fig.suptitle(episode["episode_id"], fontsize=11)
    return fig


def figure_png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    FigureCanvasAgg(fig).print_png(buf)
    return buf.getvalue()


def episode_png(out: Path, episode: Mapping[str, Any]) -> bytes | None:
    """The PNG of one episode's figure, from its CSV under ``out`` (None when the CSV is missing)."""
    csv_path = Path(out) / "episodes" / f"{file_stem(episode['episode_id'])}.csv.gz"
    if episode.get("status") != "ok" or not csv_path.exists():
        return None
    return figure_png(episode_figure(read_episode_csv(csv_path), episode))


def _outcome(e: Mapping[str, Any]) -> str:
    if e.get("status") != "ok":
        return '<span class="fail">error</span>'
    if e["collision"]:
        return f'collision {e["impact_speed_ms"]:.1f} m/s'
    return "avoided" if e["baseline"]["collision"] else "safe"


def _band(e: Mapping[str, Any]) -> str:
    band = e.get("ncap_band")
    if band is None:
        return _f(None)
    return f'<span class="band" style="background:{_BAND_COLOURS[band]}"></span>{band} {e["ncap_points"]:.2f}'


def _pngs(out: Path, episodes: list[dict], workers: int, progress: Callable[[], None] | None) -> Iterator[bytes | None]:
    if workers <= 1 or len(episodes) < 2:
        for e in episodes:
            yield episode_png(out, e)
            if progress:
                progress()
        return
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        for png in pool.map(episode_png, [out] * len(episodes), episodes, chunksize=4):
            yield png
            if progress:
                progress()


def build_report(out: Path, progress: Callable[[], None] | None = None, workers: int = 1) -> Path:
    """Write ``out/report.html`` from ``out/results.json`` and the episode CSVs; returns its path.

    :param progress: called once per episode figure
    :param workers: processes drawing the figures (matplotlib is the slow part: ~0.3 s per episode)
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
                         '<span class="pass">pass</span>' if e["passed"] else '<span class="fail">fail</span>',
                         f'<span style="text-align:left">{html.escape("; ".join(e["failures"]))}</span>'])
        else:
            rows.append([anchor, html.escape(e["family"])] + [_f(None)] * 10 + ['<span class="fail">error</span>',
                                                                           html.escape(e.get("error") or "")])
        classes.append("" if ok and e["passed"] else ("error" if not ok else "fail"))
    parts.append(_table(["episode", "family", "baseline", "intervention", "warning [s]", "TTC at warning [s]", "lead [s]",
                         "brake onset [s]", "min gap [m]", "max decel [m/s²]", "NCAP", "NeuroNCAP", "verdict", "reasons"],
                        rows, classes))
    for e, png in zip(episodes, _pngs(out, episodes, workers, progress)):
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

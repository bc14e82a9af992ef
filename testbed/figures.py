"""The report's episode figure as inline SVG: four panels drawn from an episode's CSV rows in about a millisecond.

Panels (2×2, a shared time axis): ego speed, gap to the in-path lead, TTC (clipped at :data:`TTC_PLOT_MAX_S`), and
the anticipator's probability with the brake demand on a right-hand axis; baseline grey dashed, intervention blue;
first warning (orange) and brake onset (red) dotted; contact of each run a thin vertical line with a cross on the
time axis. The browser draws it: no raster, no font rendering here (matplotlib took ~0.1 s per figure, most of it
in tick labels), and the key is drawn once per report (:func:`key_svg`).
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

TTC_PLOT_MAX_S = 10.0
WIDTH_PX, HEIGHT_PX = 880, 416
PANELS = (("ego speed [m/s]", "ego_speed_ms"), ("gap to lead [m]", "gap_m"), ("TTC [s]", "ttc_s"),
          ("P(accident)", "probability"))
RUNS = ("baseline", "intervention")
COLUMNS = ("time_s", "ego_speed_ms", "gap_m", "ttc_s", "probability", "brake_demand_ms2")
_STYLE = {"baseline": 'stroke="#8c8c8c" stroke-width="1.4" stroke-dasharray="5 3"',
          "intervention": 'stroke="#1565c0" stroke-width="1.8"'}
_MARKS = (("first_warning_time_s", "#ef6c00", "first warning"), ("brake_onset_time_s", "#c62828", "brake onset"))
_HIT = {"baseline": "#666666", "intervention": "#000000"}
_BRAKE = "#c62828"
# panel boxes: left x, top y, width, height [px]
_LEFT, _TOP, _W, _H, _DX, _DY = 58.0, 30.0, 350.0, 160.0, 430.0, 196.0
BOXES = tuple((_LEFT + c * _DX, _TOP + r * _DY, _W, _H) for r in (0, 1) for c in (0, 1))


def columns(rows: Sequence[Mapping[str, str]]) -> dict[str, dict[str, np.ndarray]]:
    """Per run the plotted columns of an episode's CSV rows as float arrays ("" = NaN)."""
    out = {}
    for run in RUNS:
        mine = [r for r in rows if r["run"] == run]
        out[run] = {c: np.array([r[c] or "nan" for r in mine], dtype=float) for c in COLUMNS}
    return out


def nice_ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    """At most ``count`` + 1 round tick values (steps 1, 2, 2.5, 5 × 10^k) within [lo, hi]."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return [lo] if math.isfinite(lo) else []
    raw = (hi - lo) / count
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * mag >= raw * (1 - 1e-9))
    first = math.ceil(lo / step - 1e-9) * step
    ticks = []
    k = 0
    while first + k * step <= hi + 1e-9 * step:
        ticks.append(round(first + k * step, 10) + 0.0)
        k += 1
    return ticks


def limits(*series: np.ndarray, min_span: float = 2.0) -> tuple[float, float]:
    """Data limits of the finite values with 5% margins, at least ``min_span`` wide; (0, 1) when there are none."""
    finite = [s[np.isfinite(s)] for s in series]
    finite = [s for s in finite if s.size]
    if not finite:
        return (0.0, 1.0)
    lo, hi = min(float(s.min()) for s in finite), max(float(s.max()) for s in finite)
    if hi - lo < min_span:
        mid = 0.5 * (hi + lo)
        lo, hi = mid - 0.5 * min_span, mid + 0.5 * min_span
    pad = 0.05 * (hi - lo)
    return (lo - pad, hi + pad)


class _Axes:
    """Data → pixel mapping of one panel."""

    def __init__(self, box: tuple[float, float, float, float], xlim: tuple[float, float],
                 ylim: tuple[float, float]) -> None:
        self.x0, self.y0, self.w, self.h = box
        self.xlim, self.ylim = xlim, ylim

    def px(self, x: np.ndarray | float) -> Any:
        return self.x0 + (np.asarray(x, dtype=float) - self.xlim[0]) / (self.xlim[1] - self.xlim[0]) * self.w

    def py(self, y: np.ndarray | float, ylim: tuple[float, float] | None = None) -> Any:
        lo, hi = ylim or self.ylim
        return self.y0 + self.h - (np.asarray(y, dtype=float) - lo) / (hi - lo) * self.h

    def path(self, t: np.ndarray, y: np.ndarray, ylim: tuple[float, float] | None = None, steps: bool = False) -> str:
        """SVG path data of a line through the finite points (NaN breaks it; ``steps``: hold each value until
        the next time, matplotlib's ``steps-post``)."""
        xs, ys = self.px(t), self.py(np.clip(y, *(ylim or self.ylim)), ylim)
        parts, pen = [], False
        for x, y_ in zip(xs.tolist(), ys.tolist()):
            if not (math.isfinite(x) and math.isfinite(y_)):
                pen = False
                continue
            if steps and pen:
                parts.append(f"H{x:.1f}")
            parts.append(f"{'L' if pen else 'M'}{x:.1f} {y_:.1f}")
            pen = True
        return "".join(parts)


def _fmt(v: float) -> str:
    return f"{v:.10g}" if abs(v) >= 1e-9 else "0"


def episode_svg(rows: Sequence[Mapping[str, str]], episode: Mapping[str, Any]) -> str:
    """The figure of one episode (its CSV rows and its ``results.json`` entry) as an ``<svg>`` element."""
    data = columns(rows)
    for run in RUNS:
        d = data[run]
        d["gap_m"][~np.isfinite(d["gap_m"])] = math.nan
        d["ttc_s"][~(d["ttc_s"] <= TTC_PLOT_MAX_S)] = math.nan
    t_end = max([float(data[r]["time_s"].max()) for r in RUNS if data[r]["time_s"].size] or [1.0])
    xlim = (-0.05 * t_end, 1.05 * t_end)
    ylims = [limits(data["baseline"]["ego_speed_ms"], data["intervention"]["ego_speed_ms"]),
             limits(data["baseline"]["gap_m"], data["intervention"]["gap_m"]), (0.0, TTC_PLOT_MAX_S), (-0.03, 1.03)]
    title = html.escape(str(episode["episode_id"]))
    out = [f'<svg class="fig" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {WIDTH_PX} {HEIGHT_PX}" '
           f'width="{WIDTH_PX}" height="{HEIGHT_PX}" font-family="sans-serif" font-size="10" role="img">'
           f"<title>{title} plots</title>"
           f'<text x="{WIDTH_PX / 2}" y="16" text-anchor="middle" font-size="12">{title}</text>']
    xticks = nice_ticks(*xlim)
    for k, ((label, col), box, ylim) in enumerate(zip(PANELS, BOXES, ylims)):
        ax = _Axes(box, xlim, ylim)
        yticks = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0] if col == "probability" else nice_ticks(*ylim)
        grid = "".join(f"M{ax.x0:.1f} {ax.py(v):.1f}h{ax.w:.1f}" for v in yticks)
        grid += "".join(f"M{ax.px(v):.1f} {ax.y0:.1f}v{ax.h:.1f}" for v in xticks)
        out.append(f'<rect x="{ax.x0}" y="{ax.y0}" width="{ax.w}" height="{ax.h}" fill="none" stroke="#444"/>'
                   f'<path d="{grid}" stroke="#000" stroke-opacity="0.12"/>')
        out += [f'<text x="{ax.x0 - 4:.1f}" y="{ax.py(v) + 3:.1f}" text-anchor="end">{_fmt(v)}</text>' for v in yticks]
        cy = ax.y0 + ax.h / 2
        out.append(f'<text transform="translate({ax.x0 - 40:.1f} {cy:.1f}) rotate(-90)" text-anchor="middle" '
                   f'font-size="11">{html.escape(label)}</text>')
        if k >= 2:
            out += [f'<text x="{ax.px(v):.1f}" y="{ax.y0 + ax.h + 13:.1f}" text-anchor="middle">{_fmt(v)}</text>'
                    for v in xticks]
            out.append(f'<text x="{ax.x0 + ax.w / 2:.1f}" y="{ax.y0 + ax.h + 27:.1f}" text-anchor="middle" '
                       'font-size="11">time [s]</text>')
        out.append(f'<svg x="{ax.x0}" y="{ax.y0}" width="{ax.w}" height="{ax.h}" overflow="hidden">'
                   f'<g transform="translate({-ax.x0} {-ax.y0})" fill="none">')
        if col == "probability":
            brake = data["intervention"]["brake_demand_ms2"]
            blim = (0.0, max(1.0, float(np.nanmax(brake, initial=0.0)) * 1.15))
            out.append(f'<path d="{ax.path(data["intervention"]["time_s"], brake, blim, steps=True)}" '
                       f'stroke="{_BRAKE}" stroke-opacity="0.6" stroke-width="1"/>')
        for run in RUNS:
            if not (col == "probability" and run == "baseline"):
                out.append(f'<path d="{ax.path(data[run]["time_s"], data[run][col])}" {_STYLE[run]}/>')
        for key, colour, _ in _MARKS:
            if episode.get(key) is not None:
                out.append(f'<path d="M{ax.px(episode[key]):.1f} {ax.y0:.1f}v{ax.h:.1f}" stroke="{colour}" '
                           'stroke-width="1.2" stroke-dasharray="1.5 2"/>')
        for run, colour in _HIT.items():
            at = (episode["baseline"] if run == "baseline" else episode).get("collision_time_s")
            if at is not None:
                x = ax.px(at)
                out.append(f'<path d="M{x:.1f} {ax.y0:.1f}v{ax.h:.1f}" stroke="{colour}" stroke-opacity="0.6" '
                           'stroke-width="0.8"/>')
        out.append("</g></svg>")
        for run, colour in _HIT.items():  # the crosses sit on the time axis, outside the clipped plot area
            at = (episode["baseline"] if run == "baseline" else episode).get("collision_time_s")
            if at is not None:
                x, y = ax.px(at), ax.y0 + ax.h
                out.append(f'<path d="M{x - 4:.1f} {y - 4:.1f}l8 8m0 -8l-8 8" stroke="{colour}" stroke-width="2"/>')
        if col in ("gap_m", "ttc_s") and not any(np.isfinite(data[r][col]).any() for r in RUNS):
            note = "no in-path lead" if col == "gap_m" else "never closing"
            out.append(f'<text x="{ax.x0 + ax.w / 2:.1f}" y="{cy:.1f}" text-anchor="middle" fill="#808080">{note}</text>')
        if col == "probability":
            bticks = nice_ticks(*blim)
            bax = _Axes(box, xlim, blim)
            out += [f'<text x="{ax.x0 + ax.w + 4:.1f}" y="{bax.py(v) + 3:.1f}" fill="{_BRAKE}">{_fmt(v)}</text>'
                    for v in bticks]
            out.append(f'<text transform="translate({ax.x0 + ax.w + 40:.1f} {cy:.1f}) rotate(90)" '
                       f'text-anchor="middle" fill="{_BRAKE}">brake demand [m/s²]</text>')
    out.append("</svg>")
    return "".join(out)


def key_svg() -> str:
    """The key of the episode figures, drawn once per report."""
    items = [(_STYLE["baseline"], "baseline (no intervention)"), (_STYLE["intervention"], "intervention")]
    items += [(f'stroke="{c}" stroke-width="1.2" stroke-dasharray="1.5 2"', name) for _, c, name in _MARKS]
    items += [(f'stroke="{_BRAKE}" stroke-opacity="0.6" stroke-width="1"', "brake demand (right axis)")]
    out = [f'<svg class="key" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {WIDTH_PX} 22" width="{WIDTH_PX}" '
           'height="22" font-family="sans-serif" font-size="10" role="img"><title>key to the episode plots</title>']
    x = 10.0
    for style, name in items:
        out.append(f'<path d="M{x:.0f} 11h24" {style} fill="none"/><text x="{x + 28:.0f}" y="14">{name}</text>')
        x += 34 + 5.6 * len(name)
    out.append(f'<path d="M{x:.0f} 7l8 8m0 -8l-8 8" stroke="#000" stroke-width="2"/>'
               f'<text x="{x + 12:.0f}" y="14">contact (grey: baseline)</text></svg>')
    return "".join(out)

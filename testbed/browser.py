"""Headless Chromium as a measuring instrument for ``report.html``: how long a page takes to open and how its
tables lay out at a given window width (the report's tests and ``bench/report.py``; nothing at run time).

Chromium (Debian's ``chromium``) is found on ``PATH``; :func:`chromium` is None without it. The page is opened from a
copy with a small script appended that, once the page has loaded, writes its measurements into the DOM, which
``--dump-dom`` prints: no driver library is needed.
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")

_PROBE = """<script>
window.addEventListener("load", () => {
  const vw = document.documentElement.clientWidth;
  const tables = [...document.querySelectorAll("table")].slice(0, %(tables)d).map((t) => {
    const box = t.parentElement, style = getComputedStyle(box);
    const scrolls = ["auto", "scroll"].includes(style.overflowX) && box.scrollWidth > box.clientWidth;
    return {table_right_px: t.getBoundingClientRect().right, box_right_px: box.getBoundingClientRect().right,
            table_width_px: t.scrollWidth, box_width_px: box.clientWidth, scrolls: scrolls};
  });
  document.body.setAttribute("data-probe", JSON.stringify({
    load_ms: performance.now(), viewport_px: vw, page_width_px: document.documentElement.scrollWidth,
    tables: tables}));
});
</script>"""


def chromium() -> str | None:
    """The Chromium executable on ``PATH``, or None."""
    return next((path for name in CANDIDATES if (path := shutil.which(name))), None)


@dataclass(frozen=True)
class PageProbe:
    """What a page measured in the browser.

    :param wall_s: the browser's whole run: start, open, lay out, dump [s]
    :param load_ms: the page's own time from navigation to its load event [ms]
    :param viewport_px: the window's layout width [px]
    :param page_width_px: the page's scroll width (> ``viewport_px``: the page itself runs off its right edge)
    :param tables: per table (first ``tables``): its right edge, its box's right edge, both widths, whether its box
        scrolls sideways
    """

    wall_s: float
    load_ms: float
    viewport_px: int
    page_width_px: int
    tables: tuple[dict, ...]


def probe_page(page: Path, width_px: int = 1300, height_px: int = 900, tables: int = 3,
               timeout_s: float = 120.0) -> PageProbe:
    """Open ``page`` (a copy with the probe script) in headless Chromium at ``width_px`` × ``height_px``.

    :raises RuntimeError: without Chromium, or when it prints no measurement
    """
    exe = chromium()
    if exe is None:
        raise RuntimeError("no chromium on PATH (Debian: apt-get install chromium)")
    text = Path(page).read_text(encoding="utf-8")
    probe = _PROBE % {"tables": tables}
    text = text.replace("</body>", probe + "</body>") if "</body>" in text else text + probe
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "page.html"
        copy.write_text(text, encoding="utf-8")
        cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-extensions",
               f"--user-data-dir={Path(tmp) / 'profile'}", f"--window-size={width_px},{height_px}",
               "--hide-scrollbars", "--dump-dom", copy.as_uri()]
        start = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, check=False)
        wall = time.perf_counter() - start
    found = re.search(r'data-probe="([^"]*)"', done.stdout)
    if not found:
        raise RuntimeError(f"chromium printed no measurement (exit {done.returncode}): {done.stderr.strip()[-300:]}")
    data = json.loads(html.unescape(found.group(1)))
    return PageProbe(wall, float(data["load_ms"]), int(data["viewport_px"]), int(data["page_width_px"]),
                     tuple(data["tables"]))

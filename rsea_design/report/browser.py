"""Open a report in headless Chromium: every image loaded, every in-page link resolves, no
absolute path in the visible text, no console errors; screenshot.

Dependency-light: only the ``chromium`` binary (Debian package ``chromium``) and
the standard library. The page is not changed: a copy with a small probe script
(loaded first, in ``<head>``) records the load status of every ``<img>``
(``naturalWidth``), every error event and every ``console.error`` call, and
writes them as JSON into the DOM, which ``--dump-dom`` prints. The screenshot
is taken of the original report at its full height.
"""

from __future__ import annotations

import base64
import dataclasses
import html as _html
import json
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..errors import InputError

CHROMIUM_CANDIDATES = ("/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome")

#: flags of every launch (no network services, no GPU, fresh profile added per launch)
BASE_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--hide-scrollbars", "--allow-file-access-from-files")

_PROBE = r"""<script>
(function () {
  var errors = [];
  window.addEventListener("error", function (e) {
    var t = e.target || {};
    errors.push(t.tagName ? ("resource failed: " + (t.src || t.href || t.tagName).slice(0, 120))
                          : ("error: " + e.message));
  }, true);
  var ce = console.error;
  console.error = function () { errors.push("console.error: " + Array.prototype.join.call(arguments, " ")); ce.apply(console, arguments); };
  window.addEventListener("load", function () {
    var imgs = Array.prototype.map.call(document.images, function (im) {
      return {alt: im.alt, complete: im.complete, naturalWidth: im.naturalWidth, naturalHeight: im.naturalHeight,
              width: im.getBoundingClientRect().width};
    });
    var links = Array.prototype.map.call(document.querySelectorAll('a[href^="#"]'), function (a) {
      var id = decodeURIComponent(a.getAttribute("href").slice(1));
      return {href: id, resolves: !!document.getElementById(id)};
    });
    var text = document.body.innerText;
    var pre = document.createElement("pre");
    pre.id = "rsea-probe";
    pre.textContent = JSON.stringify({images: imgs, errors: errors, links: links,
      abs_paths: (text.match(/(^|[\s(:,"'=])\/(?:[\w.+@-]+\/)+[\w.+@-]*/g) || []).slice(0, 20),
      height: Math.max(document.body.scrollHeight, document.documentElement.scrollHeight),
      scroll_width: document.documentElement.scrollWidth, client_width: document.documentElement.clientWidth});
    document.body.appendChild(pre);
  });
})();
</script>"""


@dataclasses.dataclass
class BrowserCheck:
    """What Chromium saw: per-image status, errors, page height, screenshot path."""

    images: list[dict]
    errors: list[str]
    console: list[str]
    height_px: int
    screenshot: Path | None
    #: every in-page link ``{"href": id, "resolves": bool}`` (the table of contents)
    links: list[dict] = dataclasses.field(default_factory=list)
    #: absolute paths found in the page's visible text
    abs_paths: list[str] = dataclasses.field(default_factory=list)
    #: the page's width and the window's [CSS px]: wider than the window scrolls sideways
    scroll_width_px: int = 0
    client_width_px: int = 0

    @property
    def broken_images(self) -> list[dict]:
        return [im for im in self.images if not im.get("complete") or im.get("naturalWidth", 0) <= 0]

    @property
    def broken_links(self) -> list[str]:
        """In-page anchors (``href="#id"``) with no element of that id."""
        return [ln["href"] for ln in self.links if not ln.get("resolves")]


def find_chromium() -> str | None:
    """Path of a Chromium binary, or None."""
    for c in CHROMIUM_CANDIDATES:
        if os.access(c, os.X_OK):
            return c
    return shutil.which("chromium")


def _launch(binary: str, args: list[str], timeout_s: float) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix="rsea-chromium-") as profile:
        cmd = [binary, *BASE_FLAGS, f"--user-data-dir={profile}", *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s,
                              env={**os.environ, "HOME": profile})


def check_report(html_path: str | Path, screenshot: str | Path | None = None, width_px: int = 1280,
                 timeout_s: float = 90.0, binary: str | None = None) -> BrowserCheck:
    """Load ``html_path`` in headless Chromium and report what it saw.

    Parameters
    ----------
    html_path : str or Path
        The report.
    screenshot : str or Path, optional
        Where to save a full-page PNG screenshot (default: none).
    width_px : int
        Window width.
    timeout_s : float
        Per launch.
    binary : str, optional
        The Chromium executable (default: :func:`find_chromium`).

    Raises
    ------
    InputError
        No report file, no Chromium, or Chromium printed no DOM.
    """
    html_path = Path(html_path).resolve()
    if not html_path.is_file():
        raise InputError(f"{html_path}: no such report")
    binary = binary or find_chromium()
    if binary is None:
        raise InputError("no Chromium found (looked for " + ", ".join(CHROMIUM_CANDIDATES) +
                         "); install the Debian package 'chromium'")
    text = html_path.read_text(encoding="utf-8")
    low = text.lower()
    i = low.find("<head>")
    probed = (text[: i + 6] + _PROBE + text[i + 6:]) if i >= 0 else _PROBE + text
    with tempfile.TemporaryDirectory(prefix="rsea-probe-") as tmp:
        probe_file = Path(tmp) / html_path.name
        probe_file.write_text(probed, encoding="utf-8")
        proc = _launch(binary, ["--enable-logging=stderr", "--v=0", "--virtual-time-budget=10000",
                                f"--window-size={width_px},900", "--dump-dom",
                                probe_file.as_uri()], timeout_s)
    dom = proc.stdout
    start = dom.find('<pre id="rsea-probe">')
    if start < 0:
        raise InputError(f"{html_path}: Chromium printed no probe result (exit {proc.returncode}); "
                         f"stderr: {proc.stderr.strip()[-500:]}")
    end = dom.find("</pre>", start)
    data = json.loads(_html.unescape(dom[start + len('<pre id="rsea-probe">'):end]))
    console = [ln for ln in proc.stderr.splitlines() if ":CONSOLE(" in ln or "Uncaught" in ln]
    shot = None
    if screenshot is not None:
        shot = Path(screenshot).resolve()
        height = max(int(data.get("height", 900)), 200)
        _launch(binary, [f"--screenshot={shot}", f"--window-size={width_px},{height}",
                         "--virtual-time-budget=10000", html_path.as_uri()], timeout_s)
        if not shot.is_file():
            raise InputError(f"{html_path}: Chromium wrote no screenshot to {shot}")
    return BrowserCheck(images=data.get("images", []), errors=data.get("errors", []),
                        console=console, height_px=int(data.get("height", 0)), screenshot=shot,
                        links=data.get("links", []),
                        abs_paths=[p.strip(" (:,\"'=") for p in data.get("abs_paths", [])],
                        scroll_width_px=int(data.get("scroll_width", 0)),
                        client_width_px=int(data.get("client_width", 0)))


#: matplotlib writes an SVG text (fonttype "path") as glyphs under ``scale(size/100 -size/100)``
_SVG_TEXT = re.compile(r"scale\(([0-9.]+) -([0-9.]+)\)")
_SVG_VIEWBOX = re.compile(r'viewBox="0 0 ([0-9.]+) ([0-9.]+)"')
_IMG = re.compile(r'<img src="data:image/svg\+xml;base64,([A-Za-z0-9+/=]+)" alt="([^"]*)"')


def svg_font_sizes(svg: str) -> tuple[float, list[float]]:
    """``(viewBox width, font sizes)`` of a matplotlib SVG, both in its units (pt).

    >>> svg_font_sizes('<svg viewBox="0 0 360 200"><g transform="translate(1 2) scale(0.09 -0.09)">')
    (360.0, [9.0])
    """
    m = _SVG_VIEWBOX.search(svg)
    if m is None:
        raise InputError("an SVG without a viewBox: not matplotlib's")
    return float(m.group(1)), [100 * float(a) for a, _ in _SVG_TEXT.findall(svg)]


def shown_font_pt(html_text: str, check: BrowserCheck) -> dict[str, float]:
    """The smallest text of each SVG figure of the page as the browser showed it [pt]:
    its size in the SVG times the width the figure was shown at over its own width.

    ``check`` gives each image's shown width (by its ``alt``, the figure's name)."""
    shown = {im["alt"]: float(im.get("width", 0)) for im in check.images}
    out = {}
    for b64, alt in _IMG.findall(html_text):
        width, sizes = svg_font_sizes(base64.b64decode(b64).decode("utf-8"))
        if sizes and alt in shown:
            out[alt] = min(sizes) * shown[alt] / (width * 4 / 3) if width else 0.0
    return out

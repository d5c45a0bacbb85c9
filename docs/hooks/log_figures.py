"""MkDocs hook: the your-actuator page's figures, drawn at build time from the shipped bench logs.

Each is :func:`rsea_design.report.figures_identify.fig_log` of one log in ``data/logs/`` (what a
good log of that experiment looks like), added to the site as ``guide/images/log_<name>.png``;
the page links them, so a missing one fails ``mkdocs build --strict``.
"""

from __future__ import annotations

import io
from pathlib import Path

from mkdocs.structure.files import File

from rsea_design.io import read_log
from rsea_design.report.figures_identify import fig_log

#: figure name -> (log file in data/logs, columns drawn)
LOGS = {
    "friction": ("friction.csv", ("tau_m", "theta_m")),
    "inertia": ("inertia.csv", ("tau_m", "theta_m")),
    "spring": ("spring.csv", ("tau_m", "tau_o", "theta_m")),
    "closed_loop_frf": ("closed_loop_frf_0.4Nm.csv", ("tau_d", "tau_o")),
    "walking": ("walking.csv", ("theta_h", "contact", "tau_d", "tau_o")),
}


def _png(name: str, root: Path) -> bytes:
    file, cols = LOGS[name]
    log = read_log(root / "data" / "logs" / file)
    fig = fig_log(log, cols, title=f"{name}: data/logs/{file} (the bench)")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return buf.getvalue()


def on_files(files, config):
    """Add the log figures to the site."""
    root = Path(config["docs_dir"]).resolve().parent
    for name in LOGS:
        files.append(File.generated(config, f"guide/images/log_{name}.png", content=_png(name, root)))
    return files

"""Fixtures: a small sine-dwell log and a study folder around it."""

import numpy as np
import pytest

from rsea_design.io import Log, write_log


def dwell_log(path, gain=1.0):
    """A noise-free sine-dwell log of a first-order lag 1/(1 + s/50) (closed form)."""
    dt = 1e-3
    ws = [2.0, 20.0]
    t = np.arange(0, 8, dt)
    u = np.zeros_like(t)
    y = np.zeros_like(t)
    starts, ends = [], []
    for i, w in enumerate(ws):
        a = 4.0 * i
        sel = (t >= a) & (t < a + 4)
        u[sel] = 0.4 * np.sin(w * t[sel])
        g = gain / (1 + 1j * w / 50)
        y[sel] = 0.4 * abs(g) * np.sin(w * t[sel] + np.angle(g))
        per = 2 * np.pi / w
        starts.append(a)
        ends.append(a + per * np.floor(3.9 / per))
    meta = {"input": "tau_d", "output": "tau_o", "amplitude_Nm": "0.4",
            "dwell_w_rad_s": " ".join(f"{w:.17g}" for w in ws),
            "dwell_start_s": " ".join(f"{s:.17g}" for s in starts),
            "dwell_end_s": " ".join(f"{e:.17g}" for e in ends)}
    write_log(path, Log({"t": t, "tau_d": u, "tau_o": y}, meta))
    return path


@pytest.fixture
def study_dir(tmp_path):
    d = tmp_path / "study"
    d.mkdir()
    dwell_log(d / "dwell.csv")
    return d


def synthetic_frfs(d, n=30, w_max_exp=2.7):
    """Write g0.csv, g1.csv: the [TMECH12] closed-loop FRFs at 0.2 and 1.0 N m (synthetic model)."""
    from rsea_design.io import write_frf
    from rsea_design.uncertainty.synthetic import tmech12_closed_loop_frfs

    for i, f in enumerate(tmech12_closed_loop_frfs(np.logspace(0, w_max_exp, n), amplitudes_Nm=(0.2, 1.0))):
        write_frf(d / f"g{i}.csv", f)

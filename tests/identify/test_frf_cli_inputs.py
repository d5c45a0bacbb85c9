"""`rsea-design frf` on the wrong kind of input: one line on stderr, exit 2, nothing written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rsea_design.cli import main
from rsea_design.errors import InputError
from rsea_design.identify.frf import frf_from_file_or_log
from rsea_design.io import Frf, Log, write_frf, write_log


def _open_loop_log(tmp_path: Path) -> Path:
    # 1000 samples at 1 kHz of a random torque and a made-up angle: only the format matters here
    rng = np.random.default_rng(0)
    t = np.arange(1000) * 1e-3
    tau = rng.standard_normal(t.size)
    log = Log({"t": t, "tau_m": tau, "theta_m": np.cumsum(np.cumsum(tau)) * 1e-6}, {}, "")
    return write_log(tmp_path / "ol.csv", log)


def test_an_frf_file_is_refused_as_a_log(tmp_path, capsys):
    frf = write_frf(tmp_path / "g.csv", Frf(np.array([1.0, 2.0, 4.0]), np.array([1, 1j, -1]),
                                             None, {}, ""))
    assert main(["frf", str(frf), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is an FRF file" in err and "not a log" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("n", [0, 3])
def test_period_samples_below_4_is_refused(tmp_path, capsys, n):
    log = _open_loop_log(tmp_path)
    assert main(["frf", str(log), "--out", str(tmp_path / "out"), "--period-samples", str(n)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"period_samples: found {n}, expected at least 4" in err
    with pytest.raises(InputError, match=r"period_samples: found 0, expected at least 4"):
        frf_from_file_or_log(log, period_samples=0)

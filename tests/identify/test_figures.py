"""Each identification figure renders to a PNG from its result object."""

from pathlib import Path

import numpy as np

from rsea_design.bench import run_experiment
from rsea_design.identify import (fit_friction_map_files, fit_two_mass, friction_regression,
                                  identify_inertia, identify_spring, mean_periodic_frf)
from rsea_design.io import Log
from rsea_design.report import figures_identify as FI

ROOT = Path(__file__).resolve().parents[2] / "data" / "real"


def _save(fig, path):
    fig.savefig(path, dpi=60)
    assert path.stat().st_size > 5000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_figures_render_png(tmp_path):
    fr = friction_regression(run_experiment("friction", seed=1, level_s=0.6))
    _save(FI.fig_friction_law(fr), tmp_path / "friction.png")
    fm = fit_friction_map_files(ROOT / "friction" / "tro2021" / "driveNo1" / "steady_state" / "0.096kg")
    _save(FI.fig_friction_map(fm), tmp_path / "map.png")
    _save(FI.fig_open_loop_frf(identify_inertia(run_experiment("inertia", seed=1))), tmp_path / "frf.png")
    _save(FI.fig_spring(identify_spring(run_experiment("spring", seed=1))), tmp_path / "spring.png")
    d = np.loadtxt(ROOT / "frf" / "motorbench_flexible_coupling" / "MultisineTypeA_timeseries.csv",
                   delimiter=",", skiprows=1)
    frf = mean_periodic_frf(Log({"t": d[:, 0], "i_m": d[:, 2], "theta_m": d[:, 3]}), "i_m", "theta_m", 2500,
                            lines=np.arange(11, 251), drop_last=True)
    _save(FI.fig_two_mass(fit_two_mass(frf, (2 * np.pi * 11, 2 * np.pi * 150))), tmp_path / "two_mass.png")

"""Friction law from a steady-state friction map (constant-speed runs).

Each constant-speed run gives one point (mean speed w_i, mean torque tau_i,
its scatter s_i), as a Maxon EPOS export provides (read with
:func:`rsea_design.io.importers.steady_state_map`). At constant speed the
inertia plays no part, so the map identifies the friction law only:

- bias + Coulomb + viscous, tau = a1 + a2 sgn(w) + a3 w ([JMD11] eq. 2), by
  feasible weighted least squares: the variance of run i is modelled as
  lambda s_i^2 + tau^2 (its own scatter, scaled, plus a run-to-run error common to
  all runs), lambda and tau fitted to the leverage-corrected squared residuals of
  ordinary least squares (non-negative least squares), standard errors from the HC3
  sandwich (valid when that variance model is wrong). A run's scatter is a noisy
  estimate of the error of its mean and the runs of a real map differ more than
  their scatter says, so plain weights 1/s_i^2 can move the estimate by several
  standard errors; the choice was made on simulated maps with known truth
  (``tests/identify/test_friction_map.py``). Plain WLS (1/s_i^2) and OLS (HC3) are
  reported beside it (``alternatives``);
- optionally the Stribeck extension
  tau = a1 + (a2 + (a_s - a2) exp(-(w/w_s)^2)) sgn(w) + a3 w
  (scipy ``least_squares`` from several starting w_s), *chosen* only when it
  lowers the RMS residual by at least 25 % and an F test of the two extra
  parameters gives p < 0.01. Both fits are reported, with the rule.

:func:`predict_runs` checks a fitted law on other runs (e.g. start-stop speed
profiles): the quasi-static friction torque at the measured speed against the
measured torque, over the samples in motion.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy import stats
from scipy.optimize import least_squares, nnls

from ..errors import IdentificationError, InputError
from ..io import Log, read_log
from ..io.importers import detect_kind, import_file, steady_state_map
from ..limits import load_json_file
from ..models.friction import resistive_torque, stribeck_torque
from ..results import Result
from .friction import identify_friction

#: the selection rule of the Stribeck extension, as reported
STRIBECK_RULE = ("Stribeck chosen when it lowers the RMS residual by >= 25 % and the F test of its "
                 "2 extra parameters gives p < 0.01")


@dataclasses.dataclass(frozen=True)
class StribeckFit(Result):
    """The Stribeck extension of a friction map fit (a_s breakaway level, w_s Stribeck speed)."""

    kind = "stribeck_fit"
    a1_Nm: float
    a2_Nm: float
    a3_Nm_s_per_rad: float
    as_Nm: float
    ws_rad_s: float
    stderr: dict[str, float]
    rms_residual_Nm: float
    f_statistic: float
    p_value: float

    def torque(self, w):
        """The fitted law at speeds w [rad/s] (true sign)."""
        return stribeck_torque(np.asarray(w, float), self.a1_Nm, self.a2_Nm, self.a3_Nm_s_per_rad,
                               self.as_Nm, self.ws_rad_s)


@dataclasses.dataclass(frozen=True)
class FrictionMapFit(Result):
    """Friction law fitted to a steady-state map.

    ``a1_Nm``, ``a2_Nm``, ``a3_Nm_s_per_rad`` and ``stderr`` are the
    bias/Coulomb/viscous fit; ``stribeck`` the extension (or None when not
    asked); ``chosen`` says which law the rule :data:`STRIBECK_RULE` picks.
    ``rms_residual_percent_of_coulomb`` is 100 rms / |a2| of the linear law.
    ``speed_rad_s``, ``torque_Nm``, ``torque_std_Nm`` hold the map (one point per run).
    """

    kind = "friction_map_fit"
    #: friction bias a1 [N m]
    a1_Nm: float
    #: Coulomb friction a2 [N m]
    a2_Nm: float
    #: viscous friction a3 [N m s/rad]
    a3_Nm_s_per_rad: float
    stderr: dict[str, float]
    #: RMS of the runs' mean torque minus the chosen law [N m]
    rms_residual_Nm: float
    #: that RMS in % of a2
    rms_residual_percent_of_coulomb: float
    #: coefficient of determination of the chosen law
    r2: float
    #: constant-speed runs of the map
    n_runs: int
    #: the law chosen (coulomb_viscous or stribeck)
    chosen: str
    rule: str
    stribeck: StribeckFit | None
    speed_rad_s: tuple[float, ...]
    torque_Nm: tuple[float, ...]
    torque_std_Nm: tuple[float, ...]
    source: str = ""
    #: how the map was fitted
    method: str = "steady_state_map"
    #: the regression's weighting (fgls: feasible GLS)
    weighting: str = "fgls"
    variance_model: dict[str, float] = dataclasses.field(default_factory=dict)
    alternatives: dict[str, dict] = dataclasses.field(default_factory=dict)

    def torque(self, w, law: str | None = None):
        """The fitted friction torque at speeds w [rad/s]; ``law`` default the chosen one."""
        law = law or self.chosen
        if law == "stribeck":
            if self.stribeck is None:
                raise InputError("law 'stribeck': this fit has no Stribeck extension")
            return self.stribeck.torque(w)
        return resistive_torque(np.asarray(w, float), self.a1_Nm, self.a2_Nm, self.a3_Nm_s_per_rad)

    def summary(self) -> dict:
        """The CLI's JSON: a1, a2, a3, IE (None: a map does not identify it), stderr, rms_residual, method."""
        se = self.stderr
        out = {"a1": self.a1_Nm, "a2": self.a2_Nm, "a3": self.a3_Nm_s_per_rad, "IE": None,
               "stderr": {"a1": se["a1_Nm"], "a2": se["a2_Nm"], "a3": se["a3_Nm_s_per_rad"], "IE": None},
               "rms_residual": self.rms_residual_Nm, "method": self.method,
               "units": {"a1": "N m", "a2": "N m", "a3": "N m s/rad", "rms_residual": "N m"},
               "note": "a steady-state map (constant speeds) does not identify the inertia",
               "rms_residual_percent_of_coulomb": self.rms_residual_percent_of_coulomb,
               "n_runs": self.n_runs, "chosen": self.chosen, "rule": self.rule, "source": self.source,
               "weighting": self.weighting, "variance_model": dict(self.variance_model),
               "alternatives": {k: dict(v) for k, v in self.alternatives.items()}}
        if self.stribeck is not None:
            s = self.stribeck
            out["stribeck"] = {"a1": s.a1_Nm, "a2": s.a2_Nm, "a3": s.a3_Nm_s_per_rad, "as": s.as_Nm,
                               "ws": s.ws_rad_s, "stderr": s.stderr, "rms_residual": s.rms_residual_Nm,
                               "p_value": s.p_value}
        return out


@dataclasses.dataclass(frozen=True)
class RunPrediction(Result):
    """A fitted friction law checked on a run: quasi-static torque at the measured speed."""

    kind = "friction_run_prediction"
    source: str
    law: str
    n_samples: int
    rms_error_Nm: float
    rms_measured_Nm: float
    error_percent: float
    max_abs_error_Nm: float
    speed_threshold_rad_s: float


def _as_arrays(speed, torque, torque_std):
    w = np.asarray(speed, float).ravel()
    tau = np.asarray(torque, float).ravel()
    if w.size != tau.size:
        raise InputError(f"friction map: {w.size} speeds and {tau.size} torques; expected equal counts")
    if torque_std is None:
        s = np.ones_like(w)
    else:
        s = np.asarray(torque_std, float).ravel()
        if s.size != w.size:
            raise InputError(f"friction map: {s.size} torque_std values for {w.size} runs")
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(tau))):
        raise InputError("friction map: non-finite speed or torque")
    pos = s[np.isfinite(s) & (s > 0)]
    floor = float(np.median(pos)) * 1e-3 if pos.size else 1.0
    s = np.where(np.isfinite(s) & (s > 0), s, floor)
    return w, tau, np.maximum(s, floor)


def fit_friction_map(speed_rad_s, torque_Nm, torque_std_Nm=None, stribeck: bool = True,
                     source: str = "") -> FrictionMapFit:
    """Fit bias, Coulomb and viscous terms (and optionally Stribeck) to a steady-state map.

    Parameters
    ----------
    speed_rad_s, torque_Nm : array_like
        Mean speed and torque of each constant-speed run.
    torque_std_Nm : array_like, optional
        Scatter of the torque within each run; default equal. It enters the variance model
        lambda std^2 + tau^2 of the weights (module docstring); plain 1/std^2 weights are
        reported in ``alternatives["wls"]``.
    stribeck : bool
        Also fit the Stribeck extension and apply :data:`STRIBECK_RULE`.
    source : str
        Where the map came from (reported).

    Returns
    -------
    FrictionMapFit

    Examples
    --------
    >>> w = np.array([-4.0, -2.0, -1.0, 1.0, 2.0, 4.0])
    >>> fit = fit_friction_map(w, 0.1 + 0.5 * np.sign(w) + 0.02 * w, stribeck=False)
    >>> round(fit.a1_Nm, 9), round(fit.a2_Nm, 9), round(fit.a3_Nm_s_per_rad, 9)
    (0.1, 0.5, 0.02)
    """
    w, tau, s = _as_arrays(speed_rad_s, torque_Nm, torque_std_Nm)
    name = source or "friction map"
    npos, nneg = int(np.sum(w > 0)), int(np.sum(w < 0))
    if npos < 2 or nneg < 2:
        which = "positive" if npos >= nneg else "negative"
        raise IdentificationError(
            f"{name}: {npos} run(s) at positive and {nneg} at negative speed; the map covers the {which} "
            "direction only: missing excitation, runs in both directions (at least 2 speeds each) "
            "are needed to tell the Coulomb term a2 from the bias a1 and the viscous term a3")
    a = np.column_stack([np.ones_like(w), np.sign(w), w])
    n = w.size
    coef_ols, se_ols, r_ols, lev = _wls_hc3(a, tau, np.ones(n))
    # variance model lambda s^2 + tau^2 from the leverage-corrected squared OLS residuals
    e2 = r_ols**2 / np.maximum(1.0 - lev, 1e-6)
    m = np.column_stack([s**2, np.ones(n)])
    cs = np.linalg.norm(m, axis=0)
    x, _ = nnls(m / cs, e2)
    x = x / cs
    v = m @ x
    if not np.mean(v) > 0:
        v = np.ones(n)
    v = np.maximum(v, 1e-3 * float(np.mean(v)))
    coef, se, r, _ = _wls_hc3(a, tau, 1.0 / v)
    coef_wls, se_wls, _, _ = _wls_hc3(a, tau, 1.0 / s**2, model_based=True)
    lam, tau_common = float(x[0]), float(np.sqrt(x[1]))

    def alt(c, e, note):
        return {"a1": float(c[0]), "a2": float(c[1]), "a3": float(c[2]),
                "stderr": {"a1": float(e[0]), "a2": float(e[1]), "a3": float(e[2])}, "note": note}

    alternatives = {"wls": alt(coef_wls, se_wls, "weights 1/torque_std^2, stderr sigma^2 (A^T W A)^-1"),
                    "ols": alt(coef_ols, se_ols, "equal weights, HC3 sandwich stderr")}
    wt = 1.0 / np.sqrt(v)
    rms = float(np.sqrt(np.mean(r**2)))
    ss_tot = float(np.sum((tau - tau.mean()) ** 2))
    r2 = 1 - float(np.sum(r**2)) / ss_tot if ss_tot > 0 else float("nan")
    st = _fit_stribeck(w, tau, 1.0 / wt, coef, rms, n) if stribeck and n > 5 else None
    chosen = "coulomb_viscous"
    if st is not None and st.rms_residual_Nm <= 0.75 * rms and st.p_value < 0.01:
        chosen = "stribeck"
    return FrictionMapFit(
        a1_Nm=float(coef[0]), a2_Nm=float(coef[1]), a3_Nm_s_per_rad=float(coef[2]),
        stderr={"a1_Nm": float(se[0]), "a2_Nm": float(se[1]), "a3_Nm_s_per_rad": float(se[2])},
        rms_residual_Nm=rms, rms_residual_percent_of_coulomb=100 * rms / abs(coef[1]) if coef[1] else
        float("inf"), r2=r2, n_runs=int(n), chosen=chosen, rule=STRIBECK_RULE, stribeck=st,
        speed_rad_s=tuple(map(float, w)), torque_Nm=tuple(map(float, tau)),
        torque_std_Nm=tuple(map(float, s)), source=source, weighting="fgls",
        variance_model={"lambda": lam, "tau_Nm": tau_common}, alternatives=alternatives)


def _wls_hc3(a: np.ndarray, y: np.ndarray, wts: np.ndarray, model_based: bool = False):
    """Weighted least squares with weights ``wts``: (coef, stderr, residual, leverage).

    stderr: the HC3 sandwich (B M B with B = (A^T W A)^-1 and M the sum of
    (w_i r_i / (1 - h_ii))^2 a_i a_i^T); ``model_based``: s^2 (A^T W A)^-1 instead.
    """
    sw = np.sqrt(wts)
    aw = a * sw[:, None]
    coef, *_ = np.linalg.lstsq(aw, y * sw, rcond=None)
    r = y - a @ coef
    bread = np.linalg.pinv(aw.T @ aw)
    lev = np.sum((aw @ bread) * aw, axis=1)
    if model_based:
        s2 = float(np.sum(wts * r**2)) / max(y.size - a.shape[1], 1)
        cov = s2 * bread
    else:
        u = (wts * r / np.maximum(1.0 - lev, 1e-6))[:, None] * a
        cov = bread @ (u.T @ u) @ bread
    return coef, np.sqrt(np.abs(np.diag(cov))), r, lev


def _fit_stribeck(w, tau, s, lin, rms_lin, n) -> StribeckFit | None:
    wt = 1.0 / s

    def resid(x):
        return (stribeck_torque(w, x[0], x[1], x[2], x[3], x[4]) - tau) * wt

    aw = np.abs(w[w != 0])
    best = None
    for ws0 in np.geomspace(max(aw.min(), 1e-9), aw.max(), 6):
        x0 = np.array([lin[0], lin[1], lin[2], lin[1] * 1.3, ws0])
        # physical bounds: Coulomb, breakaway and viscous terms >= 0, w_s inside the measured range
        lo = [-np.inf, 0.0, 0.0, 0.0, aw.min() * 1e-2]
        hi = [np.inf, np.inf, np.inf, np.inf, aw.max()]
        x0 = np.clip(x0, np.array(lo) + 1e-12 * np.abs(x0), np.array(hi) * (1 - 1e-12))
        try:
            sol = least_squares(resid, x0, bounds=(lo, hi), x_scale="jac", method="trf")
        except ValueError:
            continue
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None:
        return None
    x = best.x
    r = stribeck_torque(w, *x) - tau
    rms = float(np.sqrt(np.mean(r**2)))
    dof = max(n - 5, 1)
    s2 = float(np.sum((r * wt) ** 2)) / dof
    jtj = best.jac.T @ best.jac
    try:
        cov = s2 * np.linalg.inv(jtj)
        se = np.sqrt(np.abs(np.diag(cov)))
    except np.linalg.LinAlgError:
        se = np.full(5, np.inf)
    ssr1 = float(np.sum(((resistive_torque(w, *lin) - tau) * wt) ** 2))
    ssr2 = float(np.sum((r * wt) ** 2))
    f = ((ssr1 - ssr2) / 2) / (ssr2 / dof) if ssr2 > 0 else float("inf")
    p = float(stats.f.sf(f, 2, dof)) if np.isfinite(f) else 0.0
    names = ("a1_Nm", "a2_Nm", "a3_Nm_s_per_rad", "as_Nm", "ws_rad_s")
    return StribeckFit(a1_Nm=float(x[0]), a2_Nm=float(x[1]), a3_Nm_s_per_rad=float(x[2]), as_Nm=float(x[3]),
                       ws_rad_s=float(x[4]), stderr={k: float(v) for k, v in zip(names, se)},
                       rms_residual_Nm=rms, f_statistic=float(f), p_value=p)


def steady_state_files(path_or_paths) -> list[Path]:
    """The EPOS run files of a folder (``*.csv``, sorted) or the given files."""
    if isinstance(path_or_paths, (str, Path)):
        path_or_paths = [path_or_paths]
    files: list[Path] = []
    for p in map(Path, path_or_paths):
        if p.is_dir():
            found = sorted(p.glob("*.csv"))
            if not found:
                raise InputError(f"{p}: folder holds no *.csv steady-state runs")
            files.extend(found)
        elif p.exists():
            files.append(p)
        else:
            raise InputError(f"{p}: no such file or folder")
    return files


def fit_friction_map_files(path_or_paths, stribeck: bool = True) -> FrictionMapFit:
    """Read EPOS steady-state runs (a folder or files) and fit the map (:func:`fit_friction_map`)."""
    files = steady_state_files(path_or_paths)
    m = steady_state_map([str(f) for f in files])
    src = str(Path(files[0]).parent) if len({f.parent for f in files}) == 1 else ", ".join(map(str, files))
    return fit_friction_map(m.speed_rad_s, m.torque_Nm, m.torque_std_Nm, stribeck=stribeck, source=src)


def _read_map_json(path: str):
    """(speed, torque, torque_std or None) of the MAP.json that ``import epos --steady-state`` writes."""
    data = load_json_file(path, "the friction map of 'rsea-design import epos ... --steady-state'")
    if not isinstance(data, dict) or "speed_rad_s" not in data or "torque_Nm" not in data:
        found = sorted(data)[:8] if isinstance(data, dict) else type(data).__name__
        raise InputError(f"{path}: expected a steady-state friction map with keys speed_rad_s and "
                         f"torque_Nm (from 'rsea-design import epos ... --steady-state'), found {found}")
    out = [data.get(k) for k in ("speed_rad_s", "torque_Nm", "torque_std_Nm")]
    for key, val in zip(("speed_rad_s", "torque_Nm", "torque_std_Nm"), out):
        if val is None and key == "torque_std_Nm":
            continue
        if not isinstance(val, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                 for v in val):
            raise InputError(f"{path}: '{key}' is {str(val)[:60]}; expected a list of numbers")
        if len(val) != len(out[0]):
            raise InputError(f"{path}: '{key}' has {len(val)} values for {len(out[0])} speeds; "
                             "expected one per run")
    return out


def _not_constant_speed_runs(files: list[Path]) -> list[str]:
    """The runs whose speed reverses (5th and 95th percentiles of opposite sign): start-stop profiles."""
    found = []
    for f in files:
        try:
            w = np.asarray(import_file("epos", f)["omega_m"], float)
        except Exception:  # noqa: BLE001 - a file that does not read is reported by the fit itself
            continue
        lo, hi = np.percentile(w, [5, 95])
        if lo < 0 < hi and min(-lo, hi) >= 0.25 * max(-lo, hi):
            rest = 100 * float(np.mean(np.abs(w) <= 1e-9))
            found.append(f"{Path(f).name}: {w.min():.3g} to {w.max():.3g} rad/s, at rest {rest:.0f} %")
    return found


def identify_friction_source(paths: str | Sequence[str], method: str = "simulation",
                             stribeck: bool = True):
    """Friction from ``paths`` (``identify friction`` and a study's ``identify.friction``): the
    MAP.json of ``import epos --steady-state`` or a folder / several EPOS runs (a map; start-stop
    runs refused, named), else a friction-test log (``identify_friction`` by ``method``)."""
    paths = [paths] if isinstance(paths, (str, Path)) else [str(p) for p in paths]
    if len(paths) == 1 and Path(paths[0]).suffix.lower() == ".json":
        speed, torque, std = _read_map_json(paths[0])
        return fit_friction_map(speed, torque, std, stribeck=stribeck, source=paths[0])
    if len(paths) > 1 or Path(paths[0]).is_dir() or detect_kind(paths[0]) == "epos":
        if len(paths) == 1 and not Path(paths[0]).is_dir():
            raise InputError(f"{paths[0]}: one EPOS run is one point of a friction map; give the "
                             "folder of constant-speed runs or several run files")
        try:
            return fit_friction_map_files(paths, stribeck=stribeck)
        except IdentificationError:
            moving = _not_constant_speed_runs(steady_state_files(paths))
            if not moving:
                raise
            where = paths[0] if len(paths) == 1 else f"{len(paths)} files"
            raise IdentificationError(
                f"{where}: {len(moving)} run(s) whose speed reverses within the run ({'; '.join(moving)}): "
                "start-stop profiles, not constant-speed runs; a friction map needs one constant speed "
                "per file, in both directions (e.g. a steady_state folder)") from None
    return identify_friction(read_log(paths[0]), method=method)


def predict_runs(fit: FrictionMapFit, log: Log, law: str | None = None,
                 speed_threshold_rad_s: float | None = None) -> RunPrediction:
    """Quasi-static friction torque at the measured speed against the measured torque.

    Parameters
    ----------
    fit : FrictionMapFit
    log : Log
        A run with ``omega_m`` [rad/s] and ``tau_m`` [N m] (e.g. an EPOS start-stop profile).
    law : {"coulomb_viscous", "stribeck"}, optional
        Default the law the fit chose.
    speed_threshold_rad_s : float, optional
        Samples slower than this are at rest (static friction is undefined there) and
        left out; default 5 % of the largest |speed| of the run.
    """
    log.require("omega_m", "tau_m", purpose="a friction-law prediction")
    w = np.asarray(log["omega_m"], float)
    tau = np.asarray(log["tau_m"], float)
    thr = 0.05 * float(np.max(np.abs(w))) if speed_threshold_rad_s is None else float(speed_threshold_rad_s)
    m = np.abs(w) > thr
    if m.sum() < 2:
        raise IdentificationError(f"{log.source or 'log'}: {int(m.sum())} samples faster than {thr:.3g} rad/s;"
                                  " the run never moved, nothing to predict")
    law = law or fit.chosen
    err = np.asarray(fit.torque(w[m], law)) - tau[m]
    rms = float(np.sqrt(np.mean(err**2)))
    rms_meas = float(np.sqrt(np.mean(tau[m] ** 2)))
    return RunPrediction(source=log.source, law=law, n_samples=int(m.sum()), rms_error_Nm=rms,
                         rms_measured_Nm=rms_meas, error_percent=100 * rms / rms_meas if rms_meas else float("inf"),
                         max_abs_error_Nm=float(np.max(np.abs(err))), speed_threshold_rad_s=thr)


def predict_files(fit: FrictionMapFit, paths: Sequence[str | Path], law: str | None = None
                  ) -> list[RunPrediction]:
    """:func:`predict_runs` on EPOS exports (e.g. the ``start_stop`` runs)."""
    return [predict_runs(fit, import_file("epos", [str(p)]), law=law) for p in paths]

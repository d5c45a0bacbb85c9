"""Spring constant from a spring-test log [TMECH12 Fig. 4].

The load cell's output torque ``tau_o`` against the encoder deflection:

- cRSEA [TMECH12]: tau_O = N_S k (theta_M/N_W - theta_S), theta_S = N_S theta_H,
  so the regressor is x = N_S (theta_m/N_W - N_S theta_h) and tau_o = k x;
- RSEA [JMD11]: tau_o = k (theta_m - theta_h), x = theta_m - theta_h.

The gear ratios come from the arguments, else from the given parameter set, else
from the log's parameter set (metadata ``actuator`` naming a shipped set, e.g.
``kong2012_crsea``), else the log's ``truth_n_worm``/``truth_n_spur`` metadata; the
RSEA form only for an RSEA parameter set or ``model="rsea"``. With nothing to go by the fit
is refused, naming what to give. The fit is tau_o = k x + c (c: load-cell offset) by least
squares with sigma^2 (A^T A)^-1 standard errors; the linearity figure is the
largest deviation from the line in % of the measured torque range.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ConfigError, IdentificationError
from ..io import Log
from ..params import CrseaParams, available_params, load_params
from ..results import Result


@dataclasses.dataclass(frozen=True)
class SpringFit(Result):
    """Spring constant k with its standard error, offset and linearity."""

    kind = "spring_fit"
    #: spring constant k [N m/rad]
    k_Nm_per_rad: float
    stderr_k_Nm_per_rad: float
    #: torque at zero deflection [N m]
    offset_Nm: float
    stderr_offset_Nm: float
    #: largest residual in % of the torque range
    linearity_percent: float
    #: RMS of load cell minus line [N m]
    rms_residual_Nm: float
    #: coefficient of determination
    r2: float
    #: samples fitted
    n_samples: int
    deflection_range_rad: tuple[float, float]
    torque_range_Nm: tuple[float, float]
    #: how deflection is computed from the encoders
    model: str
    #: worm gear ratio N_W
    n_worm: float
    #: spur gear ratio N_S
    n_spur: float
    fit_deflection_rad: tuple[float, ...]
    fit_torque_Nm: tuple[float, ...]
    #: the log
    source: str = ""

    def summary(self) -> dict:
        """The CLI's JSON: k, stderr, linearity_percent and diagnostics."""
        return {"k": self.k_Nm_per_rad, "stderr": self.stderr_k_Nm_per_rad,
                "linearity_percent": self.linearity_percent,
                "units": {"k": "N m/rad", "linearity_percent": "% of torque range"},
                "offset_Nm": self.offset_Nm, "rms_residual_Nm": self.rms_residual_Nm, "r2": self.r2,
                "n_samples": self.n_samples, "model": self.model, "source": self.source}


def _ratios(log: Log, n_worm, n_spur, params=None, model: str | None = None):
    """(N_W, N_S) of a cRSEA, or None for the RSEA form; refuses to guess the actuator."""
    name = log.source or "log"
    if model not in (None, "rsea", "crsea"):
        raise ConfigError(f"model: found {model!r}, expected 'rsea' or 'crsea'")
    if params is None:
        act = str(log.metadata.get("actuator", "")).strip()
        if act and act in available_params():
            params = load_params(act)
        elif act and not (n_worm is not None and n_spur is not None) and model is None \
                and "truth_n_worm" not in log.metadata:
            raise ConfigError(f"{name}: metadata actuator: {act!r} is not a shipped parameter set, "
                              "so the gear ratios are unknown; expected the parameter set (--params "
                              "FILE, or the study's actuator) or --n-worm and --n-spur")
    if params is not None:
        if isinstance(params, CrseaParams):
            return (float(n_worm) if n_worm is not None else params.n_worm,
                    float(n_spur) if n_spur is not None else params.n_spur)
        if n_worm is not None or n_spur is not None:
            raise ConfigError(f"{name}: --n-worm/--n-spur given for the RSEA parameter set "
                              f"{params.name!r}; expected them only for a cRSEA")
        return None
    if n_worm is not None and n_spur is not None:
        return float(n_worm), float(n_spur)
    if n_worm is not None or n_spur is not None:
        raise ConfigError(f"{name}: only one of n_worm/n_spur given; expected both (or the "
                          "parameter set)")
    if "truth_n_worm" in log.metadata and "truth_n_spur" in log.metadata:
        try:
            return float(log.metadata["truth_n_worm"]), float(log.metadata["truth_n_spur"])
        except ValueError:
            raise ConfigError(f"{name}: metadata truth_n_worm/truth_n_spur are not numbers") from None
    if model == "rsea":
        return None
    if model == "crsea":
        raise ConfigError(f"{name}: a cRSEA spring test needs its gear ratios; expected the "
                          "parameter set (--params) or --n-worm and --n-spur")
    raise ConfigError(f"{name}: which actuator is this spring test of? The log names none; "
                      "expected the parameter set (--params NAME|FILE), --n-worm and --n-spur "
                      "(a cRSEA: tau_o = N_S k (theta_m/N_W - N_S theta_h)), or --model rsea "
                      "(tau_o = k (theta_m - theta_h))")


def identify_spring(log: Log, n_worm: float | None = None, n_spur: float | None = None,
                    max_points: int = 2000, params=None, model: str | None = None) -> SpringFit:
    """Fit tau_o = k x + c, x the encoder deflection (see the module docstring).

    Parameters
    ----------
    log : Log
        Columns ``tau_o`` [N m], ``theta_m`` [rad] and (optional, 0 if absent) ``theta_h`` [rad].
    n_worm, n_spur : float, optional
        Gear ratios N_W, N_S of a cRSEA (default from ``params``, else the log's parameter set).
    max_points : int
        At most this many (decimated) points are kept for the figure.
    params : RseaParams or CrseaParams, optional
        The actuator's parameter set: a cRSEA gives the ratios, an RSEA the RSEA form.
    model : {"rsea", "crsea"}, optional
        The form when neither the arguments, ``params`` nor the log's metadata give it; with
        nothing to go by the fit is refused (it never guesses: an RSEA form on a cRSEA log
        gives k N_S/N_W on a knee-fixed log).

    Examples
    --------
    >>> th = np.linspace(-1, 1, 201)
    >>> fit = identify_spring(Log({"theta_m": th, "theta_h": 0 * th, "tau_o": 5.0 * th}), model="rsea")
    >>> round(fit.k_Nm_per_rad, 12), fit.model
    (5.0, 'rsea: tau_o = k (theta_m - theta_h)')
    """
    name = log.source or "log"
    log.require("tau_o", "theta_m", purpose="the spring constant")
    tau = np.asarray(log["tau_o"], float)
    thm = np.asarray(log["theta_m"], float)
    thh = np.asarray(log["theta_h"], float) if "theta_h" in log else np.zeros_like(thm)
    ok = np.isfinite(tau) & np.isfinite(thm) & np.isfinite(thh)
    tau, thm, thh = tau[ok], thm[ok], thh[ok]
    ratios = _ratios(log, n_worm, n_spur, params, model)
    if ratios is None:
        x = thm - thh
        model, nw, ns = "rsea: tau_o = k (theta_m - theta_h)", 1.0, 1.0
    else:
        nw, ns = ratios
        if not (nw > 0 and ns > 0):
            raise ConfigError(f"n_worm, n_spur: found {nw}, {ns}; expected positive gear ratios")
        x = ns * (thm / nw - ns * thh)
        model = "crsea: tau_o = N_S k (theta_m/N_W - N_S theta_h)"
    if x.size < 10:
        raise IdentificationError(f"{name}: {x.size} valid samples; the spring fit needs at least 10")
    if np.ptp(x) <= 0 or np.ptp(tau) <= 0:
        which = "deflection" if np.ptp(x) <= 0 else "torque 'tau_o'"
        raise IdentificationError(f"{name}: the {which} never changed; missing excitation: load the "
                                  "spring over a range of torques")
    a = np.column_stack([x, np.ones_like(x)])
    coef, *_ = np.linalg.lstsq(a, tau, rcond=None)
    r = tau - a @ coef
    dof = max(x.size - 2, 1)
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.inv(a.T @ a)
    se = np.sqrt(np.diag(cov))
    ss_tot = float(np.sum((tau - tau.mean()) ** 2))
    idx = np.arange(x.size)
    if idx.size > max_points:
        idx = idx[np.linspace(0, idx.size - 1, max_points).astype(int)]
    return SpringFit(
        k_Nm_per_rad=float(coef[0]), stderr_k_Nm_per_rad=float(se[0]), offset_Nm=float(coef[1]),
        stderr_offset_Nm=float(se[1]), linearity_percent=float(100 * np.max(np.abs(r)) / np.ptp(tau)),
        rms_residual_Nm=float(math.sqrt(np.mean(r**2))), r2=1 - float(r @ r) / ss_tot,
        n_samples=int(x.size), deflection_range_rad=(float(x.min()), float(x.max())),
        torque_range_Nm=(float(tau.min()), float(tau.max())), model=model, n_worm=nw, n_spur=ns,
        fit_deflection_rad=tuple(map(float, x[idx])), fit_torque_Nm=tuple(map(float, tau[idx])),
        source=log.source)

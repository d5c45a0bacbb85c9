"""The plant a torque-loop design is verified on: the worm friction mu, identified or nominal.

The controller of [TMECH12] assumes the ideal worm, A = N_W (mu = 0). The rig's
worm has friction, which lowers the amplification A(phi, mu) ([TMECH12] eq. 3,
phi > 45 deg) and so raises the effective inertia the open-loop test measures,
I_eff = I_ww/(N_W A) + I_M. From the identified I_eff and the parameter set's
I_ww, I_M and worm geometry, :func:`rsea_design.models.crsea.worm_friction_from_inertia`
gives mu; that is the plant of identify -> model -> verify (the discrete check of
the synthesis, the Monte Carlo range, the export's stability check).

Without an inertia identification the plant is the parameter set's
``worm_friction_mu`` (0 for ``kong2012_crsea``: the ideal worm).

The frictionless worm (A = N_W) gives the smallest effective inertia the model
explains, I_E = I_ww/N_W^2 + I_M. An identified inertia below it within one
standard error is that plant: mu = 0, with a note (a :class:`PlantWarning`). One
further below, or a parameter set whose ``extended_inertia_kg_m2`` disagrees with
I_ww/N_W^2 + I_M, is refused naming the parameter-set file, its keys and what to
change.
"""

from __future__ import annotations

import dataclasses
import math

from ..diagnostics import warn
from ..errors import ConfigError
from ..models.crsea import worm_friction_from_inertia
from ..models.worm import radius_ratio_for, worm_amplification
from ..results import Result
from .drive_fit import DriveFit, compare_drive

#: width of the worm-friction range above the plant's mu when the study gives none: friction
#: rises with load, cold lubricant and wear; a lower mu than identified is not expected
DEFAULT_MU_SPAN = 0.1

#: relative tolerance of I_E = I_ww/N_W^2 + I_M in a parameter set (the shipped sets agree to
#: 4 digits: kong2012_crsea 4.255e-4 printed against 4.2551e-4 computed)
IE_CONSISTENCY_RTOL = 0.01

#: an identified inertia above I_E by less than this (relative) is reported as the ideal worm
#: within the identification (a note; mu stays the identified one): the parameter set's own
#: I_E is trusted only to IE_CONSISTENCY_RTOL
NEAR_IDEAL_RTOL = IE_CONSISTENCY_RTOL


class PlantWarning(UserWarning):
    """A note on the verification plant (e.g. an identified inertia at the ideal worm's)."""


@dataclasses.dataclass(frozen=True)
class WormPlant(Result):
    """Worm friction of the verification plant, with its provenance and the range checked."""

    kind = "worm_plant"
    worm_friction_mu: float
    #: mu at the identified inertia -/+ one standard error (nan when not identified)
    worm_friction_mu_low: float
    worm_friction_mu_high: float
    worm_amplification: float
    effective_inertia_kg_m2: float
    stderr_effective_inertia_kg_m2: float
    #: I_E of the ideal worm (A = N_W): I_ww / N_W^2 + I_M
    ideal_effective_inertia_kg_m2: float
    identified: bool
    source: str
    #: the worm-friction range the checks and the Monte Carlo use, and where it comes from
    mu_range: tuple[float, float]
    mu_range_source: str
    #: what the plant stage decided and why (e.g. an inertia at I_E within its error: mu = 0)
    notes: tuple[str, ...] = ()
    #: the drive's delay and current-loop lag estimated from the closed-loop FRFs
    #: (:mod:`.drive_fit`; None: no FRFs with a known controller), beside the drive's stated or
    #: assumed values and their provenance; ``drive_warnings``: where they disagree
    drive_fit: DriveFit | None = None
    drive_delay_samples: float = math.nan
    drive_current_lag_s: float = math.nan
    drive_provenance: dict[str, str] = dataclasses.field(default_factory=dict)
    drive_warnings: tuple[str, ...] = ()


def with_drive_estimate(plant: WormPlant, fit: DriveFit | None, drive,
                        notes: tuple[str, ...] = ()) -> WormPlant:
    """``plant`` with the drive estimate ``fit`` beside ``drive``'s delay and lag
    (:func:`.drive_fit.compare_drive` names a disagreement); ``notes``: why there is no fit."""
    prov = {k: drive.provenance[k] for k in ("delay_samples", "current_lag_s")}
    warns = tuple(notes)
    if fit is not None:
        where = (f"the drive (delay {prov['delay_samples'].split(':')[0]}, lag "
                 f"{prov['current_lag_s'].split(':')[0]})")
        warns += tuple(compare_drive(fit, drive.delay_samples, drive.current_lag_s, where,
                                     drive.sample_time_s))
    return dataclasses.replace(plant, drive_fit=fit, drive_delay_samples=float(drive.delay_samples),
                               drive_current_lag_s=float(drive.current_lag_s),
                               drive_provenance=prov, drive_warnings=warns)


def _mu_at(ie: float, p) -> float:
    try:
        return worm_friction_from_inertia(ie, p)
    except ConfigError:
        return 0.0 if ie <= p.extended_inertia_kg_m2 else math.nan


def _where(params, params_file) -> str:
    return f"parameter set {params_file}" if params_file else f"parameter set '{params.name}'"


#: relative tolerance of A(phi, 0) = (r_ww/r_wg) tan(phi) = N_W in a parameter set (the shipped
#: kong2012_crsea: 3e-10, its radius ratio written to 11 digits)
GEOMETRY_RTOL = 1e-6


def check_worm_geometry(params, params_file: str | None = None) -> float:
    """A(phi, 0) of a cRSEA set's worm geometry; ConfigError unless it equals N_W within
    :data:`GEOMETRY_RTOL` (the frictionless worm amplifies by its ratio), naming the keys and
    the radius ratio that would make it hold.

    >>> from rsea_design.params import load_params
    >>> p = load_params("kong2012_crsea")
    >>> round(check_worm_geometry(p), 6)
    10.0
    >>> check_worm_geometry(p.replace(n_worm=30.0))
    Traceback (most recent call last):
    ...
    rsea_design.errors.ConfigError: parameter set 'kong2012_crsea': the worm geometry gives A(phi, 0) = (r_ww/r_wg) tan(phi) = 10 (values.worm_radius_ratio 1.05104, values.worm_angle_rad 1.46608), but values.n_worm = 30; expected them equal: set worm_radius_ratio to n_worm / tan(worm_angle_rad) = 3.15313 (or `rsea-design init crsea DIR --n-worm 30`, which derives it)
    """
    a0 = float(worm_amplification(params.worm_angle_rad, 0.0, params.worm_radius_ratio))
    if not (math.isfinite(a0) and abs(a0 - params.n_worm) <= GEOMETRY_RTOL * params.n_worm):
        ratio = radius_ratio_for(params.n_worm, params.worm_angle_rad)
        raise ConfigError(
            f"{_where(params, params_file)}: the worm geometry gives A(phi, 0) = (r_ww/r_wg) "
            f"tan(phi) = {a0:.6g} (values.worm_radius_ratio {params.worm_radius_ratio:.6g}, "
            f"values.worm_angle_rad {params.worm_angle_rad:.6g}), but values.n_worm = "
            f"{params.n_worm:g}; expected them equal: set worm_radius_ratio to n_worm / "
            f"tan(worm_angle_rad) = {ratio:.6g} (or `rsea-design init crsea DIR --n-worm "
            f"{params.n_worm:g}`, which derives it)")
    return a0


def check_ideal_inertia(params, params_file: str | None = None) -> float:
    """I_ww/N_W^2 + I_M of a cRSEA parameter set; ConfigError when ``extended_inertia_kg_m2``
    disagrees by more than :data:`IE_CONSISTENCY_RTOL` (naming the file and the keys).

    >>> from rsea_design.params import load_params
    >>> round(check_ideal_inertia(load_params("kong2012_crsea")) * 1e4, 4)
    4.255
    """
    check_worm_geometry(params, params_file)
    ideal = params.worm_wheel_inertia_kg_m2 / params.n_worm ** 2 + params.motor_inertia_kg_m2
    ie = params.extended_inertia_kg_m2
    if not (math.isfinite(ie) and ie > 0 and abs(ie - ideal) <= IE_CONSISTENCY_RTOL * ideal):
        raise ConfigError(
            f"{_where(params, params_file)}: values.extended_inertia_kg_m2 = {ie:.6g} kg m^2 "
            f"disagrees with I_ww/N_W^2 + I_M = {ideal:.6g} kg m^2 (values.worm_wheel_inertia_kg_m2"
            f" / values.n_worm^2 + values.motor_inertia_kg_m2); expected them equal within "
            f"{100 * IE_CONSISTENCY_RTOL:g} %: change extended_inertia_kg_m2 or the inertias")
    return ideal


def _identified_mu(params, inertia_fit, params_file, inertia_log, notes: list[str]):
    """mu from an identified inertia: (mu, mu at -/+ one stderr (nan: none), inertia, stderr,
    source text); notes appended."""
    ie_meas = float(inertia_fit.IE_kg_m2)
    se = float(getattr(inertia_fit, "stderr_IE_kg_m2", math.nan))
    if not (math.isfinite(ie_meas) and ie_meas > 0):
        raise ConfigError(f"identify.inertia: IE_kg_m2 = {ie_meas}: expected a positive "
                          "effective inertia [kg m^2] (is the input gain known?)")
    ideal = check_ideal_inertia(params, params_file)
    log = f" ({inertia_log})" if inertia_log else ""
    se_ok = math.isfinite(se) and se >= 0
    if ie_meas < ideal:
        short = ideal - ie_meas
        if not (se_ok and short <= se):
            err_txt = (f" +- {se:.4g} (one standard error)" if se_ok
                       else " (no standard error)")
            raise ConfigError(
                f"identify.inertia{log}: effective inertia {ie_meas:.6g}{err_txt} kg m^2 is "
                f"below the frictionless I_E = I_ww/N_W^2 + I_M = {ideal:.6g} kg m^2 of "
                f"{_where(params, params_file)} by {100 * short / ideal:.2f} %: no worm "
                f"friction mu >= 0 explains it (A would exceed N_W = {params.n_worm:g}); "
                "expected an inertia at or above I_E: if the log is right, lower "
                "values.worm_wheel_inertia_kg_m2 or values.motor_inertia_kg_m2 (and "
                "values.extended_inertia_kg_m2 with them) in the parameter set to the "
                "actuator's, else check identify.inertia.input_gain")
        mu = 0.0
        notes.append(
            f"identify.inertia{log}: effective inertia {ie_meas:.6g} kg m^2 is below the "
            f"frictionless I_E = {ideal:.6g} kg m^2 of {_where(params, params_file)} by "
            f"{100 * short / ideal:.3f} %, within one standard error ({se:.4g} kg m^2): "
            "taken as the ideal worm, mu = 0")
    else:
        mu = float(worm_friction_from_inertia(ie_meas, params))
        excess = (ie_meas - ideal) / ideal
        if excess < NEAR_IDEAL_RTOL:
            a_id = float(worm_amplification(params.worm_angle_rad, mu, params.worm_radius_ratio))
            n_se = f", {(ie_meas - ideal) / se:.2g} standard errors" if se_ok and se > 0 else ""
            notes.append(
                f"identify.inertia{log}: effective inertia {ie_meas:.6g} kg m^2 is "
                f"{100 * excess:.3f} % above the frictionless I_E = {ideal:.6g} kg m^2 of "
                f"{_where(params, params_file)}{n_se}: worm friction mu = {mu:.3g} "
                f"(A = {a_id:.4g} against N_W = {params.n_worm:g}), the ideal worm within "
                f"{100 * NEAR_IDEAL_RTOL:g} %; the checks use this mu")
    lo = _mu_at(ie_meas - se, params) if se_ok else math.nan
    hi = _mu_at(ie_meas + se, params) if se_ok else math.nan
    src = (f"identified: from the effective inertia {ie_meas:.5g} kg m^2 of identify.inertia and "
           f"the I_ww, I_M and worm geometry (phi, r_ww/r_wg) of parameter set {params.name}")
    return mu, lo, hi, ie_meas, se, src


def worm_plant(params, inertia_fit=None, mu_range=None, span: float = DEFAULT_MU_SPAN,
               params_file: str | None = None, inertia_log: str | None = None) -> WormPlant:
    """The verification plant's worm friction: from ``inertia_fit`` when given, else nominal.

    Parameters
    ----------
    params : CrseaParams
        The parameter set (I_ww, I_M, N_W, worm angle and radius ratio, nominal mu).
    inertia_fit : InertiaFit, optional
        The identify.inertia result (``IE_kg_m2``, ``stderr_IE_kg_m2``): the measured
        effective inertia.
    mu_range : (lo, hi), optional
        The study's worm-friction range; default ``(mu, mu + span)``.
    span : float
        Width of the default range.
    params_file, inertia_log : str, optional
        Where the parameter set and the inertia log come from (named in errors and notes).

    Examples
    --------
    >>> from rsea_design.params import load_params
    >>> p = load_params("kong2012_crsea")
    >>> w = worm_plant(p)
    >>> w.worm_friction_mu, w.identified, w.mu_range
    (0.0, False, (0.0, 0.1))
    """
    notes: list[str] = []
    if not hasattr(params, "worm_angle_rad"):
        raise ConfigError(f"parameter set '{params.name}': not a compact RSEA (model: crsea); the "
                          "worm plant needs the worm geometry")
    check_worm_geometry(params, params_file)
    ident = inertia_fit is not None
    if ident:
        mu, lo, hi, ie_meas, se, src = _identified_mu(params, inertia_fit, params_file, inertia_log, notes)
    else:
        mu, lo, hi, ie_meas, se = float(params.worm_friction_mu), math.nan, math.nan, math.nan, math.nan
        src = (f"parameter set '{params.name}': worm_friction_mu = {mu:g} "
               f"({'the ideal worm, A = N_W' if mu == 0 else 'nominal value'}); no inertia identified")
    a = float(worm_amplification(params.worm_angle_rad, mu, params.worm_radius_ratio))
    if mu_range is not None:
        rng = (float(mu_range[0]), float(mu_range[1]))
        rsrc = "the study's analysis.monte_carlo.worm_friction_mu"
    else:
        rng = (mu, mu + float(span))
        rsrc = f"from the plant's mu up by {span:g}"
    if not (0 <= rng[0] <= rng[1]):
        raise ConfigError(f"worm friction range: found {rng}, expected 0 <= lo <= hi")
    out = WormPlant(
        worm_friction_mu=mu, worm_friction_mu_low=float(lo), worm_friction_mu_high=float(hi),
        worm_amplification=a,
        effective_inertia_kg_m2=params.worm_wheel_inertia_kg_m2 / (params.n_worm * a)
        + params.motor_inertia_kg_m2 if not ident else ie_meas,
        stderr_effective_inertia_kg_m2=se, ideal_effective_inertia_kg_m2=params.extended_inertia_kg_m2,
        identified=ident, source=src, mu_range=rng, mu_range_source=rsrc, notes=tuple(notes))
    for n in notes:
        warn(n, PlantWarning)
    return out

"""``rsea-design identify friction|inertia|two-mass|spring``: estimates with standard errors from logs."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..diagnostics import collect
from ..errors import InputError
from . import add_progress_flags, print_json

ORDER = 20

_EPILOG = """\
identify friction LOG [--method simulation|regression]
    A friction-test log (columns t [s], tau_m [N m], theta_m [rad]; output free).
    Fits tau_res = a1 + a2 sgn(w) + a3 w and the inertia IE (IE ddtheta = tau - tau_res).
    --method simulation (default): simulation error, multiple shooting, Gauss-Newton, started
    from the regression; regression: state-variable-filter derivatives and least squares.
    The current-loop lag and transport delay between tau_m and the shaft default to the
    log's rig_current_lag_s / rig_delay_samples x rig_sample_time_s metadata (else 0).
  A steady-state friction map instead: give a folder of Maxon EPOS Studio exports (one
    constant-speed run per *.csv file) or several such files, or the MAP.json that
    'rsea-design import epos ... --steady-state --out MAP.json' writes. Fits a1, a2, a3 by weighted
    least squares, weights from a variance model fitted to the residuals, HC3 stderr (plain
    1/std^2 WLS and OLS in "alternatives"), and the Stribeck extension, chosen by the rule it
    reports); IE is null
    (constant speeds do not identify it).
  JSON keys: a1 [N m], a2 [N m], a3 [N m s/rad], IE [kg m^2], stderr (same keys),
    rms_residual [N m], method, plus units and diagnostics.

identify inertia LOG_OR_FRF [--input-gain G]
    An open-loop log (input tau_m or i_m, output theta_m; a periodic multisine when the
    metadata gives period_samples, else Welch H1) or an FRF file (w, re, im[, coherence]).
    Fits 1/(IE s^2) in log magnitude over the lines with coherence >= --coherence-min.
    --input-gain G: N m per unit of the logged input (e.g. a torque constant for a current);
    without it a non-torque input gives IE per unit of input (said in the output).
  JSON keys: IE, stderr, band_rad_s [lo, hi], plus units, per_unit, n_lines.

    With no --band, the band is found: all coherent lines for a rigid body; when |H| w^2
    departs from its low-frequency level by more than 6 dB (an anti-resonance or resonance of
    a compliant drive), only the lines below half that mode where |H| w^2 stays within 0.5 dB
    of that level (a warning says so). A fit whose rms residual exceeds 1 dB warns too
    (stderr, and JSON diagnostics).
  JSON keys also: band_source, first_mode_rad_s, residual_bound_db, diagnostics.

identify two-mass LOG_OR_FRF [--band LO HI] [--input-gain G]
    The motor side of a compliant drive (motor, coupling, load):
    H = (1/(J s^2)) (s^2/wz^2 + 2 zeta_z s/wz + 1) / (s^2/wp^2 + 2 zeta_p s/wp + 1),
    fitted in log magnitude; default band the coherent lines up to twice the first resonance.
  JSON keys: rigid_level (1/J, |H| w^2 at low frequency), J, fz_Hz, zeta_z (anti-resonance),
    fp_Hz, zeta_p (resonance), wz_rad_s, wp_rad_s, stderr (same keys), band_rad_s,
    rms_residual_db, units, per_unit, input, output, n_lines, diagnostics.

identify spring LOG
    A spring-test log (tau_o [N m] from the load cell, theta_m and theta_h [rad]).
    cRSEA: tau_o = N_S k (theta_m/N_W - N_S theta_h), the ratios from --n-worm/--n-spur,
    --params (the parameter set) or the log's parameter set (metadata 'actuator');
    RSEA: tau_o = k (theta_m - theta_h), for an RSEA set or --model rsea. With none of
    them the fit is refused (an RSEA form on a knee-fixed cRSEA log gives k N_S/N_W).
  JSON keys: k [N m/rad], stderr, linearity_percent (max deviation from the line, % of range).

Errors (a log that cannot identify the model, e.g. the motor turned one way only) are
one line on stderr naming the missing excitation; exit status 2.
"""


def register(subparsers) -> None:
    """Add ``identify`` with its ``friction``, ``inertia``, ``two-mass`` and ``spring`` subcommands."""
    p = subparsers.add_parser(
        "identify", help="friction, inertia or spring constant (with standard errors) from a log",
        description="Identify the actuator's friction law and inertia, its extended inertia, or "
                    "its spring constant from logged bench data, with standard errors and fit "
                    "diagnostics.", epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="what", metavar="WHAT")

    f = sub.add_parser("friction", help="a1, a2, a3 and IE from a friction test (or an EPOS map)",
                       description="Friction law tau_res = a1 + a2 sgn(w) + a3 w and inertia IE from a "
                                   "friction-test log, or a1, a2, a3 from a folder / several files of "
                                   "EPOS steady-state runs.", epilog=_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    f.add_argument("log", nargs="+", metavar="LOG",
                   help="friction-test log, or a folder / several EPOS steady-state run files")
    f.add_argument("--method", choices=("simulation", "regression"), default="simulation",
                   help="simulation error (default) or regression (logs only)")
    f.add_argument("--no-stribeck", action="store_true", help="maps only: do not try the Stribeck law")
    f.add_argument("--json", action="store_true", help="print the result as JSON")
    add_progress_flags(f)
    f.set_defaults(func=run_friction)

    i = sub.add_parser("inertia", help="extended inertia IE from an open-loop log or FRF file",
                       description="Extended inertia I_E: 1/(I_E s^2) fitted in log magnitude to the "
                                   "open-loop FRF over its coherent band [TMECH12 Fig. 8].",
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    i.add_argument("source", metavar="LOG_OR_FRF", help="open-loop log or FRF file")
    i.add_argument("--input-gain", type=float, default=None, metavar="G",
                   help="N m per unit of the logged input (e.g. torque constant [N m/A])")
    i.add_argument("--coherence-min", type=float, default=0.8, metavar="C",
                   help="leave out lines with coherence below C (default 0.8)")
    i.add_argument("--band", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                   help="use only lines in [LO, HI] rad/s")
    i.add_argument("--viscous", action="store_true", help="fit 1/(IE s^2 + b s)")
    i.add_argument("--input", default=None, help="input column of a log (default tau_m)")
    i.add_argument("--output", default=None, help="output column of a log (default theta_m)")
    i.add_argument("--json", action="store_true", help="print the result as JSON")
    i.set_defaults(func=run_inertia)

    t = sub.add_parser("two-mass", help="rigid level, anti-resonance and resonance of a compliant drive",
                       description="Two-mass fit (1/(J s^2)) (anti-resonance)/(resonance) of an "
                                   "open-loop log or FRF file, in log magnitude.",
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    t.add_argument("source", metavar="LOG_OR_FRF", help="open-loop log or FRF file")
    t.add_argument("--input-gain", type=float, default=None, metavar="G",
                   help="N m per unit of the logged input (J in kg m^2)")
    t.add_argument("--coherence-min", type=float, default=0.8, metavar="C",
                   help="leave out lines with coherence below C (default 0.8)")
    t.add_argument("--band", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                   help="use only lines in [LO, HI] rad/s (default up to twice the first resonance)")
    t.add_argument("--input", default=None, help="input column of a log (default tau_m)")
    t.add_argument("--output", default=None, help="output column of a log (default theta_m)")
    t.add_argument("--json", action="store_true", help="print the result as JSON")
    t.set_defaults(func=run_two_mass)

    s = sub.add_parser("spring", help="spring constant k and linearity from a spring test",
                       description="Spring constant k (with standard error) and linearity from the "
                                   "load-cell torque against the encoder deflection [TMECH12 Fig. 4].",
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("log", metavar="LOG", help="spring-test log")
    s.add_argument("--n-worm", type=float, default=None, help="worm ratio N_W (cRSEA)")
    s.add_argument("--n-spur", type=float, default=None, help="spur ratio N_S (cRSEA)")
    s.add_argument("--params", default=None, metavar="NAME|FILE",
                   help="the actuator's parameter set (a cRSEA gives N_W, N_S; an RSEA the RSEA form)")
    s.add_argument("--model", choices=["rsea", "crsea"], default=None,
                   help="the spring model when nothing else gives it (never guessed)")
    s.add_argument("--json", action="store_true", help="print the result as JSON")
    s.set_defaults(func=run_spring)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _fmt(v, se=None, unit=""):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    txt = f"{v:.6g}"
    if se is not None and math.isfinite(se):
        txt += f" +- {se:.2g}"
    return txt + (f" {unit}" if unit else "")


#: the flags of each subcommand that are keys of its identify.* section (--band: band_rad_s)
_KEYS = {"friction": ("method",), "spring": ("n_worm", "n_spur", "model"),
         "two-mass": ("input_gain", "coherence_min", "band", "input", "output"),
         "inertia": ("input_gain", "coherence_min", "band", "viscous", "input", "output")}


def study_of(args) -> dict:
    """The one-section study (a YAML mapping) of ``identify WHAT``'s flags: the section
    ``identify.<what>`` (two-mass: ``identify.two_mass``) with the log and a key per flag that
    is given, and for ``spring --params`` the ``actuator`` section; a key a flag does not give is
    left to the study's default. The command runs it through the study's stages."""
    paths = args.log if args.what == "friction" else [args.source if args.what != "spring" else args.log]
    for p in paths:
        if not Path(p).exists():
            raise InputError(f"{p}: no such file")
    sec = {"log": paths[0] if len(paths) == 1 else list(paths)}
    sec.update({"band_rad_s" if a == "band" else a: getattr(args, a) for a in _KEYS[args.what]
                if getattr(args, a) is not None})
    if args.what == "friction" and args.no_stribeck:
        sec["stribeck"] = False
    raw = {"name": f"identify {args.what}", "identify": {args.what.replace("-", "_"): sec}}
    if getattr(args, "params", None):
        raw["actuator"] = {"params": args.params}
    return raw


def _run(args, warn: bool = False):
    """The command's study (:func:`study_of`) run by the study's stages, its warnings collected
    (``warn``: the result's diagnostics printed): (its identify result, its summary; None once
    printed with --json)."""
    from ..study.stages import run_command_study

    with collect():
        fit = run_command_study(study_of(args), f"identify {args.what}")[
            f"identify.{args.what.replace('-', '_')}"]
    for d in fit.diagnostics if warn else ():
        print(f"warning: {d}", file=sys.stderr)
    if args.json:
        print_json(fit.summary())
        return fit, None
    return fit, fit.summary()


def run_friction(args) -> int:
    """Friction from a log (simulation/regression) or a steady-state map."""
    fit, summ = _run(args)
    if summ is None:
        return 0
    se = summ["stderr"]
    print(f"friction ({summ['method']}) from {fit.source}")
    print(f"  a1 = {_fmt(summ['a1'], se['a1'], 'N m')}   (bias)")
    print(f"  a2 = {_fmt(summ['a2'], se['a2'], 'N m')}   (Coulomb)")
    print(f"  a3 = {_fmt(summ['a3'], se['a3'], 'N m s/rad')}   (viscous)")
    print(f"  IE = {_fmt(summ['IE'], se['IE'], 'kg m^2')}" + ("" if summ["IE"] is not None else
                                                            "   (a steady-state map does not identify it)"))
    print(f"  rms residual {_fmt(summ['rms_residual'], None, 'N m')}")
    if "chosen" in summ:
        print(f"  rms residual {summ['rms_residual_percent_of_coulomb']:.1f} % of the Coulomb term; "
              f"{summ['n_runs']} runs; law chosen: {summ['chosen']} ({summ['rule']})")
        if "stribeck" in summ:
            st = summ["stribeck"]
            print(f"  Stribeck: a1 {st['a1']:.4g}, a2 {st['a2']:.4g}, a3 {st['a3']:.4g}, a_s {st['as']:.4g} N m, "
                  f"w_s {st['ws']:.4g} rad/s, rms {st['rms_residual']:.3g} N m, p {st['p_value']:.2g}")
    else:
        print(f"  R^2 {summ['r2']:.5f}, {summ['n_samples']} samples, speed {summ['speed_range_rad_s'][0]:.3g} "
              f"to {summ['speed_range_rad_s'][1]:.3g} rad/s")
    return 0


def run_inertia(args) -> int:
    """I_E from an open-loop log or FRF file."""
    from ..limits import check_number_options      # YAML: not loaded by building the parser

    check_number_options(args, {"input_gain": ("--input-gain", None, None),
                                "coherence_min": ("--coherence-min", None, 1.0),
                                "band": ("--band", 0, None)})
    fit, summ = _run(args, warn=True)
    if summ is None:
        return 0
    print(f"extended inertia from {fit.source or args.source}")
    print(f"  IE = {_fmt(summ['IE'], summ['stderr'], summ['units']['IE'])}")
    lo, hi = summ["band_rad_s"]
    print(f"  band {lo:.4g} to {hi:.4g} rad/s, {summ['n_lines']} lines, rms residual {summ['rms_residual_db']:.3g} dB")
    if "note" in summ:
        print(f"  note: {summ['note']}")
    return 0


def run_two_mass(args) -> int:
    """The two-mass fit of an open-loop log or FRF file."""
    fit, summ = _run(args, warn=True)
    if summ is None:
        return 0
    se = summ["stderr"]
    print(f"two-mass fit from {fit.source or args.source} ({summ['input']} -> {summ['output']})")
    print(f"  rigid level 1/J = {_fmt(summ['rigid_level'], se['rigid_level'])}   ({summ['units']['rigid_level']})")
    print(f"  J = {_fmt(summ['J'], se['J'], summ['units']['J'])}")
    print(f"  anti-resonance {_fmt(summ['fz_Hz'], se['fz_Hz'], 'Hz')}, zeta {_fmt(summ['zeta_z'], se['zeta_z'])}")
    print(f"  resonance      {_fmt(summ['fp_Hz'], se['fp_Hz'], 'Hz')}, zeta {_fmt(summ['zeta_p'], se['zeta_p'])}")
    lo, hi = summ["band_rad_s"]
    print(f"  band {lo:.4g} to {hi:.4g} rad/s, {summ['n_lines']} lines, rms residual "
          f"{summ['rms_residual_db']:.3g} dB")
    return 0


def run_spring(args) -> int:
    """k and linearity from a spring test."""
    from ..limits import check_number_options
    from ..params import load_params

    check_number_options(args, {"n_worm": ("--n-worm", 0, None), "n_spur": ("--n-spur", 0, None)})
    if args.params:
        load_params(args.params)    # a bad name or file refused as the parameter set's own error
    fit, summ = _run(args)     # the actuator stage's drive note: the torque loop's, not shown
    if summ is None:
        return 0
    print(f"spring constant from {fit.source or args.log} ({fit.model})")
    print(f"  k = {_fmt(summ['k'], summ['stderr'], 'N m/rad')}")
    print(f"  linearity {summ['linearity_percent']:.3g} % of the torque range, {summ['n_samples']} samples")
    return 0

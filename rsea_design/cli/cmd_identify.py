"""``rsea-design identify friction|inertia|spring``: estimates with standard errors from logs."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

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
    constant-speed run per *.csv file) or several such files. Fits a1, a2, a3 by weighted
    least squares, weights from a variance model fitted to the residuals, HC3 stderr (plain
    1/std^2 WLS and OLS in "alternatives"), and the Stribeck extension, chosen by the rule it reports); IE is null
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

identify spring LOG
    A spring-test log (tau_o [N m] from the load cell, theta_m and theta_h [rad]).
    cRSEA: tau_o = N_S k (theta_m/N_W - N_S theta_h), the ratios from the log's parameter
    set (metadata 'actuator') or --n-worm/--n-spur; RSEA: tau_o = k (theta_m - theta_h).
  JSON keys: k [N m/rad], stderr, linearity_percent (max deviation from the line, % of range).

Errors (a log that cannot identify the model, e.g. the motor turned one way only) are
one line on stderr naming the missing excitation; exit status 2.
"""


def register(subparsers) -> None:
    """Add ``identify`` with its ``friction``, ``inertia`` and ``spring`` subcommands."""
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

    s = sub.add_parser("spring", help="spring constant k and linearity from a spring test",
                       description="Spring constant k (with standard error) and linearity from the "
                                   "load-cell torque against the encoder deflection [TMECH12 Fig. 4].",
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("log", metavar="LOG", help="spring-test log")
    s.add_argument("--n-worm", type=float, default=None, help="worm ratio N_W (cRSEA)")
    s.add_argument("--n-spur", type=float, default=None, help="spur ratio N_S (cRSEA)")
    s.add_argument("--json", action="store_true", help="print the result as JSON")
    s.set_defaults(func=run_spring)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _read(path: str):
    from ..io import read_log

    return read_log(path)


def _is_map(paths: list[str]) -> bool:
    if len(paths) > 1 or Path(paths[0]).is_dir():
        return True
    from ..io.importers import detect_kind

    return detect_kind(paths[0]) == "epos"


def _fmt(v, se=None, unit=""):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    txt = f"{v:.6g}"
    if se is not None and math.isfinite(se):
        txt += f" +- {se:.2g}"
    return txt + (f" {unit}" if unit else "")


def run_friction(args) -> int:
    """Friction from a log (simulation/regression) or a steady-state map."""
    from ..errors import InputError
    from ..identify import fit_friction_map_files, identify_friction
    from . import print_json

    if _is_map(args.log):
        if len(args.log) == 1 and not Path(args.log[0]).is_dir():
            raise InputError(f"{args.log[0]}: one EPOS run is one point of a friction map; give the "
                             "folder of constant-speed runs or several run files")
        fit = fit_friction_map_files(args.log, stribeck=not args.no_stribeck)
    else:
        fit = identify_friction(_read(args.log[0]), method=args.method)
    summ = fit.summary()
    if args.json:
        print_json(summ)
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
    from ..identify import identify_inertia
    from . import print_json

    fit = identify_inertia(args.source, input_gain=args.input_gain, band=args.band,
                           coherence_min=args.coherence_min, viscous=args.viscous,
                           input=args.input, output=args.output)
    summ = fit.summary()
    if args.json:
        print_json(summ)
        return 0
    print(f"extended inertia from {fit.source or args.source}")
    print(f"  IE = {_fmt(summ['IE'], summ['stderr'], summ['units']['IE'])}")
    lo, hi = summ["band_rad_s"]
    print(f"  band {lo:.4g} to {hi:.4g} rad/s, {summ['n_lines']} lines, rms residual {summ['rms_residual_db']:.3g} dB")
    if "note" in summ:
        print(f"  note: {summ['note']}")
    return 0


def run_spring(args) -> int:
    """k and linearity from a spring test."""
    from ..identify import identify_spring
    from . import print_json

    fit = identify_spring(_read(args.log), n_worm=args.n_worm, n_spur=args.n_spur)
    summ = fit.summary()
    if args.json:
        print_json(summ)
        return 0
    print(f"spring constant from {fit.source or args.log} ({fit.model})")
    print(f"  k = {_fmt(summ['k'], summ['stderr'], 'N m/rad')}")
    print(f"  linearity {summ['linearity_percent']:.3g} % of the torque range, {summ['n_samples']} samples")
    return 0

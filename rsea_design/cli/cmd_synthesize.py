"""``rsea-design synthesize``: PID + Q(s) under the small-gain margin, verified and discretized."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..atomic import atomic_write, check_outputs
from ..diagnostics import collect
from ..errors import ConfigError, InputError
from . import add_progress_flags, print_json

ORDER = 50

_EPILOG = """\
The PID of the cRSEA torque loop [TMECH12] comes from pole placement
(--pid-poles P1,P2 with --kp or --kd; default 10,10 with K_P = 5, the paper's
K_D = 0.2508, K_I = 25.08) or from optimization (--pid optimize: maximize the
closed-loop bandwidth subject to damping, high-frequency gain and the motor's
continuous torque for a 1 Hz, 1 N m sine).

Q(s) (order 2..4, stable by construction, unit DC gain, strictly proper) is
optimized with CasADi + IPOPT to the widest -3 dB bandwidth with
|W(jw) Q(jw)| <= 10^(-margin/20) on a log grid, refined and then verified on a
grid 10x denser; with --frf, also pointwise against max_i |G_i(jw) - 1| of the
measured closed-loop FRFs (--constrain chooses which bound the design: both,
weight, frf). --paper-q evaluates the paper's Q(s) = 2500/(s^2 + 70.5 s + 2500)
instead. Q and the PID are discretized at --ts (default: the bench rig's, 0.25 ms): Q by --method
(matched = MATLAB c2d 'matched', tustin [with --prewarp], zoh), the PID by
backward Euler.

The command runs the study's stages (actuator, identify, plant, synthesis,
discrete_check) on the study its flags make: the design 'rsea-design run'
gives for it, FRFs measured with another controller re-looped to the designed
one and W checked on them (synthesis.q_filter.starts: --starts, default 6).

W.json is what 'rsea-design uncertainty --json' prints (keys num, den, ...).
Each --frf is an FRF file or a sine-dwell log (data/logs/closed_loop_frf_*.csv).

Also checked: the discrete closed loop (linearized firmware equations, sampled
plant, one-sample delay of the Q loop) on the bench rig default_rig('crsea') at
--ts running the parameter set's drive (its transport delay and current lag; a set
without a drive: section gets one sample and 0.2 ms, assumed; --delay-samples and
--current-lag state them for this run), at the worm friction of the study's plant
stage (identified from --inertia-log, else the --params set's) and over that mu up
by 0.1 (11 points, as the study), with the margins of that loop broken at the motor
command (gain, phase, delay in samples, peak sensitivity) against the targets
(--min-delay-margin 1, --min-gain-margin 6, --min-phase-margin 30,
--max-peak-sensitivity 6: the study's synthesis.margins); export refuses a design
below them.

--json keys: kind ("synthesize": the document kind export reads), Q {num, den},
pid {KP, KI, KD}, margin_db (verified minimum), margin_at_rad_s, q_bandwidth_rad_s, closed_loop_bandwidth_rad_s, discrete {ts,
method, Q_num, Q_den, Q_sos [[b0,b1,b2,a1,a2], ...] (DF2T, a0 = 1), pid_KP,
pid_KI_Ts, pid_KD_over_Ts, pid_q0, pid_q1, pid_q2, pid_den_z (the PID as
(q0 + q1 z^-1 + q2 z^-2)/den_z), derivative_filter_cutoff_rad_s,
q_max_mismatch_db}, and order, source, margin_w_db, margin_frf_db (null when not
available), margin_between_lines_db, margin_between_lines_at_rad_s, weight_dip_db,
weight_dip_at_rad_s (between the measured lines; null without FRFs), weight_nominal,
solve_time_s, discrete_closed_loop {rig, nominal_mu, nominal_mu_source,
nominal_max_pole_abs, nominal_stable, mu_range, stable_mu_min, stable_mu_max},
discrete_check (the sampled-loop check, with friction_cycle {exists, frequency_hz,
output_pp_per_Nm}: the Coulomb-friction limit cycle the describing function predicts),
plant (the WormPlant the loop was checked on; export checks it again), drive (the
Drive: delay_samples, current_lag_s, ..., provenance), inertia_compensation (c_I),
margins {worst {gain_margin_db, phase_margin_deg, delay_margin_samples,
peak_sensitivity_db, ...}, targets, shortfalls, meets_targets}.
An infeasible margin exits 2 with the frequency and the best reachable margin.
Every warning (a bound of the Q synthesis active at the optimum, the weight's
and the result's diagnostics) is printed on stderr as one line 'warning: ...',
with or without --json.
"""


def _print_warnings(diagnostics, caught) -> None:
    """Each diagnostic, then each caught warning not among them, as one 'warning:' line."""
    seen = set()
    for msg in [*diagnostics, *(c.message for c in caught)]:
        line = " ".join(str(msg).split())
        if line and line not in seen:
            seen.add(line)
            print(f"warning: {line}", file=sys.stderr)


def _poles(text: str) -> tuple[float, float]:
    try:
        parts = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"found {text!r}, expected P1,P2 in rad/s (e.g. 10,10)") from None
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"found {text!r}, expected two numbers P1,P2")
    return parts[0], parts[1]


def register(subparsers) -> None:
    """Add the ``synthesize`` subcommand."""
    p = subparsers.add_parser(
        "synthesize", help="PID + Q(s) under the small-gain margin, verified and discretized",
        description="Synthesize the cRSEA torque controller: PID (pole placement or "
                    "optimization) and Q(s) maximizing bandwidth under |W Q| <= -margin dB.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--uncertainty", required=True, metavar="W.json",
                   help="uncertainty weight (output of 'rsea-design uncertainty --json')")
    p.add_argument("--frf", nargs="+", default=[], metavar="FRF",
                   help="measured closed-loop FRFs (files or sine-dwell logs) for the pointwise check")
    p.add_argument("--margin-db", type=float, default=15.0, metavar="M",
                   help="robust-stability margin |W^-1/Q| in dB (default 15)")
    p.add_argument("--order", type=int, default=2, choices=[2, 3, 4], help="order of Q (default 2)")
    p.add_argument("--pid-poles", type=_poles, default=(10.0, 10.0), metavar="P1,P2",
                   help="closed-loop pole magnitudes in rad/s (default 10,10)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--kp", type=float, default=None, help="K_P for pole placement (default 5)")
    g.add_argument("--kd", type=float, default=None, help="K_D [s] for pole placement instead of K_P")
    p.add_argument("--pid", choices=["poles", "optimize"], default="poles",
                   help="PID by pole placement (default) or by optimization")
    p.add_argument("--paper-q", action="store_true",
                   help="evaluate the paper's Q(s) = 2500/(s^2 + 70.5 s + 2500) instead of optimizing")
    p.add_argument("--starts", type=int, default=None, metavar="N",
                   help="starts of the Q optimization (synthesis.q_filter.starts; default 6)")
    p.add_argument("--constrain", choices=["both", "weight", "frf"], default="both",
                   help="what the margin is imposed and verified against (default both)")
    p.add_argument("--ts", type=float, default=None, metavar="S",
                   help="sample time in s (default: the parameter set's sample_time_s, its "
                        "drive's; kong2012_crsea: 0.00025)")
    p.add_argument("--method", choices=["matched", "tustin", "zoh"], default="matched",
                   help="discretization of Q (default matched, as MATLAB c2d)")
    p.add_argument("--prewarp", type=float, default=None, metavar="RAD_S",
                   help="Tustin prewarp frequency in rad/s")
    p.add_argument("--derivative-filter", type=float, default=None, metavar="RAD_S",
                   help="the firmware's derivative-filter cut-off in rad/s "
                        "(synthesis.discretization.derivative_filter_cutoff_rad_s; default 3000)")
    p.add_argument("--accel-filter", type=float, default=None, metavar="RAD_S",
                   help="the firmware's acceleration-filter cut-off in rad/s "
                        "(synthesis.discretization.accel_filter_cutoff_rad_s; default 3000, at "
                        "most pi/(4 ts))")
    p.add_argument("--inertia-compensation", default=None, metavar="C_I|optimize",
                   help="the firmware's inertia-cancellation gain c_I in [0, 1] "
                        "(synthesis.pid.inertia_compensation; default 1, the paper's; 'optimize' "
                        "with --pid optimize: the c_I whose PID is widest)")
    p.add_argument("--delay-samples", type=float, default=None, metavar="N",
                   help="the drive's transport delay from measurement to applied command, in "
                        "samples, fractional allowed (actuator.drive.delay_samples; default the "
                        "parameter set's drive, 1 when it states none)")
    p.add_argument("--current-lag", type=float, default=None, metavar="S",
                   help="the drive's current-loop time constant in s (actuator.drive.current_lag_s;"
                        " default the parameter set's drive, 0.2 ms when it states none)")
    p.add_argument("--min-delay-margin", type=float, default=None, metavar="SAMPLES",
                   help="delay-margin target (synthesis.margins.delay_margin_samples; default 1)")
    p.add_argument("--min-gain-margin", type=float, default=None, metavar="DB",
                   help="gain-margin target in dB (synthesis.margins.gain_margin_db; default 6)")
    p.add_argument("--min-phase-margin", type=float, default=None, metavar="DEG",
                   help="phase-margin target in deg (synthesis.margins.phase_margin_deg; default 30)")
    p.add_argument("--max-peak-sensitivity", type=float, default=None, metavar="DB",
                   help="peak-sensitivity target in dB (synthesis.margins.peak_sensitivity_db; "
                        "default 6)")
    p.add_argument("--params", default="kong2012_crsea", metavar="NAME|FILE",
                   help="the actuator's parameter set (actuator.params; default kong2012_crsea)")
    p.add_argument("--inertia-log", default=None, metavar="LOG",
                   help="open-loop log or FRF of the actuator (identify.inertia.log): the sampled "
                        "loop is checked at the worm friction it identifies, as the study's plant "
                        "stage does (default: the parameter set's nominal mu)")
    p.add_argument("--out", metavar="FILE", help="also write the full TorqueController JSON (atomically; "
                   "kind torque_controller, with the plant and discrete_check)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_progress_flags(p)
    p.set_defaults(func=run)


#: the range of --margin-db [dB]: the study's synthesis.q_filter.margin_db (the command runs the
#: study's stages)
MARGIN_DB_RANGE = (0.0, 40.0)


def _check_numbers(args) -> None:
    """Refuse NaN, infinite and out-of-range numeric options, naming the flag."""
    def finite(flag, value):
        if value is not None and not math.isfinite(value):
            raise ConfigError(f"{flag}: found {value!r}, expected a finite number")

    lo, hi = MARGIN_DB_RANGE
    finite("--margin-db", args.margin_db)
    if not lo <= args.margin_db <= hi:
        raise ConfigError(f"--margin-db: found {args.margin_db:g}, expected a margin in "
                          f"[{lo:g}, {hi:g}] dB (synthesis.q_filter.margin_db)")
    finite("--ts", args.ts)
    if not 0 < args.ts <= 1.0:
        raise ConfigError(f"--ts: found {args.ts:g}, expected a sample time in (0, 1] s")
    for flag, v in (("--kp", args.kp), ("--kd", args.kd)):
        finite(flag, v)
        if v is not None and v <= 0:
            raise ConfigError(f"{flag}: found {v:g}, expected a positive gain")
    for v in args.pid_poles:
        finite("--pid-poles", v)
        if v <= 0:
            raise ConfigError(f"--pid-poles: found {v:g}, expected positive pole magnitudes "
                              "in rad/s")
    if args.prewarp is not None:
        finite("--prewarp", args.prewarp)
        nyq = math.pi / args.ts
        if not 0 < args.prewarp < nyq:
            raise ConfigError(f"--prewarp: found {args.prewarp:g} rad/s, expected a frequency "
                              f"in (0, {nyq:.6g}) rad/s (below the Nyquist frequency pi/ts)")


def pid_options(args) -> dict:
    """The ``synthesis.pid`` keys (:class:`rsea_design.study.schema.PidSection`) of the
    command's --pid, --pid-poles, --kp, --kd and --inertia-compensation: the YAML key of each
    option."""
    kw: dict = {"method": args.pid}
    ci = getattr(args, "inertia_compensation", None)
    if ci is not None:
        try:
            kw["inertia_compensation"] = ci if ci == "optimize" else float(ci)
        except ValueError:
            raise ConfigError(f"--inertia-compensation: found {ci!r}, expected a number in [0, 1] "
                              "or 'optimize'") from None
    if args.pid != "optimize":
        kw["poles_rad_s"] = tuple(args.pid_poles)
        if args.kd is not None:
            kw["kd_s"] = args.kd
        elif args.kp is not None:
            kw["kp"] = args.kp
    return kw


def discretization_options(args) -> dict:
    """The ``synthesis.discretization`` keys
    (:class:`rsea_design.study.schema.DiscretizationSection`) of --method, --derivative-filter
    and --accel-filter (--ts is checked by the command itself)."""
    kw: dict = {"method": args.method}
    if args.derivative_filter is not None:
        kw["derivative_filter_cutoff_rad_s"] = args.derivative_filter
    if args.accel_filter is not None:
        kw["accel_filter_cutoff_rad_s"] = args.accel_filter
    return kw


def margins_options(args) -> dict:
    """The ``synthesis.margins`` keys (:class:`rsea_design.study.schema.MarginsSection`) of the
    margin-target flags."""
    keys = (("min_delay_margin", "delay_margin_samples"), ("min_gain_margin", "gain_margin_db"),
            ("min_phase_margin", "phase_margin_deg"), ("max_peak_sensitivity", "peak_sensitivity_db"))
    return {key: getattr(args, a) for a, key in keys if getattr(args, a, None) is not None}


def drive_options(args) -> dict:
    """The ``actuator.drive`` keys (:class:`rsea_design.study.schema.DriveSection`) of
    --delay-samples and --current-lag."""
    keys = (("delay_samples", "delay_samples"), ("current_lag", "current_lag_s"))
    return {key: getattr(args, a) for a, key in keys if getattr(args, a, None) is not None}


def study_of(args) -> dict:
    """The one-section study (as a YAML mapping) of the command's flags: ``actuator`` (the
    --params set on the --delay-samples/--current-lag drive), ``identify.inertia`` (--inertia-log)
    and ``identify.frf`` (--frf), and ``synthesis`` with W from --uncertainty; a key a flag does
    not give is left to the study's default. ``rsea-design synthesize`` runs it through the
    study's stages (:func:`rsea_design.study.stages.run_stages`): the same design as
    ``rsea-design run`` on that study."""
    identify = {}
    if args.inertia_log:
        identify["inertia"] = {"log": args.inertia_log}
    if args.frf:
        identify["frf"] = {"logs": list(args.frf)}
    q = {"order": args.order, "margin_db": args.margin_db, "constrain": args.constrain}
    if args.paper_q:
        q["source"] = "paper"
    if args.starts is not None:
        q["starts"] = args.starts
    disc = {"sample_time_s": args.ts, **discretization_options(args)}
    if args.prewarp is not None:
        disc["prewarp_rad_s"] = args.prewarp
    raw = {"name": "synthesize",
           "actuator": {"type": "crsea", "params": args.params,
                        **({"drive": drive_options(args)} if drive_options(args) else {})},
           "synthesis": {"uncertainty": args.uncertainty, "pid": pid_options(args),
                         "q_filter": q, "discretization": disc, "margins": margins_options(args),
                         "compare_paper_q": False}}
    if identify:
        raw["identify"] = identify
    return raw


def run(args) -> int:
    """Design, verify, discretize (the study's stages on :func:`study_of`); print a summary or
    JSON."""
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from pydantic import ValidationError

    from ..identify.frf import frf_from_file_or_log
    from ..params import load_params
    from ..study.schema import (DiscretizationSection, DriveSection, MarginsSection, PidSection,
                                config_error, validate_study)
    from ..study.stages import run_stages
    from .synthesize_view import synthesize_json

    check_outputs(args.out, [args.uncertainty, *args.frf,
                             *([args.inertia_log] if args.inertia_log else [])], flag="--out")
    params = load_params(args.params)
    if params.kind != "crsea_params":
        raise ConfigError(f"--params {args.params}: a {params.kind} set; the torque loop of "
                          "[TMECH12] is for a compact RSEA (model: crsea), e.g. kong2012_crsea")
    # the flags' sections validated first, so that an error names the flag
    for sec_cls, opts, flags in (
            (DriveSection, drive_options(args), "--delay-samples/--current-lag"),
            (MarginsSection, margins_options(args), "--min-*-margin/--max-peak-sensitivity"),
            (DiscretizationSection, discretization_options(args),
             "--derivative-filter/--accel-filter"),
            (PidSection, pid_options(args), "--pid")):
        try:
            sec_cls(**opts)
        except ValidationError as err:
            raise config_error("synthesize", err, sec_cls, prefix=f"{flags}: ") from None
    if args.ts is None:
        args.ts = params.drive.sample_time_s
    _check_numbers(args)
    for f in args.frf:
        frf = frf_from_file_or_log(f)
        io_ = (frf.metadata.get("input"), frf.metadata.get("output"))
        if any(io_) and io_ != ("tau_d", "tau_o"):
            raise InputError(f"--frf {f}: an FRF of {io_[0]} -> {io_[1]}; expected the closed "
                             "torque loop tau_d -> tau_o (an FRF file or a sine-dwell log such "
                             "as data/logs/closed_loop_frf_*.csv)")
    if args.pid == "optimize" and (args.kp is not None or args.kd is not None):
        raise ConfigError("--pid optimize chooses K_P and K_D itself; drop --kp/--kd")
    where = Path.cwd() / "synthesize (the command's flags)"   # names the study in messages
    cfg = validate_study(study_of(args), where, Path.cwd())
    with collect() as caught:   # printed below, one line each
        res = run_stages(cfg, where)
    params, plant = res["actuator"], res["plant"]
    ctl, chk = res["synthesis"], res["discrete_check"]
    _print_warnings(ctl.diagnostics, caught)
    if args.out:
        # the TorqueController and the plant its sampled loop was checked on (export checks it)
        atomic_write(args.out, json.dumps({"kind": ctl.kind, **ctl.to_dict(),
                                           "plant": plant.to_dict(),
                                           "discrete_check": chk.to_dict()}, indent=2,
                                          allow_nan=False) + "\n")
    if args.json:
        print_json(synthesize_json(ctl, plant, chk, params))
        return 0
    v = ctl.verification
    print(f"PID: K_P = {ctl.pid.KP:.6g}, K_I = {ctl.pid.KI:.6g}, K_D = {ctl.pid.KD:.6g}")
    print(f"Q(s) [{ctl.source}, order {ctl.order}]: num {[float(f'{c:.6g}') for c in ctl.q_num]}, "
          f"den {[float(f'{c:.6g}') for c in ctl.q_den]}")
    frf_txt = (f"{v.margin_frf_db:.2f} dB" if v.margin_frf_db is not None
               and math.isfinite(v.margin_frf_db) else "no FRFs given")
    print(f"margin: {ctl.margin_db:.2f} dB at {ctl.margin_at_rad_s:.4g} rad/s "
          f"(W: {v.margin_w_db:.2f} dB, FRFs pointwise: {frf_txt})")
    print(f"-3 dB bandwidth: Q {ctl.q_bandwidth_rad_s:.2f} rad/s, G*_DO "
          f"{ctl.closed_loop_bandwidth_rad_s:.1f} rad/s ({v.closed_loop_bandwidth_source})")
    d = ctl.discrete
    print(f"discrete ({d.method}, ts = {d.ts_s:g} s): Q_num {list(d.q_num)}, Q_den {list(d.q_den)}; "
          f"max |Q(z)| - |Q(s)| up to {d.q_mismatch_up_to_rad_s:.4g} rad/s: {d.q_max_mismatch_db:.3f} dB")
    print(f"discrete PID: q0 = {d.pid.q0:.6g}, q1 = {d.pid.q1:.6g}, q2 = {d.pid.q2:.6g}, den "
          f"{[round(c, 6) for c in d.pid.den_z]} (derivative filter {d.pid.d_filter_cutoff_rad_s:g} rad/s)")
    stable_txt = (f"stable for mu in [{chk.stable_mu_min:.3g}, {chk.stable_mu_max:.3g}]"
                  if math.isfinite(chk.stable_mu_min) and math.isfinite(chk.stable_mu_max)
                  else "stable for no mu")
    print(f"discrete closed loop on the drive ({params.drive.summary()}, mu = {chk.nominal_mu:g}): "
          f"max |z| = {chk.nominal_max_pole_abs:.4f} ({'stable' if chk.nominal_stable else 'UNSTABLE'}); "
          f"{stable_txt} of [{chk.mu_grid[0]:.3g}, {chk.mu_grid[-1]:.3g}] ({plant.source})")
    fc = chk.friction_cycle
    if fc is not None and fc.exists:
        print(f"friction limit cycle (describing function, nominal mu): {fc.frequency_hz:.3g} Hz, "
              f"{fc.output_pp_per_Nm:.3g} N m p-p of output torque per N m of motor Coulomb "
              "friction (integral action of the Q loop and K_I; no margin sees it)")
    m, t = chk.worst_margins, chk.margin_targets
    if not (chk.nominal_stable and chk.all_stable):
        print(f"margins at the motor command: none (the loop is unstable for part of the mu "
              f"range); c_I = {ctl.discrete.inertia_compensation:g}")
        return 0
    print(f"margins at the motor command (worst over mu; targets): gain {m.gain_margin_db:.3g} dB "
          f"(>= {t.gain_margin_db:g}), phase {m.phase_margin_deg:.3g} deg (>= {t.phase_margin_deg:g}), "
          f"delay {m.delay_margin_samples:.3g} samples (>= {t.delay_margin_samples:g}), peak "
          f"sensitivity {m.peak_sensitivity_db:.3g} dB (<= {t.peak_sensitivity_db:g}); c_I = "
          f"{ctl.discrete.inertia_compensation:g}")
    return 0


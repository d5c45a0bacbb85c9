"""``rsea-design uncertainty FRF...``: fit a multiplicative-uncertainty weight W(s)."""

from __future__ import annotations

import argparse
import sys

from ..atomic import atomic_write, check_outputs
from ..diagnostics import collect
from ..errors import UncertaintyError
from . import print_json

ORDER = 40

_EPILOG = """\
Each FRF is a frequency-response file (CSV or .mat: w [rad/s] and re,im or
mag_db,phase_deg) or a log the FRF is estimated from (a sine-dwell log with
dwell_* metadata, or a periodic/broadband log), e.g. the closed-loop FRFs of the
PID loop G_RO at several excitation amplitudes [TMECH12 Fig. 10a].

The pointwise multiplicative uncertainty |G_i(jw)/G_nom(jw) - 1| of each FRF and
its envelope over the FRFs are bounded by a stable, minimum-phase W(s) of order
1..6 (convex fit: sum-of-squares SDP, log-Chebyshev bisection, then the mean
excess tightened; CLARABEL), with |W(jw)| >= envelope at every measured
frequency. FRFs on different grids are interpolated in log frequency (on
log-magnitude and unwrapped phase) onto their common range, with a warning.

--nominal: 1 (default, G_RO = 1 as in [TMECH12]), 'mean' (the complex mean of
the given FRFs: repeatability), or a file: an FRF file, or a transfer-function
file (.json/.yaml) {"num": [...], "den": [...]} in descending powers of s.

--periods: each LOG (a periodic log: period_samples metadata) gives one FRF per period
(the first skipped as a transient when there are more than two; the last dropped when its
metadata says drop_last_period: true) and the nominal defaults to their mean: the
period-to-period envelope, the repeatability of a rig (e.g. the motor bench's multisine).
A single periodic log with no --nominal is split so without --periods (said on stderr).

Every diagnostic (interpolated grids, a floored envelope, a mean excess above 20 dB, ...)
is printed on stderr as 'warning: ...', with or without --json.

--json prints the weight: keys num, den (descending powers of s), order,
max_violation_db (<= 0: max of 20 log10(envelope/|W|) over the measured points),
mean_excess_db, max_excess_db (20 log10(|W|/envelope)), w [rad/s], envelope
(magnitude), and more (pointwise, poles, zeros, weights, order_scan,
diagnostics, ...). 'rsea-design synthesize --uncertainty W.json' reads it.
"""


def register(subparsers) -> None:
    """Add the ``uncertainty`` subcommand."""
    p = subparsers.add_parser(
        "uncertainty", help="fit a stable, minimum-phase uncertainty weight W(s) to measured FRFs",
        description="Fit a stable, minimum-phase multiplicative-uncertainty weight W(s) that "
                    "bounds |G_i/G_nom - 1| of the measured FRFs at every measured frequency.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("frfs", nargs="+", metavar="FRF", help="FRF files or logs (.csv, .mat)")
    p.add_argument("--nominal", default=None, metavar="1|mean|FILE",
                   help="nominal model: 1 (default; mean with --periods), mean, an FRF file or a "
                        ".json/.yaml {num, den} transfer-function file")
    p.add_argument("--periods", action="store_true",
                   help="periodic logs: one FRF per period, nominal their mean (period-to-period "
                        "envelope)")
    p.add_argument("--order", default="auto", metavar="N|auto",
                   help="order of W, 1 to 6, or auto (default: the lowest order whose mean "
                        "excess is within 0.5 dB of order 6)")
    p.add_argument("--margin-db", type=float, default=0.0, metavar="M",
                   help="safety margin in dB on top of the envelope, 0 to 20 (default 0)")
    p.add_argument("--weighting", default="small-gain", choices=["small-gain", "uniform"],
                   help="frequency weighting of the fit (default small-gain: tight where the "
                        "envelope is between -15 and 0 dB)")
    p.add_argument("--out", metavar="FILE", help="also write the weight JSON to FILE (atomically)")
    p.add_argument("--json", action="store_true", help="print the weight as JSON")
    p.set_defaults(func=run)

def study_of(args) -> dict:
    """The one-section study (a YAML mapping) of the flags: ``uncertainty`` with a key per flag
    (``uncertainty.*``); a single periodic log with no --nominal is split into periods (said)."""
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from ..identify.frf import periodic_log
    from ..uncertainty.envelope import read_nominal

    order = args.order.strip().lower()
    if order != "auto" and not order.isdigit():
        raise UncertaintyError(f"--order: found {args.order!r}; expected 1 to 6 or auto")
    periods = bool(args.periods)
    if (len(args.frfs) == 1 and not periods and args.nominal is None
            and periodic_log(args.frfs[0]) is not None):
        periods = True
        print(f"note: {args.frfs[0]} is a periodic log: one FRF per period, nominal their mean "
              "(the period-to-period envelope; give --nominal to fit its mean FRF instead)",
              file=sys.stderr)
    sec = {"frfs": list(args.frfs), "periods": periods, "order": int(order) if order.isdigit() else order,
           "margin_db": args.margin_db, "weighting": args.weighting}
    if args.nominal is not None:
        read_nominal(args.nominal)      # a value it cannot read is refused with its message
        sec["nominal"] = args.nominal
    return {"name": "uncertainty", "uncertainty": sec}


def run(args) -> int:
    """Fit W(s) (the study's stage on :func:`study_of`) and print it (summary or JSON)."""
    from ..study.stages import run_command_study

    raw = study_of(args)
    check_outputs(args.out, [*args.frfs, *([args.nominal] if args.nominal else [])], flag="--out")
    with collect():  # recorded in the result's diagnostics, printed below
        weight = run_command_study(raw, "uncertainty")["uncertainty"]
    for d in weight.diagnostics:
        print(f"warning: {d}", file=sys.stderr)
    if args.out:
        atomic_write(args.out, weight.to_json() + "\n")
    if args.json:
        print_json(weight.to_dict())
        return 0
    print(f"W(s) of order {weight.order} ({len(weight.w)} frequencies, {weight.w[0]:.4g} to "
          f"{weight.w[-1]:.4g} rad/s; nominal: {weight.nominal})")
    print(f"  num = {list(weight.num)}")
    print(f"  den = {list(weight.den)}")
    print(f"  max violation {weight.max_violation_db or 0.0:.3g} dB, mean excess {weight.mean_excess_db:.3f} "
          f"dB, max excess {weight.max_excess_db:.3f} dB, margin {weight.margin_db:g} dB")
    if weight.order_scan:
        print("  order  mean excess [dB]  max excess [dB]  fit time [s]")
        for n, mean, mx, t in weight.order_scan:
            print(f"  {int(n):5d}  {mean:16.3f}  {mx:15.3f}  {t:12.2f}")
    return 0

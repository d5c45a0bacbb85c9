"""``rsea-design export``: C header (and controller step) from a study's results."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..atomic import check_outputs
from ..errors import ConfigError, ExportError
from . import print_json

ORDER = 80

DESCRIPTION = """\
Write the firmware files of a design: a C99 header with every constant (units in a
comment on each, provenance, Q(z) as second-order sections for Direct Form II
transposed, compile-time size checks) and, with --source, the reference controller
step rsea_controller.c/.h (no allocation, no libm) and beside it the law's C, generated
by CasADi from the one definition of the law in rsea_design/controller (the Function the
simulation runs and the Python reference evaluates).

RESULTS is a study's results.json (or its folder), the TorqueController JSON of
`rsea-design synthesize --out`, or the JSON that `rsea-design smc --json` prints.
A results file is not trusted: the margin is recomputed from its Q(s) and W(s) (a stored
margin above that is refused; a file with no W is refused), every number is checked
against the physical ranges of rsea_design/export/bounds.py, and text from it reaches the
C files only escaped inside comments (see the README).

Before writing, the design is refused (exit 2, nothing written) when it holds NaN/inf,
when its discrete closed loop is unstable (torque loop: the exported difference
equations around the sampled actuator model, at the design's plant worm friction (the
mu the study identified from the effective inertia, else the parameter set's; 0 = the
ideal worm) and at the end points of the study's worm-friction range; an ideal-worm
instability that the plant's friction cures is printed as a note), when its verified margin is below the required one, or
when an SMC layer is non-positive or too thin for the sample time.

--verify compiles the files with the machine's C compiler (cc/gcc/clang, or $CC) as
strict C99, runs them over a 10 s sine and 10 s of the shipped real walk (or --log),
prints the maximum error against the Python reference, and exits 2 when it is above
1e-5 (double) or 1e-3 (float) of the command's range. For the torque loop it also checks
the loop on its closed-loop runs (the built-in sine and walk on the actuator model, and a
settle run: a 0.5 N m step held 0.5 s, then 1 s at zero): the fraction of time the command
sits at the torque limit (exit 2 above 5 %), the RMS tracking error against the one the
design's linear sampled loop predicts on the same desired torque (a warning above 2 x with
the knee fixed), and whether the output comes to rest (exit 2 when it still moves more than
max(0.02 N m, 4 encoder quanta of torque) peak-to-peak: a limit cycle). --target cortex-m3 also runs them on an
emulated Cortex-M3 (Debian's gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm) and
prints the instructions per step counted in the emulator.
"""


def register(subparsers) -> None:
    p = subparsers.add_parser("export", help="write the C firmware header and controller step",
                              description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results", metavar="RESULTS",
                   help="results.json of a study (or its folder), or a synthesis / SMC JSON")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="the folder every file is written into (default: RESULTS's folder)")
    p.add_argument("--header", metavar="OUT.h", default=None,
                   help="constants header, in --out's folder (default: the study's export.header, "
                        "else rsea_gains.h)")
    p.add_argument("--source", metavar="OUT.c", default=None,
                   help="also write the controller step OUT.c and its header OUT.h, in --out's "
                        "folder (default: the study's export.source, if any)")
    p.add_argument("--force", action="store_true",
                   help="replace existing files that are not an export of the same study")
    p.add_argument("--precision", choices=("float", "double"), default="float",
                   help="type of rsea_real_t and of every literal (default: float)")
    p.add_argument("--verify", action="store_true",
                   help="compile and compare with the Python reference before writing, and "
                        "check the closed loop (saturation, tracking, settling); exit 2 above "
                        "tolerance, above 5 %% at the torque limit, or on a limit cycle")
    p.add_argument("--log", metavar="LOG", action="append", default=None,
                   help="with --verify: a closed-loop log (theta_m, theta_h, tau_d) to replay, or "
                        "a walk (theta_h with contact or grf, e.g. from import gaitprint) to run "
                        "the loop over, instead of the built-in sine and walk; may repeat")
    p.add_argument("--params", metavar="NAME", default=None,
                   help="parameter set, when RESULTS does not name one (default: the study's)")
    p.add_argument("--controller", choices=("torque_loop", "smc"), default=None,
                   help="which design to export when RESULTS holds both (default: torque_loop)")
    p.add_argument("--min-margin-db", type=float, default=None,
                   help="required robust-stability margin [dB] (default: the study's "
                        "synthesis.q_filter.margin_db, else 15)")
    p.add_argument("--json", action="store_true", help="print the export report as JSON")
    p.add_argument("--target", metavar="CORE", choices=("cortex-m3",), default=None,
                   help="with --verify: also cross-compile the files for CORE (arm-none-eabi-gcc) "
                        "and run them on an emulated board (qemu-system-arm), compare with the "
                        "host build and Python, and print the instructions per step and their "
                        "share of the sample period (clock, CPI, memories: the study's target "
                        "section, else the LM3S8962's); exit 2 when the worst step exceeds "
                        "the target's max_share at its lowest CPI")
    p.set_defaults(func=run)


def stored_config(results: str) -> dict | None:
    """results.json's ``config`` (for ``--target``: its ``target`` section), None for another
    kind of RESULTS or an unreadable file (export_results names that problem)."""
    from ..document import RESULTS_FORMAT
    p = Path(results)
    p = p / "results.json" if p.is_dir() else p
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(doc, dict) or doc.get("format") != RESULTS_FORMAT:
        return None
    return doc.get("config") if isinstance(doc.get("config"), dict) else None


def stored_params(results: str) -> str | None:
    """The parameter-set file a results.json names (``config.actuator.params``), resolved
    against results.json's own folder (the one path rule); None for a shipped set's name or
    another kind of RESULTS (export then finds the set as before)."""
    from ..document import RESULTS_FORMAT, resolve_stored_path, results_path
    from ..limits import check_input_file
    from ..params import available_params
    p = results_path(results)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None                      # export_results names the problem
    if not isinstance(doc, dict) or doc.get("format") != RESULTS_FORMAT:
        return None
    act = (doc.get("config") or {}).get("actuator") if isinstance(doc.get("config"), dict) else None
    value = act.get("params") if isinstance(act, dict) else None
    if not isinstance(value, str) or value in available_params() or len(value) > 4096:
        return None
    ident = p.parent / "params_identified.yaml"
    if "smc" in (doc.get("stages") or {}) and ident.is_file() and "exported" in doc \
            and "params_identified.yaml" in doc.get("exported", []):
        return str(ident)                 # the identified set the SMC used
    path = resolve_stored_path(value, p.parent)
    try:
        check_input_file(path, "a parameter-set YAML file (or a shipped set's name)",
                         error=ConfigError)
    except ConfigError as err:
        raise ConfigError(f"{p}: config.actuator.params: found {value!r}: {err}") from None
    return str(path)


def run(args) -> int:
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from ..document import results_path
    from ..export import export_results, load_design, trajectory_from_log
    from ..export.target import require_tools, target_from_config
    from ..io import read_log

    out_dir = args.out if args.out is not None else str(results_path(args.results).parent)
    for flag in ("--header", "--source"):
        value = getattr(args, flag[2:])
        if value is not None:
            check_outputs(str(Path(out_dir) / value), [args.results, *(args.log or [])], flag=flag)
    if args.params is None:
        args.params = stored_params(args.results)
    target = None
    if args.target is not None:
        if not args.verify:
            raise ExportError("--target: needs --verify (the target runs the verify trajectories)")
        require_tools()
        target = target_from_config(stored_config(args.results), args.target)
    trajs = None
    if args.log:
        design = load_design(args.results, params=args.params, controller=args.controller,
                             min_margin_db=args.min_margin_db)
        trajs = [trajectory_from_log(read_log(p), design, name=str(p)) for p in args.log]
    try:
        rep = export_results(args.results, args.header, args.source, args.precision, args.verify,
                             params=args.params, controller=args.controller,
                             min_margin_db=args.min_margin_db, trajectories=trajs,
                             inputs=[*(args.log or []), args.params], out_dir=out_dir,
                             force=args.force, target=target)
    except ExportError as err:
        report = getattr(err, "report", None)
        if report is not None:
            print(report.table())
        raise
    if args.json:
        print_json(rep)
        return 0
    if rep.verify is not None:
        print(rep.verify.table())
    if rep.target is not None:
        print(rep.target.table())
    c = rep.check
    if rep.controller == "torque_loop":
        print(f"discrete closed loop: max |pole| {c.max_pole_modulus:.6f} (plant mu "
              f"{c.plant_worm_mu:g}: {c.plant_max_pole_modulus:.6f}"
              f"{'; range mu ' + ', '.join(f'{m:g}' for m in c.mu_checked) if c.mu_checked else ''}); "
              f"margin {c.margin_db:.2f} dB (required {c.margin_required_db:.2f} dB)")
        for n in c.notes:
            print(f"note: {n}")
    else:
        print(f"sliding layer: K T / Phi_min = {c.smc_layer_contraction:.3g} (< 2 required)")
    for f in rep.files:
        print(f"wrote {f}")
    return 0

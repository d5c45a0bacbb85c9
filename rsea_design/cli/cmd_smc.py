"""``rsea-design smc CONFIG.yaml [--json]``: optimize gait-phase boundary layers."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import ConfigError, did_you_mean
from . import add_progress_flags, print_json

ORDER = 50

_KEYS = ("phi_swing", "phi_stance", "transition_s", "rms_error_Nm", "chatter_Nm", "cost",
         "chatter_limit_Nm", "fixed", "sgn", "pareto")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "smc", help="optimize sliding-mode boundary layers (Phi_SW, Phi_ST) on a real walk",
        description="Simulate the RSEA sliding-mode torque loop of [JMD11] on the virtual bench "
                    "with the knee angle of a recorded walk imposed on the human side, and "
                    "optimize the swing and stance boundary layers and the transition time "
                    "against the chattering-vs-error cost of the config's `smc` section. "
                    "Prints the optimized layers, per-phase RMS torque error and chattering "
                    "[N m], the best fixed layer, plain sign SMC and the Pareto fronts.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="JSON keys: phi_swing, phi_stance [rad/s], transition_s, rms_error_Nm "
               "{swing, stance}, chatter_Nm {swing, stance}, cost, chatter_limit_Nm, fixed "
               "{phi, rms_error_Nm, chatter_Nm, cost}, sgn {rms_error_Nm, chatter_Nm}, pareto "
               "(points), and lambda_per_s, K_rad_s2, eta_rad_s2, sample_time_s, "
               "stance_grf_fraction, trace, ...")
    p.add_argument("config", metavar="CONFIG.yaml", help="study file with an `smc` section")
    p.add_argument("--json", action="store_true", help="print the whole result as JSON")
    p.add_argument("--gait", metavar="FILE", default=None,
                   help="run on another walk than smc.gait.file (e.g. the held-out one)")
    add_progress_flags(p)
    p.set_defaults(func=run)


def study_of(args) -> dict:
    """The one-section study of the command (a YAML mapping): the study file's ``name``,
    ``actuator`` and ``smc`` sections and ``identify.friction`` (what the smc stage takes), with
    ``--gait`` as ``smc.gait.file``, resolved here against the working directory (the shell
    names it). ``rsea-design smc`` runs it through the study's stages: the same design as the
    smc stage of ``rsea-design run`` on the same study."""
    from ..limits import read_yaml          # YAML: not loaded by building the parser
    raw = read_yaml(args.config, "config file")
    if "smc" not in raw:
        near = [k for k in map(str, raw) if did_you_mean(k, ["smc"])]
        hint = f" ('{near[0]}' is not 'smc': a typo?)" if near else ""
        raise ConfigError(f"{args.config}: no 'smc' section{hint}; found sections "
                          f"{', '.join(map(str, raw)) or 'none'}")
    study = {k: raw[k] for k in ("name", "actuator", "smc") if k in raw}
    friction = raw.get("identify", {}).get("friction") if isinstance(raw.get("identify"), dict) else None
    if friction is not None:
        study["identify"] = {"friction": friction}
    smc = study["smc"]
    if args.gait is not None and isinstance(smc, dict) and isinstance(smc.get("gait"), dict):
        study["smc"] = {**smc, "gait": {**smc["gait"], "file": str(Path(args.gait).absolute())}}
    return study


def run(args) -> int:
    # imported here, not at the top: `rsea-design --help` and the other commands do not load it
    from ..study.schema import validate_study
    from ..study.stages import run_stages

    cfg = validate_study(study_of(args), args.config)
    names = [n for n, present in (("actuator", cfg.actuator), ("identify.friction", cfg.identify))
             if present is not None] + ["smc"]
    design = run_stages(cfg, Path(args.config).absolute(), names)["smc"]
    if args.json:
        print_json({"kind": design.kind, **design.to_dict()})   # export reads the declared kind
        return 0
    d = design
    print(f"walk: {d.gait_file} ({d.n_strides} strides, {d.duration_s:.1f} s), "
          f"K = {d.K_rad_s2:.1f} rad/s^2, lambda = {d.lambda_per_s:g} 1/s")
    print(f"{'layer':<26}{'err SW':>9}{'err ST':>9}{'chat SW':>9}{'chat ST':>9}{'cost':>9}")
    print(f"{'varying %.3g/%.3g, %.3f s' % (d.phi_swing, d.phi_stance, d.transition_s):<26}"
          f"{d.rms_error_Nm['swing']:9.4f}{d.rms_error_Nm['stance']:9.4f}"
          f"{d.chatter_Nm['swing']:9.4f}{d.chatter_Nm['stance']:9.4f}{d.cost:9.4f}")
    f = d.fixed
    print(f"{'fixed %.3g' % f.phi:<26}{f.rms_error_Nm['swing']:9.4f}{f.rms_error_Nm['stance']:9.4f}"
          f"{f.chatter_Nm['swing']:9.4f}{f.chatter_Nm['stance']:9.4f}{f.cost:9.4f}")
    s = d.sgn
    print(f"{'sgn':<26}{s.rms_error_Nm['swing']:9.4f}{s.rms_error_Nm['stance']:9.4f}"
          f"{s.chatter_Nm['swing']:9.4f}{s.chatter_Nm['stance']:9.4f}{'':>9}")
    print(f"chatter limit {d.chatter_limit_Nm:g} N m; errors and chattering in N m, layers in rad/s")
    return 0

"""``rsea-design init rsea|crsea DIR``: a study and a parameter-set template for a new actuator."""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

from ..atomic import atomic_write
from ..errors import OutputError
from ..params import PARAMS_DIR, load_params
from ..resources import data_file
from . import print_json

ORDER = 15

_EPILOG = """\
Writes, into DIR (created; existing files are not overwritten):

  DIR/params.yaml   the parameter set of your actuator, in the data/params format: every
                    value is the shipped set's (bae2011_rsea or kong2012_crsea) marked
                    `assumed:` "template value ... measure it or replace it"; edit every one
  DIR/study.yaml    a study of it: identification from your logs (paths relative to
                    study.yaml, the one path rule: logs/...), uncertainty, synthesis or
                    SMC, report and firmware export

A compact RSEA (crsea) needs I_E = I_ww/N_W^2 + I_M to hold in its parameter set
(extended_inertia_kg_m2, worm_wheel_inertia_kg_m2, n_worm, motor_inertia_kg_m2): the
plant stage derives the worm friction mu from the identified effective inertia
I_ww/(N_W A(mu)) + I_M, and refuses a set that breaks it. The study's PID is
synthesis.pid.method: optimize (designed and verified on the identified plant); the
paper's pole placement is `method: poles`.

Put your logs into DIR/logs/ (or change the paths), e.g. with
`rsea-design bench all --params DIR/params.yaml --out DIR/logs` on the virtual bench,
then `rsea-design run DIR/study.yaml --out DIR/out`.
"""

_CRSEA_STUDY = """\
# A compact RSEA [TMECH12] of your own: from bench logs to a verified firmware header.
# Paths are relative to this file (the one path rule). Every log is to be measured on your
# actuator; the parameter set params.yaml holds your actuator's constants.
name: {name}
description: >-
  {name}: a new compact RSEA, identified from its own logs, PID optimized on the identified
  plant, Q(s) at a 15 dB robust-stability margin, Monte Carlo, firmware header.
actuator:
  type: crsea
  params: params.yaml
identify:
  inertia:
    log: logs/inertia.csv              # to be measured: open-loop multisine tau_m -> theta_m
  frf:
    logs:                              # to be measured: closed-loop sine dwells, one per amplitude
      - logs/closed_loop_frf_0.2Nm.csv
      - logs/closed_loop_frf_0.4Nm.csv
      - logs/closed_loop_frf_0.6Nm.csv
      - logs/closed_loop_frf_0.8Nm.csv
      - logs/closed_loop_frf_1.0Nm.csv
uncertainty:
  nominal: 1
  order: auto
synthesis:
  pid: {{method: optimize}}            # designed on the identified plant (method: poles = the paper's)
  q_filter: {{source: optimize, order: 2, margin_db: 15.0}}
  discretization: {{sample_time_s: {ts}, method: matched}}   # the template set's sample_time_s
  compare_paper_q: false
analysis:
  monte_carlo: {{samples: 40, seed: 0}}
report:
  title: "{name}: compact RSEA torque loop"
export:
  header: rsea_gains.h
  source: rsea_controller.c
  precision: float
"""

_RSEA_STUDY = """\
# An RSEA [JMD11] of your own: friction identified from its bench test, gait-phase
# sliding-mode control optimized on a walk, checked on a held-out walk, firmware header.
# Paths are relative to this file (the one path rule). Every log is to be measured on your
# actuator; the parameter set params.yaml holds your actuator's constants.
name: {name}
description: >-
  {name}: a new RSEA, friction identified from its own friction test, gait-phase SMC.
actuator:
  type: rsea
  params: params.yaml
identify:
  friction:
    log: logs/friction.csv             # to be measured: staircase torque sweeps, output free
    method: regression
    use_in_design: true
smc:
  gait:
    file: {gait}           # a walk (an imported gait file: rsea-design import gaitprint)
    held_out_file: null                # to be given: a walk the optimizer does not see (run evaluates it)
    side: rt
    duration_s: 15.0
    skip_s: 1.0
    body_mass_kg: 70.0                 # assumed: the wearer's mass
    grf_fraction: 0.05
  desired:
    method: profile
    profile: {{stance_flexion_Nm: 2.0, swing_flexion_Nm: 3.0, swing_extension_Nm: 3.0}}
  controller:
    lambda_per_s: 50.0
    eta_rad_s2: 20.0
    gain: bound
    uncertainty: {{a1: 0.2, a2: 0.2, a3: 0.2, inertia: 0.2, k: 0.1}}
  optimizer: {{grid_phi: 5, grid_transition: 2, max_evaluations: 20, verify_grid_phi: 5,
              verify_grid_transition: 2}}
report:
  title: "{name}: RSEA sliding-mode torque control"
export:
  header: rsea_smc_gains.h
  source: rsea_smc_controller.c
  precision: float
  controller: smc
"""

_TEMPLATE_NOTE = ("template value from the shipped set {base} ({what}); measure it on your "
                  "actuator or replace it, and give its `source:`")


def register(subparsers) -> None:
    """Add the ``init`` subcommand."""
    p = subparsers.add_parser(
        "init", help="write a study and a parameter-set template for a new actuator",
        description="Write DIR/params.yaml (a parameter-set template, every value marked "
                    "assumed:) and DIR/study.yaml (a study of it) for a new RSEA or compact RSEA.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("actuator", choices=["rsea", "crsea"], help="the actuator model")
    p.add_argument("dir", metavar="DIR", help="folder to write into (created)")
    p.add_argument("--name", default=None, help="the actuator's name (default: DIR's name)")
    p.set_defaults(func=run)


def params_template(actuator: str, name: str) -> str:
    """The parameter-set YAML of a new actuator: the shipped set's values, each ``assumed:``."""
    base = {"rsea": "bae2011_rsea", "crsea": "kong2012_crsea"}[actuator]
    raw = yaml.safe_load((PARAMS_DIR / f"{base}.yaml").read_text(encoding="utf-8"))
    values = {}
    for key, entry in raw["values"].items():
        what = entry.get("source") or "assumed there"
        values[key] = {"value": entry["value"], "unit": entry["unit"],
                       "assumed": _TEMPLATE_NOTE.format(base=base, what=" ".join(str(what).split()))}
    head = (f"# Parameter set of {name} ({actuator}), a template: every value below is the shipped\n"
            f"# set {base}'s and marked `assumed:`. Replace each with your actuator's (and its\n"
            "# `source:`: a datasheet, a measurement, a log).\n")
    if actuator == "crsea":
        head += ("# A compact RSEA needs I_E = I_ww/N_W^2 + I_M: extended_inertia_kg_m2 =\n"
                 "# worm_wheel_inertia_kg_m2 / n_worm^2 + motor_inertia_kg_m2 (within 1 %).\n")
    body = yaml.safe_dump({"name": name, "model": actuator,
                           "citation": f"{name}: a new actuator (values to be measured)",
                           "values": values}, sort_keys=False, width=100)
    return head + body + _DRIVE_TEMPLATE


#: the drive: section of a new parameter set, commented out: until it is stated, the loop is
#: designed and checked on the conservative assumptions (rsea_design.drive.DEFAULTS)
_DRIVE_TEMPLATE = """\
# The drive the firmware runs on (docs/formats.md). Not stated, it is assumed: one sample of
# transport delay (the command computed from sample k applied at k + 1) and a 0.2 ms current
# loop. State what you measured or read in a datasheet, e.g.:
# drive:
#   delay_samples: {value: 1, unit: samples, measured: "scope: encoder read to PWM update"}
#   current_lag_s: {value: 2.0e-4, unit: s, datasheet: "servo amplifier current loop 800 Hz"}
"""


def run(args) -> int:
    """Write the two files; print their paths."""
    d = Path(args.dir)
    if d.exists() and not d.is_dir():
        raise OutputError(f"{d}: exists and is not a folder; expected a folder for the new study")
    name = args.name or d.resolve().name or args.actuator
    files = {d / "params.yaml": params_template(args.actuator, name)}
    if args.actuator == "crsea":
        files[d / "study.yaml"] = _CRSEA_STUDY.format(
            name=name, ts=repr(float(load_params("kong2012_crsea").sample_time_s)))
    else:
        files[d / "study.yaml"] = _RSEA_STUDY.format(
            name=name, gait=data_file("gait", "healthy_young.csv").resolve())
    there = [str(p) for p in files if p.exists()]
    if there:
        raise OutputError(f"{there[0]}: exists; rsea-design init does not overwrite (choose "
                          "another DIR or remove the file)")
    (d / "logs").mkdir(parents=True, exist_ok=True)
    for p, text in files.items():
        atomic_write(p, text)
    print_json({"params": str(d / "params.yaml"), "study": str(d / "study.yaml"),
                "logs": str(d / "logs")})
    return 0

"""``rsea-design init rsea|crsea DIR``: a study and a parameter-set template for a new actuator."""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

from ..atomic import atomic_write, check_outputs, output_folder
from ..errors import ConfigError, OutputError, did_you_mean
from ..resources import data_file
from . import print_json

ORDER = 15

_EPILOG = """\
Writes, into DIR (created; existing files are not overwritten, a link among them or DIR/logs
is refused):

  DIR/params.yaml   the parameter set of your actuator, in the data/params format: every
                    value is the shipped set's (bae2011_rsea or kong2012_crsea) marked
                    `assumed:` "template value ... measure it or replace it"; edit every one
  DIR/study.yaml    a study of it: identification from your logs (paths relative to
                    study.yaml, the one path rule: logs/...), uncertainty, synthesis or
                    SMC, report and firmware export

  DIR/import_mapping.yaml
                    a commented mapping for `rsea-design import csv LOG --mapping ...`: which
                    of your logger's columns is which, in which unit (docs/guide/your-actuator.md)

Values of your actuator go in as flags (--n-worm 30 --n-spur 4 --spring-k 25
--extended-inertia 6.2e-5 --sample-time 0.001, or --set KEY=VALUE for any key), marked as
given. A compact RSEA (crsea) needs A(phi, 0) = (r_ww/r_wg) tan(phi) = N_W and
I_E = I_ww/N_W^2 + I_M: init derives worm_radius_ratio and the one inertia you did not give
(I_ww unless given) so that the set passes the plant stage as written; the plant stage
derives the worm friction mu from the identified effective inertia I_ww/(N_W A(mu)) + I_M,
and refuses a set that breaks either rule, naming the value to change. The study's PID is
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
description: {description}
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
  # designed on the identified plant and the drive (method: poles = the paper's). c_I = 0 (no
  # inertia cancellation): on a drive that delays the command by one sample (the assumption
  # when params.yaml states no drive) no PID with c_I = 1 meets the margin targets (measured on
  # a 1 kHz cRSEA); once the drive is stated, try 1 or `optimize` (slower: it tries five)
  pid: {{method: optimize, inertia_compensation: 0.0}}
  q_filter: {{source: optimize, order: 2, margin_db: 15.0}}
  discretization: {{sample_time_s: {ts}, method: matched}}   # params.yaml's sample_time_s
  compare_paper_q: false
analysis:
  monte_carlo: {{samples: 40, seed: 0}}
report:
  title: {title}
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
description: {description}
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
  title: {title}
export:
  header: rsea_smc_gains.h
  source: rsea_smc_controller.c
  precision: float
  controller: smc
"""

#: the values each template is filled with (after the name): (description, report title)
_TEXTS = {
    "crsea": ("{name}: a new compact RSEA, identified from its own logs, PID optimized on the "
              "identified plant, Q(s) at a 15 dB robust-stability margin, Monte Carlo, firmware "
              "header.", "{name}: compact RSEA torque loop"),
    "rsea": ("{name}: a new RSEA, friction identified from its own friction test, gait-phase "
             "SMC.", "{name}: RSEA sliding-mode torque control"),
}

#: the longest --name accepted (a label in the study, its report and its parameter set)
MAX_NAME_CHARS = 200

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
    p.add_argument("--name", default=None,
                   help="the actuator's name (default: DIR's name): 1 to 200 printable "
                        "characters, written into the YAML as a quoted value")
    for flag, (key, unit) in VALUE_FLAGS.items():
        p.add_argument(flag, type=float, default=None, dest=key, metavar="X",
                       help=f"{key} [{unit}]")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="any other value of the parameter set (repeatable), e.g. "
                        "--set motor_stall_torque_Nm=0.6")
    p.set_defaults(func=run)


#: the values most actuators differ in, as flags (crsea keys; --set reaches every key)
VALUE_FLAGS = {
    "--n-worm": ("n_worm", "1"), "--n-spur": ("n_spur", "1"),
    "--spring-k": ("spring_k_Nm_per_rad", "N m/rad"),
    "--extended-inertia": ("extended_inertia_kg_m2", "kg m^2"),
    "--motor-inertia": ("motor_inertia_kg_m2", "kg m^2"),
    "--sample-time": ("sample_time_s", "s"),
}


def given_values(args, actuator: str) -> dict[str, float]:
    """The values stated on the command line (flags and ``--set KEY=VALUE``), checked: known
    keys of the actuator's set, finite numbers; ConfigError (one line) naming the flag."""
    from ..params import CrseaParams, RseaParams
    fields = [f.name for f in dataclasses.fields(CrseaParams if actuator == "crsea" else RseaParams)
              if f.name not in ("name", "citation", "sources", "origin")]
    out: dict[str, float] = {}
    for flag, (key, _) in VALUE_FLAGS.items():
        v = getattr(args, key, None)
        if v is None:
            continue
        if key not in fields:
            raise ConfigError(f"{flag}: not a value of a {actuator} parameter set")
        out[key] = v
    for item in args.set:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or key not in fields:
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE with KEY one of the {actuator} "
                              f"set's values{did_you_mean(key, fields)}")
        try:
            out[key] = float(text)
        except ValueError:
            raise ConfigError(f"--set {key}: found {text!r}, expected a number") from None
    for key, v in out.items():
        if not math.isfinite(v) or v <= 0 and key not in _MAY_BE_ZERO_OR_NEGATIVE:
            raise ConfigError(f"{key}: found {v!r} on the command line, expected a finite number > 0")
    return out


#: values that may be zero or negative (friction bias, a nominal worm friction of 0)
_MAY_BE_ZERO_OR_NEGATIVE = ("friction_a1_Nm", "worm_friction_mu")


def params_template(actuator: str, name: str, given: dict[str, float] | None = None) -> str:
    """The parameter-set YAML of a new actuator: the shipped set's values, each ``assumed:``,
    with the ``given`` values in their place and, for a cRSEA, the dependent values (worm
    radius ratio, one inertia) derived from them, so that the set passes the plant stage as
    written (:func:`rsea_design.models.crsea.derive_dependent_values`)."""
    import yaml
    from ..limits import read_yaml
    from ..models.crsea import derive_dependent_values
    from ..params import PARAMS_DIR
    given = dict(given or {})
    base = {"rsea": "bae2011_rsea", "crsea": "kong2012_crsea"}[actuator]
    raw = read_yaml(PARAMS_DIR / f"{base}.yaml", "parameter-set file")
    numbers = {k: float(e["value"]) for k, e in raw["values"].items()} | given
    derived = derive_dependent_values(numbers, set(given)) if actuator == "crsea" else {}
    values = {}
    for key, entry in raw["values"].items():
        what = entry.get("source") or "assumed there"
        if key in given:
            note = {"source": f"given to rsea-design init ({key} = {given[key]:g}); say where it "
                              "comes from (a datasheet, a measurement)"}
        elif key in derived:
            note = {"assumed": f"derived by rsea-design init: {derived[key]}"}
        else:
            note = {"assumed": _TEMPLATE_NOTE.format(base=base, what=" ".join(str(what).split()))}
        value = numbers[key] if key in given or key in derived else entry["value"]
        values[key] = {"value": value, "unit": entry["unit"], **note}
    # comments hold only the toolkit's own text; the name is a YAML value (safe_dump)
    head = (f"# Parameter set of a new {actuator}, a template: every value below is the shipped\n"
            f"# set {base}'s and marked `assumed:`. Replace each with your actuator's (and its\n"
            "# `source:`: a datasheet, a measurement, a log).\n")
    if actuator == "crsea":
        head += ("# A compact RSEA needs I_E = I_ww/N_W^2 + I_M: extended_inertia_kg_m2 =\n"
                 "# worm_wheel_inertia_kg_m2 / n_worm^2 + motor_inertia_kg_m2 (within 1 %), and\n"
                 "# worm_radius_ratio = n_worm / tan(worm_angle_rad) (A(phi, 0) = N_W); change\n"
                 "# n_worm or an inertia with `rsea-design init` flags, which derive the others.\n")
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


def yaml_scalar(text: str) -> str:
    """``text`` as one YAML flow scalar on one line (double-quoted, every character that is
    not printable ASCII escaped): pasted after ``key: ``, it is that key's value and nothing
    else, whatever it holds (``: ``, ``#``, ``{}``, quotes, line breaks).

    >>> import yaml
    >>> yaml_scalar('x\\nvalues: {} # z')
    '"x\\\\nvalues: {} # z"'
    >>> yaml.safe_load("name: " + yaml_scalar("a: b\\n#c")) == {"name": "a: b\\n#c"}
    True
    """
    import yaml
    return yaml.safe_dump(text, default_style='"', allow_unicode=False,
                          width=float("inf")).rstrip("\n").removesuffix("\n...")


def check_name(name: str, given: bool) -> str:
    """The actuator's name, refused (one line) unless it is 1 to :data:`MAX_NAME_CHARS`
    printable characters (no line break, NUL or other control character)."""
    what = "--name" if given else "--name (default: DIR's name)"
    if not name or len(name) > MAX_NAME_CHARS or not name.isprintable():
        shown = repr(name) if len(name) <= 60 else f"{name[:60]!r}... ({len(name)} characters)"
        raise ConfigError(f"{what}: found {shown}; expected 1 to {MAX_NAME_CHARS} printable "
                          "characters (no line break or control character)")
    return name


def study_template(actuator: str, name: str, sample_time_s: float | None = None) -> str:
    """The study YAML of a new actuator; every value taken from outside the toolkit's own
    text (the name, the installed walk's path) is written by :func:`yaml_scalar`."""
    from ..params import load_params
    description, title = (t.format(name=name) for t in _TEXTS[actuator])
    values = {"name": yaml_scalar(name), "description": yaml_scalar(description),
              "title": yaml_scalar(title)}
    if actuator == "crsea":
        ts = sample_time_s if sample_time_s is not None else load_params("kong2012_crsea").sample_time_s
        return _CRSEA_STUDY.format(ts=repr(float(ts)),
                                   **values)
    return _RSEA_STUDY.format(gait=yaml_scalar(str(data_file("gait", "healthy_young.csv")
                                                   .resolve())), **values)


def run(args) -> int:
    """Write the two files; print their paths."""
    d = Path(args.dir)
    name = check_name(args.name if args.name is not None else
                      (d.resolve().name or args.actuator), args.name is not None)
    given = given_values(args, args.actuator)
    files = {d / "params.yaml": params_template(args.actuator, name, given),
             d / "study.yaml": study_template(args.actuator, name, given.get("sample_time_s")),
             d / "import_mapping.yaml": data_file("templates", "import_mapping.yaml")
             .read_text(encoding="utf-8")}
    check_outputs([*files, d / "logs"], root=d)
    there = [str(p) for p in files if p.exists()]
    if there:
        raise OutputError(f"{there[0]}: exists; rsea-design init does not overwrite (choose "
                          "another DIR or remove the file)")
    output_folder(d, "logs")
    for p, text in files.items():
        atomic_write(p, text, root=d)
    print_json({"params": str(d / "params.yaml"), "study": str(d / "study.yaml"),
                "logs": str(d / "logs"), "mapping": str(d / "import_mapping.yaml")})
    return 0

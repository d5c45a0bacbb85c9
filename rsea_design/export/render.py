"""Render the C files of a design from the jinja2 templates (pure text, no I/O).

Three files: the constants header (``rsea_gains.h`` by default: the ``#define``s,
Q(z) as second-order sections, compile-time size checks) and the reference step
``rsea_controller.h`` / ``rsea_controller.c``. Numbers are written exactly: in
double precision as the shortest literal that reads back to the same double, in
float as the shortest literal of the nearest float with an ``f`` suffix. The
same design gives byte-identical text (no date, no platform-dependent output).
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from types import SimpleNamespace

import jinja2
import numpy as np

from ..controller import smc_law, torque_law
from ..controller.design import ControllerDesign, SlidingModeDesign, TorqueLoopDesign
from ..errors import ExportError
from . import lawgen, qfixed
from .ctext import CIdent, CNum, CText, c_ident, c_name, c_text, finalize, strip_comments

TEMPLATE_DIR = Path(__file__).resolve().parent / "templates"
PRECISIONS = ("float", "double")
#: the constants header's macro of each parameter of the SMC law (``smc_law.PARAM_NAMES``)
SMC_PARAM_MACROS = {
    "sample_time_s": "RSEA_SAMPLE_TIME_S", "phi_swing_rad_s": "RSEA_PHI_SWING",
    "phi_stance_rad_s": "RSEA_PHI_STANCE", "phi_transition_s": "RSEA_PHI_TRANSITION_S",
    "smoothstep": "RSEA_PHI_SHAPE_SMOOTHSTEP", "lambda_per_s": "RSEA_SMC_LAMBDA",
    "gain_rad_s2": "RSEA_SMC_K", "a1_Nm": "RSEA_FRICTION_A1", "a2_Nm": "RSEA_FRICTION_A2",
    "a3_Nm_s_per_rad": "RSEA_FRICTION_A3", "inertia_kg_m2": "RSEA_SMC_INERTIA",
    "spring_k_Nm_per_rad": "RSEA_SPRING_K", "inertia_hat_kg_m2": "RSEA_SMC_INERTIA_HAT",
    "speed_filter_a": "RSEA_SMC_SPEED_FILTER_A", "accel_filter_a": "RSEA_SMC_ACCEL_FILTER_A",
    "inv_sign_width_s_per_rad": "RSEA_SMC_INV_SIGN_WIDTH",
    "grf_threshold_N": "RSEA_STANCE_GRF_THRESHOLD_N", "torque_limit_Nm": "RSEA_TORQUE_LIMIT_NM",
    "inv_sample_time_per_s": "RSEA_INV_SAMPLE_TIME", "ramp_step": "RSEA_PHI_RAMP_STEP",
    "inv_spring_k_rad_per_Nm": "RSEA_INV_SPRING_K", "inv_inertia_per_kg_m2": "RSEA_SMC_INV_INERTIA",
    "speed_filter_b": "RSEA_SMC_SPEED_FILTER_B", "speed_gain_per_s": "RSEA_SMC_SPEED_GAIN",
    "accel_gain_per_s": "RSEA_SMC_ACCEL_GAIN", "phi_span_rad_s": "RSEA_PHI_SPAN_RAD_S"}
if tuple(SMC_PARAM_MACROS) != smc_law.PARAM_NAMES:      # pragma: no cover - a coding error
    raise ImportError("export.render.SMC_PARAM_MACROS does not follow smc_law.PARAM_NAMES")
#: the constants header's macro of each scalar parameter of the torque loop
#: (``torque_law.PARAM_NAMES``)
TORQUE_PARAM_MACROS = {
    "tau_o_gain_Nm_per_rad": "RSEA_TAU_O_GAIN", "feedforward_gain": "RSEA_PID_FF",
    "kp": "RSEA_PID_KP", "i_b0": "RSEA_PID_I_B0", "i_b1": "RSEA_PID_I_B1", "d_a": "RSEA_PID_D_A",
    "d_b": "RSEA_PID_D_B", "inertia_comp_kg_m2": "RSEA_INERTIA_COMP",
    "inv_ts2_per_s2": "RSEA_INV_TS2", "torque_limit_Nm": "RSEA_TORQUE_LIMIT_NM",
    "output_torque_range_Nm": "RSEA_OUTPUT_TORQUE_RANGE_NM"}
if tuple(TORQUE_PARAM_MACROS) != torque_law.PARAM_NAMES:   # pragma: no cover - a coding error
    raise ImportError("export.render.TORQUE_PARAM_MACROS does not follow torque_law.PARAM_NAMES")


def c_literal(x: float, precision: str = "double") -> str:
    """A C literal of ``x`` that reads back exactly (double) or to the nearest float.

    >>> c_literal(0.001), c_literal(5.0), c_literal(1e-05), c_literal(0.1, "float")
    ('0.001', '5.0', '1e-05', '0.1f')
    >>> c_literal(1e-05, "float"), c_literal(-1.9295143323942572, "float")
    ('1.0e-05f', '-1.9295143f')
    """
    v = float(x)
    if not math.isfinite(v):
        raise ExportError(f"cannot write the non-finite value {v} into C")
    if precision == "float":
        with np.errstate(over="ignore"):
            f = np.float32(v)
        if not np.isfinite(f):
            raise ExportError(f"value {v} overflows a float")
        if f == 0 or 1e-4 <= abs(f) < 1e7:
            return CNum(np.format_float_positional(f, unique=True, trim="0") + "f")
        return CNum(np.format_float_scientific(f, unique=True, trim="0") + "f")
    s = repr(v)
    if not re.search(r"[.eE]", s):
        s += ".0"
    return CNum(s)


def _f32(x: float) -> float:
    return float(np.float32(x))


def _dc_scale(sec) -> float:
    """The factor on a biquad's numerator that keeps its DC gain sum(b)/(1 + a1 + a2) once
    its denominator is rounded to float (1 when there is no DC gain to keep)."""
    b0, b1, b2, a1, a2 = (float(c) for c in sec)
    den, denf, num = 1.0 + a1 + a2, 1.0 + _f32(a1) + _f32(a2), b0 + b1 + b2
    return (num / den) * denf / num if (den != 0 and num != 0 and denf != 0) else 1.0


def _round_biquad(sec, scale=None) -> tuple[float, ...]:
    """A biquad rounded to float with its DC gain kept: the denominator's coefficients are
    rounded first and the numerator rescaled (by ``scale``, default :func:`_dc_scale`) so
    that sum(b)/(1 + a1 + a2) stays the double-precision value (plain rounding of a low-pass
    with poles near z = 1 moves its DC gain by ~1e-5, which a Q loop turns into a drift)."""
    b0, b1, b2, a1, a2 = (float(c) for c in sec)
    scale = _dc_scale(sec) if scale is None else scale
    return (_f32(b0 * scale), _f32(b1 * scale), _f32(b2 * scale), _f32(a1), _f32(a2))


def _round_cascade(sos) -> tuple[tuple[float, ...], ...]:
    """The Q cascade rounded to float with its DC gain kept (:func:`_round_biquad`), the
    factor of a section whose numerator is a pure delay (one coefficient, exactly 1) moved
    onto the first section that has another numerator: the product of the sections' DC
    gains is the same, and the 1 stays exactly 1, a product the law leaves out
    (:func:`~rsea_design.controller.torque_law.one_coefficients`)."""
    def pure(sec):
        return sorted(float(c) for c in sec[:3]) == [0.0, 0.0, 1.0]

    scales = [_dc_scale(sec) for sec in sos]
    host = next((i for i, sec in enumerate(sos) if not pure(sec)), None)
    if host is not None:
        for i, sec in enumerate(sos):
            if pure(sec):
                scales[host] *= scales[i]
                scales[i] = 1.0
    return tuple(_round_biquad(sec, k) for sec, k in zip(sos, scales))


def as_exported(design: ControllerDesign, precision: str) -> ControllerDesign:
    """The design with every number as the C code holds it (float: rounded to float,
    biquads DC-gain preserving); the Python reference of a float export runs this.

    >>> from rsea_design.export.examples import paper_design
    >>> d = as_exported(paper_design(kp=2.0), "float")
    >>> b0, b1, b2, a1, a2 = d.q_sos[0]
    >>> abs((b0 + b1 + b2) / (1 + a1 + a2) - 1.0) < 1e-6     # Q(1) = 1 kept
    True
    """
    if precision == "double":
        return design
    changes = {}
    for f in dataclasses.fields(design):
        v = getattr(design, f.name)
        if f.name == "q_sos":
            changes[f.name] = _round_cascade(v)
        elif f.name == "accel_sos":
            changes[f.name] = _round_biquad(v)
        elif isinstance(v, float) and f.name not in ("margin_db", "margin_required_db") \
                and math.isfinite(v):
            changes[f.name] = _f32(v)
    return dataclasses.replace(design, **changes)


def _guard(name: str) -> CIdent:
    g = re.sub(r"[^A-Za-z0-9]", "_", Path(name).name).upper()
    if g[0].isdigit():
        g = "_" + g
    return c_ident(g, f"include guard of {name!r}")


def _env(precision: str) -> jinja2.Environment:
    """The templates' environment: strict undefined names, and a ``finalize`` that prints only
    the exporter's numbers, checked names and escaped text (:mod:`.ctext`)."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             trim_blocks=True, lstrip_blocks=True, autoescape=False,
                             finalize=finalize)
    env.filters["c"] = lambda x: c_literal(x, precision)
    return env


def _poly_text(num, den, var: str) -> str:
    def poly(c):
        n = len(c) - 1
        terms = []
        for i, a in enumerate(c):
            p = n - i
            if a == 0:
                continue
            coef = "" if (a == 1 and p > 0) else f"{a:.10g}" + ("" if p == 0 else " ")
            t = coef + ("" if p == 0 else var + ("" if p == 1 else f"^{p}"))
            terms.append(t)
        return " + ".join(terms).replace("+ -", "- ") or "0"
    return f"({poly(list(num))}) / ({poly(list(den))})"


def render_files(design: ControllerDesign, precision: str = "float",
                 header_name: str = "rsea_gains.h",
                 source_name: str = "rsea_controller.c") -> dict[str, str]:
    """The text of the C files, keyed by file name.

    In float the numbers are those of :func:`as_exported` (rounded to float, biquads
    with their DC gain kept). The SMC adds the law's generated unit, ``rsea_smc_law.c`` /
    ``.h`` (:func:`~.lawgen.law_files`), the torque loop its one, ``rsea_torque_law.c`` / ``.h``
    (:func:`~.lawgen.torque_files`), which the step includes.

    Parameters
    ----------
    design : ControllerDesign
    precision : {"float", "double"}
        The type of ``rsea_real_t`` and of every literal.
    header_name, source_name : str
        File names (the step's header is ``source_name`` with ``.h``).

    Examples
    --------
    >>> from rsea_design.export.examples import paper_design
    >>> files = render_files(paper_design(kp=2.0), "double")
    >>> sorted(files)      # doctest: +NORMALIZE_WHITESPACE
    ['rsea_controller.c', 'rsea_controller.h', 'rsea_gains.h', 'rsea_torque_law.c',
     'rsea_torque_law.h']
    >>> "#define RSEA_Q_NUM_SECTIONS 1" in files["rsea_gains.h"]
    True
    """
    if precision not in PRECISIONS:
        raise ExportError(f"precision: found {precision!r}, expected 'float' or 'double'")
    header_name = c_name(Path(header_name).name, "header", ".h")
    source_name = c_name(Path(source_name).name, "source", ".c")
    controller_header = c_name(source_name[:-2] + ".h", "source")
    if controller_header == header_name:
        raise ExportError(f"header {header_name!r} and the step's header {controller_header!r} "
                          "would be the same file; choose another --header or --source name")
    d = as_exported(design, precision)
    citation = d.params.citation if d.params is not None else ""
    law_header = c_name(lawgen.LAW_NAME + ".h", "law header")
    torque_law_header = c_name(lawgen.TORQUE_LAW_NAME + ".h", "law header")
    generated = ({lawgen.LAW_NAME} if isinstance(d, SlidingModeDesign)
                 else {lawgen.TORQUE_LAW_NAME})
    if {header_name, source_name, controller_header} & {g + ext for g in generated
                                                          for ext in (".c", ".h")}:
        raise ExportError(f"header {header_name!r} / source {source_name!r}: the names "
                          f"{', '.join(sorted(generated))} are the generated law's; choose "
                          "another name")
    names = dict(header_name=header_name, source_name=source_name,
                 controller_header=controller_header, law_header=law_header,
                 torque_law_header=torque_law_header)
    env = _env(precision)
    out = {}
    for blank in (False, True):
        ctx = _context(d, precision, citation, names, blank)
        files = {
            header_name: env.get_template("rsea_gains.h.j2").render(**ctx),
            controller_header: env.get_template("rsea_controller.h.j2").render(**ctx),
            source_name: env.get_template("rsea_controller.c.j2").render(**ctx),
        }
        if isinstance(d, SlidingModeDesign):
            files.update(lawgen.law_files(precision))
        else:
            files.update(lawgen.torque_files(precision, len(d.q_sos), *torque_law.exact_terms(d)))
        if not blank:
            out = files
    # every text field went into a comment: the code (comments removed) does not depend on them
    for name, text in out.items():
        bad = [ch for ch in text if not (ch == "\n" or 0x20 <= ord(ch) <= 0x7E)]
        if bad or strip_comments(text) != strip_comments(files[name]):
            raise ExportError(f"internal: {name}: text from the results reached the C code "
                              "(or a non-ASCII character was written); nothing written")
    return out


def _finite(x: float, field: str) -> float:
    v = float(x)
    if not math.isfinite(v):
        raise ExportError(f"{field}: found {v}, expected a finite number")
    return v


def _smc_context(d: SlidingModeDesign, precision: str) -> dict:
    """What the SMC templates map onto the generated law: its parameters (the numbers of
    :func:`~rsea_design.controller.smc_law.design_parameters`, as macros), state and
    measurement names, the initial state and the arrays' sizes."""
    try:
        p = smc_law.design_parameters(d)
    except ValueError as err:
        raise ExportError(str(err)) from None
    return dict(
        smc_p=SimpleNamespace(**{k: _finite(v, k) for k, v in p.items()}),
        smc_param_macros=[CIdent(SMC_PARAM_MACROS[k]) for k in smc_law.PARAM_NAMES],
        smc_states=[(c_ident(n, "state"), CText(smc_law.STATE_UNITS[n]))
                    for n in smc_law.STATE_NAMES],
        smc_init=[(c_ident(n, "state"), c_literal(v, precision))
                  for n, v in zip(smc_law.STATE_NAMES, smc_law.INITIAL_STATE)],
        smc_meas=[c_ident(n, "measurement") for n in smc_law.MEASUREMENT_NAMES],
        sizes=SimpleNamespace(**lawgen.sizes()))


def _torque_context(d: TorqueLoopDesign, precision: str) -> dict:
    """What the torque-loop templates map onto the generated law: its scalar parameters (the
    numbers of :func:`~rsea_design.controller.torque_law.scalar_parameters`, as macros), state
    and measurement names and the arrays' sizes."""
    if not d.q_sos:
        raise ExportError("q_sos: found no section, expected Q(z) as one or more biquads")
    p = torque_law.scalar_parameters(d)
    return dict(
        torque_p=SimpleNamespace(**{k: _finite(v, k) for k, v in p.items()}),
        torque_param_macros=[CIdent(TORQUE_PARAM_MACROS[k]) for k in torque_law.PARAM_NAMES],
        torque_states=[(c_ident(n, "state"), CText(torque_law.STATE_UNITS[n]))
                       for n in torque_law.PID_STATE_NAMES],
        torque_meas=[c_ident(n, "measurement") for n in torque_law.MEASUREMENT_NAMES],
        accel_law=tuple(_finite(v, "accel_sos") for v in torque_law.accel_law_sos(d)),
        sizes=SimpleNamespace(**lawgen.torque_sizes(len(d.q_sos), precision)),
        **(qfixed.context(d) if precision == "float" else {}))


def _context(d: ControllerDesign, precision: str, citation: str, names: dict,
             blank: bool) -> dict:
    """The templates' whole context: numbers (floats the templates format with ``c``, ints),
    checked identifiers and names, and text through :func:`~.ctext.c_text`. With ``blank``
    every text is a placeholder (the render whose code must equal the real one's)."""
    def text(value, field):
        return CText("text") if blank else c_text(value, field)

    crsea = isinstance(d, TorqueLoopDesign)      # else a SlidingModeDesign
    # the templates see the design's scalar numbers (everything else is text or a checked name,
    # built here); a template naming any other field fails (StrictUndefined)
    dd = {k: _finite(v, k) for k, v in d.numbers().items() if "[" not in k}
    dd["toolkit_version"] = text(d.toolkit_version, "provenance.toolkit_version")
    ts = dd["sample_time_s"]
    if not ts > 0:
        raise ExportError(f"sample_time_s: found {ts}, expected > 0 [s]")

    def c(x):
        return c_literal(x, precision)

    def c_list(xs):
        return CNum(", ".join(c(x) for x in xs))

    if crsea:
        dd.update(pid_method=text(d.pid_method, "pid_method"),
                  q_sos=tuple(tuple(_finite(c, "q_sos") for c in sec) for sec in d.q_sos),
                  accel_sos=tuple(_finite(c, "accel_sos") for c in d.accel_sos))
        law = dict(**_torque_context(d, precision), **_torque_texts(d, text))
    else:
        dd["phi_shape"] = c_ident(d.phi_shape, "phi_shape")
        law = _smc_context(d, precision)
    return dict(
        d=SimpleNamespace(**dd), precision=c_ident(precision, "precision"),
        ctype=CIdent("float" if precision == "float" else "double"),
        guard=_guard(names["header_name"]), controller_guard=_guard(names["controller_header"]),
        crsea=crsea, **names,
        study_text=text(d.study_name or "(none: exported from a stage result)", "study"),
        study_short=text(d.study_name or "(none)", "study"),
        config_hash_text=text(d.config_hash or "(none)", "provenance.config_hash"),
        actuator_text=text(d.actuator + (f" ({citation})" if citation else ""), "actuator"),
        identified_texts=[text(line, "identified") for line in d.identified],
        controller_title=CText("torque loop: PID + Q(z) of [TMECH12]" if crsea
                               else "gait-phase sliding mode of [JMD11]"),
        zero=c(0.0), one=c(1.0), c=c, c_list=c_list, **law)


def _torque_texts(d: TorqueLoopDesign, text) -> dict:
    """The torque loop's comment texts: the verified plant, Q(s), Q(z) and the margins."""
    src = d.plant_worm_mu_source or ""
    mu_word = ("identified from the effective inertia" if src.startswith("identified")
               else ("the ideal worm, A = N_W" if d.plant_worm_mu == 0 else "nominal"))
    return dict(
        plant_text=text(f"worm friction mu = {d.plant_worm_mu:.4g} ({mu_word})", "plant"),
        q_method_text=text(d.q_method or "(unnamed method)", "discrete.method"),
        margin_text=CNum(f"{_finite(d.margin_db, 'margin_db'):.2f}"),
        margin_required_text=CNum(f"{_finite(d.margin_required_db, 'margin_required_db'):.2f}"),
        q_cont=text(_poly_text(d.q_cont_num, d.q_cont_den, "s") if d.q_cont_num else "(not given)",
                    "Q"),
        q_disc=text(_poly_text(d.q_num, d.q_den, "z"), "discrete.Q_num"))

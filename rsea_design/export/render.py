"""Render the C files of a design from the jinja2 templates (pure text, no I/O).

Three files: the constants header (``rsea_gains.h`` by default: the ``#define``s,
Q(z) as second-order sections, compile-time size checks) and the reference step
``rsea_controller.h`` / ``rsea_controller.c``. Numbers are written exactly: in
double precision as the shortest literal that reads back to the same double, in
float as the shortest literal of the nearest float with an ``f`` suffix. The
same design gives byte-identical text (no date, no platform-dependent output).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import jinja2
import numpy as np

from ..controller.design import ControllerDesign
from ..errors import ExportError

TEMPLATE_DIR = Path(__file__).resolve().parent / "templates"
PRECISIONS = ("float", "double")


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
            return np.format_float_positional(f, unique=True, trim="0") + "f"
        return np.format_float_scientific(f, unique=True, trim="0") + "f"
    s = repr(v)
    if not re.search(r"[.eE]", s):
        s += ".0"
    return s


def _f32(x: float) -> float:
    return float(np.float32(x))


def _round_biquad(sec) -> tuple[float, ...]:
    """A biquad rounded to float with its DC gain kept: the denominator's coefficients are
    rounded first and the numerator rescaled so that sum(b)/(1 + a1 + a2) stays the
    double-precision value (plain rounding of a low-pass with poles near z = 1 moves its
    DC gain by ~1e-5, which a Q loop turns into a drift)."""
    b0, b1, b2, a1, a2 = (float(c) for c in sec)
    a1f, a2f = _f32(a1), _f32(a2)
    den, denf, num = 1.0 + a1 + a2, 1.0 + a1f + a2f, b0 + b1 + b2
    scale = (num / den) * denf / num if (den != 0 and num != 0 and denf != 0) else 1.0
    return (_f32(b0 * scale), _f32(b1 * scale), _f32(b2 * scale), a1f, a2f)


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
    import dataclasses

    changes = {}
    for f in dataclasses.fields(design):
        v = getattr(design, f.name)
        if f.name == "q_sos":
            changes[f.name] = tuple(_round_biquad(sec) for sec in v)
        elif f.name == "accel_sos":
            changes[f.name] = _round_biquad(v)
        elif isinstance(v, float) and f.name not in ("margin_db", "margin_required_db") \
                and math.isfinite(v):
            changes[f.name] = _f32(v)
    return dataclasses.replace(design, **changes)


def _guard(name: str) -> str:
    g = re.sub(r"[^A-Za-z0-9]", "_", Path(name).name).upper()
    if g[0].isdigit():
        g = "_" + g
    return g


def _env(precision: str) -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             trim_blocks=True, lstrip_blocks=True, autoescape=False)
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
    """The text of the three C files, keyed by file name.

    In float the numbers are those of :func:`as_exported` (rounded to float, biquads
    with their DC gain kept).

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
    >>> sorted(files)
    ['rsea_controller.c', 'rsea_controller.h', 'rsea_gains.h']
    >>> "#define RSEA_Q_NUM_SECTIONS 1" in files["rsea_gains.h"]
    True
    """
    if precision not in PRECISIONS:
        raise ExportError(f"precision: found {precision!r}, expected 'float' or 'double'")
    header_name = Path(header_name).name
    source_name = Path(source_name).name
    if not source_name.endswith(".c"):
        raise ExportError(f"source: found {source_name!r}, expected a file name ending in .c")
    if not header_name.endswith(".h"):
        raise ExportError(f"header: found {header_name!r}, expected a file name ending in .h")
    controller_header = source_name[:-2] + ".h"
    if controller_header == header_name:
        raise ExportError(f"header {header_name!r} and the step's header {controller_header!r} "
                          "would be the same file; choose another --header or --source name")
    d = as_exported(design, precision)
    crsea = d.controller == "torque_loop"
    from ..errors import RseaError
    from ..params import load_params

    try:
        citation = load_params(d.actuator).citation
    except (RseaError, OSError):   # a parameter set that moved: no citation in the comment
        citation = ""
    ts = d.sample_time_s
    ctx = dict(
        d=d, precision=precision, ctype="float" if precision == "float" else "double",
        header_name=header_name, source_name=source_name, controller_header=controller_header,
        guard=_guard(header_name), controller_guard=_guard(controller_header), crsea=crsea,
        citation=citation,
        controller_title=("torque loop: PID + Q(z) of [TMECH12]" if crsea
                          else "gait-phase sliding mode of [JMD11]"),
        zero=c_literal(0.0, precision), one=c_literal(1.0, precision),
        c=lambda x: c_literal(x, precision),
        # derived constants, computed exactly as rsea_design/controller/step.py does
        inv_ts2=1.0 / (ts * ts), inv_ts=1.0 / ts,
        tau_o_gain=d.n_spur * d.spring_k_Nm_per_rad,
        ff_gain=1.0 / (d.n_spur * d.n_worm),
        comp_gain=d.inertia_compensation * d.extended_inertia_kg_m2,
        inv_k=1.0 / d.spring_k_Nm_per_rad if d.spring_k_Nm_per_rad else 0.0,
        inv_i=(1.0 / d.smc_model_inertia_kg_m2) if d.smc_model_inertia_kg_m2 else 0.0,
        ramp_step=1.0 if d.phi_transition_s <= 0.0 else ts / d.phi_transition_s,
        grf_threshold=d.stance_grf_fraction * d.body_weight_N,
        inv_width=(1.0 / d.smc_sign_width_rad_s) if d.smc_sign_width_rad_s > 0.0 else 0.0,
        q_cont=(_poly_text(d.q_cont_num, d.q_cont_den, "s") if d.q_cont_num else "(not given)"),
        q_disc=_poly_text(d.q_num, d.q_den, "z") if crsea else "",
    )
    env = _env(precision)
    return {
        header_name: env.get_template("rsea_gains.h.j2").render(**ctx),
        controller_header: env.get_template("rsea_controller.h.j2").render(**ctx),
        source_name: env.get_template("rsea_controller.c.j2").render(**ctx),
    }

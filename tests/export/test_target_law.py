"""The cheaper step, the same law: selects on int conditions, no division by a design
constant, no product of a zero coefficient, and the post-processed C equal to the law."""

from __future__ import annotations

import re

import casadi as ca
import numpy as np

from rsea_design.controller import smc_law, torque_law
from rsea_design.export import lawgen


def _f0(text: str) -> str:
    start = text.index("static int casadi_f0(")
    return text[start:text.index("\n}\n", start)]


def test_branches_are_selects_on_int_conditions():
    for precision in ("float", "double"):
        for name, text in {**lawgen.law_files(precision),
                           **lawgen.torque_files(precision, 2, (4, 5, 7))}.items():
            if not name.endswith(".c"):
                continue
            body = _f0(text)
            # CasADi's form (c?a:0)+(!c?b:0) is gone: no sum of two one-sided selects (what
            # stays of the form c?a:0 is CasADi's if_else(c, a, 0): one select)
            one_sided = set(re.findall(r"\b(a\d+)=\(c\d+\?a\d+:0\);", body))
            sums = re.findall(r"\b=\((a\d+)\+(a\d+)\);", body)
            assert not any(x in one_sided and y in one_sided for x, y in sums), name
            conds = set(re.findall(r"\((c\d+)\?", body))
            assert conds and all(re.search(rf"int [^;]*\b{c}\b", body) for c in conds), name
            assert "arg[" in body and "]? arg[" not in body          # no null checks


def test_smc_divides_only_by_phi_and_in_tanh():
    # [JMD11] eq. 25: sat(S / Phi) and the rational tanh's quotient are the only divisions left;
    # 1/T, 1/k, 1/I and T/transition are parameters (smc_law.parameters), and so are the
    # filters' input gains (1 - a)/T, (1 - a_acc)/T, 1 - a and the layer's span
    body = _f0(lawgen.law_files("float")["rsea_smc_law.c"])
    assert len(re.findall(r"[^/*]/[^/*]", body)) == 2
    p = dict(zip(smc_law.PARAM_NAMES, smc_law.parameters(
        sample_time_s=1e-3, phi_swing_rad_s=2.0, phi_stance_rad_s=0.5, phi_transition_s=0.05,
        shape="smoothstep", lambda_per_s=20.0, gain_rad_s2=50.0, model=(0.1, 0.2, 0.3, 0.04, 160.0),
        inertia_hat_kg_m2=0.04, speed_filter_a=0.9, accel_filter_a=0.8, sign_width_rad_s=0.0,
        grf_threshold_N=30.0, torque_limit_Nm=10.0)))
    assert (p["inv_sample_time_per_s"], p["ramp_step"], p["inv_spring_k_rad_per_Nm"],
            p["inv_inertia_per_kg_m2"]) == (1.0 / 1e-3, 1e-3 / 0.05, 1.0 / 160.0, 1.0 / 0.04)
    assert (p["speed_filter_b"], p["speed_gain_per_s"], p["accel_gain_per_s"],
            p["phi_span_rad_s"]) == (1.0 - 0.9, (1.0 - 0.9) * (1.0 / 1e-3),
                                     (1.0 - 0.8) * (1.0 / 1e-3), 0.5 - 2.0)
    assert "(1.-" not in body and "1.0 - a" not in body


def test_zero_coefficients_are_not_multiplied_and_change_no_value():
    # kong2012_crsea's Q(z) has this pattern: a first-order section (a2 = 0) and a section
    # with b0 = b2 = 0 (its delay); the unit is the whole torque loop (torque_law.unit_function)
    sos = ((8.879e-06, 1.7758e-05, 8.879e-06, -0.9798, 0.0), (0.0, 0.99999, 0.0, -1.9807, 0.9825))
    zeros = (4, 5, 7)
    full = lawgen.torque_files("double", 2)["rsea_torque_law.c"]
    skip = lawgen.torque_files("double", 2, zeros)["rsea_torque_law.c"]
    assert _f0(full).count("*") - _f0(skip).count("*") == 3
    f, g = torque_law.q_function(2), torque_law.q_function(2, zeros)
    rng = np.random.default_rng(29)
    c = [x for s in sos for x in s]
    for _ in range(200):
        xq, v = rng.normal(size=5), rng.normal()
        a = np.asarray(f(xq, v, c)).ravel()
        b = np.asarray(g(xq, v, c)).ravel()
        assert np.array_equal(a, b)                 # equal values (+0 == -0)


def test_post_processed_c_is_the_law(tmp_path, gcc):
    """The SMC law's post-processed C against CasADi's own evaluation of the Function, in
    double, on random states and inputs (selects, CSE and the int conditions change no bit
    but a zero's sign)."""
    import subprocess

    files = lawgen.law_files("double")
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    f = smc_law.law_function()
    nx, nm, n_p = f.size1_in(0), f.size1_in(1), f.size1_in(2)
    rng = np.random.default_rng(7)
    rows = []
    for _ in range(300):
        x = rng.normal(size=nx)
        x[0] = rng.integers(0, 2)
        m = rng.normal(size=nm)
        m[6] = rng.integers(-1, 2)
        p = np.abs(rng.normal(size=n_p)) + 0.1
        p[4] = rng.integers(0, 2)
        rows.append((x, m, p))
    main = ['#include <stdio.h>', '#include "rsea_smc_law.h"', 'int main(void) {',
            f'  double x[{nx}], m[{nm}], p[{n_p}], xn[{nx}], u, s, phi; int i;',
            '  const double *arg[3]; double *res[4];',
            '  arg[0] = x; arg[1] = m; arg[2] = p; res[0] = xn; res[1] = &u; res[2] = &s; res[3] = &phi;',
            f'  while (1) {{ for (i = 0; i < {nx}; ++i) if (scanf("%lf", &x[i]) != 1) return 0;',
            f'    for (i = 0; i < {nm}; ++i) if (scanf("%lf", &m[i]) != 1) return 1;',
            f'    for (i = 0; i < {n_p}; ++i) if (scanf("%lf", &p[i]) != 1) return 1;',
            '    rsea_smc_law(arg, res, 0, 0, 0);',
            f'    for (i = 0; i < {nx}; ++i) printf("%.17g ", xn[i]);',
            '    printf("%.17g %.17g %.17g\\n", u, s, phi); } }']
    (tmp_path / "main.c").write_text("\n".join(main) + "\n")
    subprocess.run([gcc, "-std=c99", "-O2", "-ffp-contract=off", "main.c", "rsea_smc_law.c",
                    "-o", "law"], cwd=tmp_path, check=True)
    inp = "\n".join(" ".join(repr(float(v)) for v in np.concatenate(r)) for r in rows) + "\n"
    out = subprocess.run([str(tmp_path / "law")], input=inp, capture_output=True, text=True,
                         check=True).stdout.split("\n")
    for (x, m, p), line in zip(rows, out):
        c = np.array([float(v) for v in line.split()])
        ref = np.concatenate([np.asarray(o).ravel() for o in f(x, m, p)])
        assert np.array_equal(c, ref)
    assert isinstance(f, ca.Function)

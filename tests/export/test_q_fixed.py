"""The float export's Q loop in int64 fixed point (rsea_design/export/qfixed.py) against its
error bound: the C's q (read from the state) against the law's own Q cascade in double
(torque_law.q_function, CasADi) fed the same exact input tau_O - r, sample by sample."""

from __future__ import annotations

import ctypes
import subprocess

import casadi as ca
import numpy as np
import pytest

from .conftest import synthesis_results
from rsea_design.controller import torque_law
from rsea_design.export import load_design, qfixed, render_files, verify
from rsea_design.export.render import as_exported
from .test_q_antiwindup import _design_4khz

SHIM = r"""
#include <stddef.h>
#include "rsea_controller.h"
size_t shim_size(void) { return sizeof(rsea_controller_state_t); }
void shim_init(void *s) { rsea_controller_init((rsea_controller_state_t *)s); }
double shim_step(void *s, float th, float defl, float tau_d)
{
    rsea_measurement_t m = {0};
    m.motor_angle_rad = th;
    m.spring_deflection_rad = defl;
    m.desired_torque_Nm = tau_d;
    m.contact = -1;
    return (double)rsea_controller_step((rsea_controller_state_t *)s, &m);
}
/* q in N m: exact (|q_out| < 2^53) */
double shim_q(const void *s) { return (double)((const rsea_controller_state_t *)s)->q_out * 0x1p-40; }
"""


def _c_q(files, tmp, gcc, meas):
    for name, text in files.items():
        (tmp / name).write_text(text)
    (tmp / "shim.c").write_text(SHIM)
    srcs = sorted(n for n in files if n.endswith(".c")) + ["shim.c"]
    subprocess.run([gcc, "-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", *srcs,
                    "-o", "libq.so"], cwd=tmp, check=True)
    lib = ctypes.CDLL(str(tmp / "libq.so"))
    lib.shim_size.restype = ctypes.c_size_t
    lib.shim_step.argtypes = [ctypes.c_void_p, ctypes.c_float, ctypes.c_float, ctypes.c_float]
    lib.shim_step.restype = ctypes.c_double
    lib.shim_q.argtypes = [ctypes.c_void_p]
    lib.shim_q.restype = ctypes.c_double
    st = ctypes.create_string_buffer(lib.shim_size())
    lib.shim_init(st)
    q = np.empty(len(meas))
    for k, (th, defl, tau_d) in enumerate(meas):
        q[k] = lib.shim_q(st)                       # the q this sample's r uses
        lib.shim_step(st, th, defl, tau_d)
    return q


def _reference_q(d, meas):
    """The law's Q cascade (torque_law.q_function, double) on its input tau_O - r
    (torque_law._q_input), tau_O the fixed-point loop's gain (N_S k to 31 bits) times the
    float deflection (to 2^-53 relative in double); one CasADi mapaccum over the samples."""
    n = torque_law.n_sections(d)
    c = [float(v) for s in d.q_sos for v in s]
    m_g, s_g = qfixed.mantissa(torque_law.scalar_parameters(d)["tau_o_gain_Nm_per_rad"], "gain",
                               exact=False)
    gain = m_g * 2.0 ** -s_g
    big = float(d.output_torque_range_Nm)
    xq, w = ca.SX.sym("xq", 1 + 2 * n), ca.SX.sym("w", 2)
    v = torque_law._q_input(gain * w[0], w[1], xq[0], big)
    step = ca.Function("q_step", [xq, w], [torque_law.q_function(n)(xq, v, c)])
    m = np.asarray(meas, dtype=float)
    xs = step.mapaccum("q_walk", len(meas))(np.zeros(1 + 2 * n), m[:, 1:].T).full()
    q = np.r_[0.0, xs[0, :-1]]                        # the q each sample's r uses
    return q, bool(np.all(np.abs(m[:, 2] - q) <= big))


def _meas(d, tr):
    t = tr.rounded("float")
    return list(zip(t.motor_angle_rad, t.spring_deflection_rad, t.desired_torque_Nm))


def test_coefficients_are_exact_mantissas():
    # every float is M 2^-S with a 31-bit M; d = 1 + a1 + a2 of float a1, a2 too
    d = as_exported(_design_4khz(), "float")
    for sec in d.q_sos:
        terms = qfixed.section_terms(sec)
        b0, b1, b2, a1, a2 = sec
        for name, c in (("b1", b1), ("b2", b2), ("a2", a2), ("d", 1.0 + a1 + a2)):
            m, s = terms[name]
            assert 2 ** 30 <= abs(m) < 2 ** 31 and m * 2.0 ** -s == c
        assert terms["b0"] is None                  # b0 = 0: its product left out
    with pytest.raises(Exception, match="31-bit"):
        qfixed.mantissa(1.0 + 2.0 ** -40, "c")      # 41 significant bits


@pytest.mark.parametrize("which", ["paper 1 kHz", pytest.param("4 kHz", marks=pytest.mark.slow)])
def test_fixed_point_q_within_its_bound_on_the_walk(tmp_path, gcc, which):
    # the bench's walk (verify.walking_trajectory, 10 s): the loop stays closed (|tau_D - q|
    # < R throughout), so the bound of qfixed.rounding_bound holds sample by sample
    d = load_design(synthesis_results()) if which == "paper 1 kHz" else _design_4khz()
    tr = verify.walking_trajectory(d)
    meas = _meas(d, tr)
    dx = as_exported(d, "float")
    q_c = _c_q(render_files(d, "float"), tmp_path, gcc, meas)
    q_ref, closed = _reference_q(dx, meas)
    assert closed
    err = np.max(np.abs(q_c - q_ref))
    bound = qfixed.rounding_bound(dx, len(meas))
    print(f"{which}: max |q_C - q| = {err:.3g} N m, bound {bound:.3g} N m, "
          f"max |q| = {np.max(np.abs(q_ref)):.3g} N m")
    assert 0 < err <= bound
    # the bound spends at most 1 % of the float tolerance (verify.TOLERANCE: 1e-3 of the
    # command's range; here with R, a range the command cannot exceed by much, for it)
    assert bound < 1e-2 * verify.TOLERANCE["float"] * d.output_torque_range_Nm


@pytest.mark.slow
def test_fixed_point_q_within_its_bound_on_the_full_speed_walk(tmp_path, gcc):
    # test_q_antiwindup's full-speed walk: the command at its limit, r clamped at +-R much of
    # the time (the loop open there: the clamp only shrinks a difference, |clamp a - clamp b|
    # <= |a - b|); the closed loop's bound holds (measured, not derived, for the switching)
    d = _design_4khz()
    tr = verify.walking_trajectory(d, slow_down=1.0)
    meas = _meas(d, tr)
    dx = as_exported(d, "float")
    q_c = _c_q(render_files(d, "float"), tmp_path, gcc, meas)
    q_ref, closed = _reference_q(dx, meas)
    assert not closed                                 # the clamp did act
    err = np.max(np.abs(q_c - q_ref))
    bound = qfixed.rounding_bound(dx, len(meas))
    print(f"full speed: max |q_C - q| = {err:.3g} N m, bound {bound:.3g} N m")
    assert 0 < err <= bound

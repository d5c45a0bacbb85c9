"""The cone programs of the W fit stated for CLARABEL directly (uncertainty/conic.py)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import chebyshev as C

from rsea_design.uncertainty import fit_weights
from rsea_design.uncertainty.conic import sos_map


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_sos_certificates_are_nonnegative_on_the_interval(n):
    # random PSD Gram blocks -> a polynomial >= 0 on [-1, 1] (Markov-Lukacs), checked by numpy's
    # chebval on 4001 points; and its degree is n
    L, dims = sos_map(n)
    rng = np.random.default_rng(n)
    sv = []
    for d in dims:
        G = rng.standard_normal((d, d))
        G = G @ G.T
        sv += [G[i, j] * (1.0 if i == j else np.sqrt(2.0)) for j in range(d) for i in range(j + 1)]
    c = L @ np.asarray(sv)
    assert len(c) == n + 1
    y = np.linspace(-1, 1, 4001)
    assert C.chebval(y, c).min() >= -1e-12 * np.abs(c).max()


def test_the_fit_reports_its_solver_calls_and_problem_size():
    # variables of the largest program (step 1's): P, R and the peak slack M as Gram triangles
    # (Markov-Lukacs block sizes: order 1 -> 1 + 1, order 2 -> 2 + 1: 2 and 4 entries) + the slack
    w = np.logspace(0, 2, 20)
    fits = fit_weights((w, 0.01 * w), orders=(1, 2))
    assert fits[1].problem_size[0] == 3 * 2 + 1
    assert fits[2].problem_size[0] == 3 * 4 + 1
    # rows: at least the lower and upper bound at each of the 20 lines
    assert fits[2].problem_size[1] >= 2 * 20
    assert fits[2].solver_calls > fits[1].solver_calls > 0
    assert fits[2].solver_time_s >= fits[1].solver_time_s > 0

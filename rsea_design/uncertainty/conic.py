"""The cone programs of the W(s) fit, stated directly for CLARABEL (no modelling layer).

The fit (:mod:`.weight`) solves many small problems of one shape: the Chebyshev coefficients
of two polynomials P, R (and a third, M, the slack of the peak bound) kept nonnegative on
[-1, 1] by Markov-Lukacs sum-of-squares certificates, linear rows at the measured lines, and a
linear or quadratic objective. A modelling layer (cvxpy) recompiles each shape, and its
row scalings make the compiled tensor large: on the motor bench's 240 lines that took half of
the fit's time (profiled on 00336f1). Here the variables are the Gram matrices themselves (their
upper triangles, as CLARABEL's PSD cone takes them) and each problem is one sparse matrix.

Variables ``x = [svec(G_P...), svec(G_R...), svec(G_M...), extra...]``; an affine expression
is a pair ``(matrix over x, constant)``; CLARABEL's form is ``A x + s = b``, ``s`` in the cones.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.polynomial import chebyshev as C


def _gram_map(mult: np.ndarray, d: int, n: int) -> np.ndarray:
    """(n+1, d, d): Chebyshev coefficients of ``mult * T_i T_j`` (truncated to degree n)."""
    M = np.zeros((n + 1, d, d))
    for i in range(d):
        for j in range(d):
            c = C.chebmul(mult, C.chebmul(np.eye(d)[i], np.eye(d)[j]))
            c = c[: n + 1]
            M[: len(c), i, j] = c
    return M


def sos_map(n: int) -> tuple[np.ndarray, list[int]]:
    """``(L, dims)``: coefficients of a degree-n polynomial >= 0 on [-1, 1] as ``L @ svec``.

    Markov-Lukacs: ``s0 + (1 - y^2) s1`` (n even), ``(1 + y) s0 + (1 - y) s1`` (n odd), each
    ``s = b^T G b`` with G PSD of size ``dims``; ``svec`` stacks the upper triangles column by
    column with the off-diagonal entries times sqrt(2) (CLARABEL's PSD triangle cone).

    >>> L, dims = sos_map(2)
    >>> dims, L.shape
    ([2, 1], (3, 4))
    """
    if n % 2 == 0:
        m = n // 2
        pieces = [(np.array([1.0]), m + 1)] + ([(np.array([0.5, 0.0, -0.5]), m)] if m >= 1 else [])
    else:
        m = (n - 1) // 2
        pieces = [(np.array([1.0, 1.0]), m + 1), (np.array([1.0, -1.0]), m + 1)]
    cols, dims = [], []
    for mult, d in pieces:
        M = _gram_map(mult, d, n)
        for j in range(d):
            for i in range(j + 1):
                cols.append(M[:, i, i] if i == j else np.sqrt(2.0) * M[:, i, j])
        dims.append(d)
    return np.array(cols).T, dims


class SosLayout:
    """The variables of the fit of order n: P, R, M as SOS certificates, then ``extra`` scalars.

    ``p``, ``r``, ``m``: affine maps (matrix, constant) of their coefficient vectors; P and R
    carry the floors ``delta_p``, ``delta_r`` in their constant term.
    """

    def __init__(self, n: int, delta_p: float, delta_r: float):
        L, dims = sos_map(n)
        k = L.shape[1]
        self.n, self.dims, self.k = n, dims, k
        self.n_sos = 3 * k
        e0 = np.eye(n + 1)[0]

        def place(i, const):
            full = np.zeros((n + 1, self.n_sos))
            full[:, i * k:(i + 1) * k] = L
            return full, const

        self.p = place(0, delta_p * e0)
        self.r = place(1, delta_r * e0)
        self.m = place(2, np.zeros(n + 1))

    def psd_cones(self) -> list[tuple[int, int]]:
        """(first column, size) of each Gram block."""
        out, col = [], 0
        for _ in range(3):
            for d in self.dims:
                out.append((col, d))
                col += d * (d + 1) // 2
        return out


def aff(mat: np.ndarray, expr: tuple[np.ndarray, np.ndarray], nx: int) -> tuple[np.ndarray, np.ndarray]:
    """``mat @ expr`` as an affine map over ``nx`` variables (extra columns zero)."""
    M, c = expr
    out = np.zeros((mat.shape[0], nx))
    out[:, : M.shape[1]] = mat @ M
    return out, mat @ c


#: CLARABEL's status -> the fit's (as cvxpy named them)
_STATUS = {"Solved": "optimal", "AlmostSolved": "optimal_inaccurate",
           "PrimalInfeasible": "infeasible", "AlmostPrimalInfeasible": "infeasible",
           "DualInfeasible": "unbounded", "AlmostDualInfeasible": "unbounded"}


class SolveLog:
    """What the solver did in one fit: calls, solver time, the largest problem (variables, rows)."""

    def __init__(self):
        self.calls = 0
        self.time_s = 0.0
        self.size = (0, 0)

    def add(self, seconds: float, nx: int, rows: int) -> None:
        self.calls += 1
        self.time_s += seconds
        if rows > self.size[1]:
            self.size = (nx, rows)


def solve(layout: SosLayout, nx: int, q: np.ndarray, eq: tuple, ineq: tuple,
          options: dict, log: SolveLog, P: np.ndarray | None = None) -> tuple[str, np.ndarray | None]:
    """Minimize ``x'Px/2 + q'x`` s.t. ``eq`` (A x = b), ``ineq`` (A x <= b) and the Gram blocks
    PSD.

    Returns the status (``optimal``, ``optimal_inaccurate``, ``infeasible``, ``unbounded``,
    ``solver_error``) and x (None unless optimal or inaccurate).
    """
    # the solver and scipy.sparse here, not at the top: `rsea-design validate` (a W.json) imports
    # this module and solves nothing (docs/developers.md: heavy packages where they are used)
    import clarabel
    import scipy.sparse as sp

    blocks = [(eq[0], eq[1]), (ineq[0], ineq[1])]
    cones = [clarabel.ZeroConeT(eq[0].shape[0]), clarabel.NonnegativeConeT(ineq[0].shape[0])]
    for col, d in layout.psd_cones():
        t = d * (d + 1) // 2
        a = np.zeros((t, nx))
        a[:, col:col + t] = -np.eye(t)
        blocks.append((a, np.zeros(t)))
        cones.append(clarabel.PSDTriangleConeT(d))
    A = sp.csc_matrix(np.vstack([b[0] for b in blocks]))
    b = np.concatenate([b[1] for b in blocks])
    Pm = sp.csc_matrix((nx, nx)) if P is None else sp.triu(sp.csc_matrix(P)).tocsc()
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    for key, val in options.items():
        setattr(settings, key, val)
    t0 = time.perf_counter()
    try:
        sol = clarabel.DefaultSolver(Pm, np.asarray(q, dtype=float), A, b, cones, settings).solve()
    except BaseException as err:        # pyo3 raises a panic of the solver as a BaseException
        if not isinstance(err, Exception) and type(err).__name__ != "PanicException":
            raise                           # KeyboardInterrupt, SystemExit
        log.add(time.perf_counter() - t0, nx, A.shape[0])
        return "solver_error", None
    log.add(time.perf_counter() - t0, nx, A.shape[0])
    status = _STATUS.get(str(sol.status), "solver_error")
    x = np.asarray(sol.x, dtype=float) if status in ("optimal", "optimal_inaccurate") else None
    if x is not None and not np.isfinite(x).all():
        return "solver_error", None
    return status, x

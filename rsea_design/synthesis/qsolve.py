"""Q(s) solved (the "solver"): :func:`synthesize_q` states the :class:`~.qproblem.QProblem`,
:func:`solve_q` solves it for one order of :mod:`.qparam` with CasADi + IPOPT: several starts,
then exchange rounds, monotone in the order; results kept in this process by their inputs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import time

import casadi as ca
import numpy as np

from .. import progress, units
from ..diagnostics import warn
from ..errors import ConfigError, SynthesisError
from ..results import Result, timing_field
from ..solver import call_solver
from .pid import ipopt_options
from .qparam import bound_names, box_bounds, embed_lower, log_q2, q_eval, q_from_x, sections, x_from_den
from .qproblem import (DEFAULT_BAND, DEFAULT_GRID, PASSBAND_FRACTIONS, QProblem, bandwidth_3db,
                       passband_ok, passband_violations, q_response)


@dataclasses.dataclass(frozen=True)
class SolveStats(Result):
    """What the optimizer did."""

    kind = "solve_stats"
    #: the optimizer (ipopt)
    solver: str
    solve_time_s: float = timing_field()
    n_starts: int
    n_success: int
    #: its return status
    status: str
    objective: float
    grid_points: int
    rounds: int = 1


@dataclasses.dataclass(frozen=True)
class QDesign(Result):
    """An optimized Q(s) (descending powers of s) with its solve statistics.

    ``diagnostics``: the bounds active at the optimum (the |Q| peak cap, the passband
    ripple floor, a box bound on a pole, damping or numerator coefficient) and whether the
    lower order's optimum was kept (no better Q of this order found from it).
    """

    kind = "q_design"
    num: tuple[float, ...]
    den: tuple[float, ...]
    order: int
    margin_target_db: float
    stats: SolveStats
    diagnostics: tuple[str, ...] = ()


class QBoundWarning(UserWarning):
    """A bound of the Q synthesis (peak cap, ripple floor, box bound) is active at the optimum."""


def ipopt_opts(options):
    """Quiet IPOPT options of the Q problems, ``options`` merged over them."""
    return ipopt_options(options, max_iter=800, tol=1e-8)


def build_solver(order, nu_con, logw2_con, nu_band, level, peak, objective, options,
                 ripple=10 ** (-1 / 20), fractions=PASSBAND_FRACTIONS):
    """The CasADi NLP of one order: (solver, length of Q's decision vector, constraints)."""
    nx = sum(sections(order)) + (order - 1)
    x = ca.SX.sym("x", nx + (1 if objective == "bandwidth" else 0))
    xq = x[:nx]
    logq2 = log_q2(xq, order, ca.DM(nu_con))
    g = [ca.DM(logw2_con) + logq2 - 2 * math.log(level), logq2 - 2 * math.log(peak)]
    if objective == "bandwidth":
        fractions = np.asarray(fractions, dtype=float)
        nub = ca.exp(x[nx]) * ca.DM(fractions)
        # 1e-3 (0.009 dB) above the floors: an optimum that sits on a -3 dB shelf (order 4 does)
        # must not dip below it between the constraint points
        floor = np.where(fractions <= 0.5, 2 * math.log(ripple), math.log(0.5)) + 2 * math.log(1 + 1e-3)
        g.append(ca.DM(floor) - log_q2(xq, order, nub))
        f = -x[nx]
    else:
        are_b, aim_b, loga2_b, bre_b, bim_b = q_eval(xq, order, ca.DM(nu_band))
        s2 = ((are_b - bre_b) ** 2 + (aim_b - bim_b) ** 2) / ca.exp(loga2_b)
        f = ca.log(ca.sum1(s2) / len(nu_band))
    g = ca.vertcat(*g)
    solver = ca.nlpsol("qfilter", "ipopt", {"x": x, "f": f, "g": g}, ipopt_opts(options))
    return solver, nx, g.shape[0]


#: results of :func:`solve_q` in this process, by a digest of all its inputs: an order n
#: solves order n-1 first (monotone), so a loop over the orders reuses each lower optimum
_MEMO: dict[str, QDesign] = {}


def _memo_key(problem: QProblem, *rest) -> str:
    h = hashlib.sha256()
    wtf = problem.wtf
    if wtf is not None:
        h.update(np.asarray(wtf.num[0][0], float).tobytes() + b"|" + np.asarray(wtf.den[0][0], float).tobytes())
    h.update(b"#")
    for f in problem.frfs or ():           # Frf objects (QProblem.state)
        h.update(np.asarray(f.w_rad_s, float).tobytes() + np.asarray(f.response, complex).tobytes() + b";")
    envelope = getattr(problem.weight, "envelope", None) if problem.nominal is None else None
    for v in (problem.margin_db, problem.objective, problem.band_rad_s, problem.grid,
              problem.max_q_peak_db, problem.passband_ripple_db, problem.nominal, envelope, *rest):
        if isinstance(v, QDesign):
            v = (v.num, v.den, v.order, v.stats.objective)
        elif isinstance(v, dict):
            v = sorted((str(k), repr(x)) for k, x in v.items())
        h.update(repr(v).encode() + b",")
    return h.hexdigest()


def synthesize_q(weight=None, frfs=None, *, order: int = 2, margin_db: float = 15.0,
                 objective: str = "bandwidth", band_rad_s: tuple[float, float] = DEFAULT_BAND,
                 grid: tuple[float, float, int] = DEFAULT_GRID, max_q_peak_db: float = 1.0,
                 passband_ripple_db: float = 1.0, zeros: bool = False,
                 n_starts: int = 4, max_refinements: int = 3, solver_options: dict | None = None,
                 lower: QDesign | None = None, monotone: bool = True, nominal=1) -> QDesign:
    """Optimize Q(s) of ``order`` (2..4) under |W Q| <= 10^(-margin/20) (CasADi + IPOPT).

    Monotone in the order (``monotone``, default): an order n > 2 also starts from the
    order n-1 optimum (``lower``, else solved first with the same arguments) embedded with one
    more, far real pole (feasible: |Q| only drops) and keeps it when no start does better
    (the far pole costs at most ~1e-4 of the bandwidth).

    Parameters
    ----------
    weight : (num, den) or UncertaintyWeight or dict or TransferFunction, optional
        W(s). At least one of ``weight`` and ``frfs``.
    frfs : list of Frf or control.FRD, optional
        Measured closed loops of the PID; max_i |(G_i/G_nom - 1) Q| <= level at their lines,
        ``nominal`` the one W was fitted against (:func:`~rsea_design.uncertainty.weight_nominal`;
        None: the envelope the weight records).
    order, margin_db : int, float
        Order of Q (2 to 4); robust-stability margin [dB] (|W^-1/Q| >= margin).
    objective : {"bandwidth", "band"}
        ``"bandwidth"`` (default): the largest w_b with |Q(jw)| >= -3 dB up to w_b and >=
        -``passband_ripple_db`` up to w_b/2 (imposed at w_b r_k, r_k log-spaced in [1e-3, 1]);
        ``"band"``: the least mean |1 - Q(jw)|^2 over ``band_rad_s`` (with a free numerator it
        may trade the -3 dB bandwidth for a smaller low-frequency |1 - Q|).
    grid, max_q_peak_db : (float, float, int), float
        Log grid (w_min, w_max [rad/s], points) of the W constraint; the cap on |Q| [dB].
    zeros : bool
        Free numerator (relative degree 1); default all-pole like the paper's Q (with zeros
        the problem is badly conditioned, near pole-zero cancellations).
    n_starts, max_refinements, solver_options
        Starting points; exchange rounds (the local maxima of |W Q| above the level on the 10x
        denser verification grid become constraint points, solved again from the optimum);
        CasADi ``nlpsol`` options merged over quiet IPOPT defaults.

    Raises
    ------
    SynthesisError
        When no unit-DC-gain Q can meet the margin (says where and the best reachable
        margin), or when no start converges to a feasible Q.
    """
    if isinstance(order, bool) or not isinstance(order, int) or not 2 <= order <= 4:
        raise ConfigError(f"Q order: found {order!r}, expected an integer 2, 3 or 4")
    if isinstance(n_starts, bool) or not isinstance(n_starts, int) or n_starts < 1:
        raise ConfigError(f"n_starts: found {n_starts!r}, expected an integer >= 1")
    problem = QProblem.state(weight, frfs, margin_db=margin_db, objective=objective,
                             band_rad_s=band_rad_s, grid=grid, max_q_peak_db=max_q_peak_db,
                             passband_ripple_db=passband_ripple_db, nominal=nominal)
    return solve_q(problem, order, zeros=zeros, n_starts=n_starts, max_refinements=max_refinements,
                   solver_options=solver_options, lower=lower, monotone=monotone)


def solve_q(problem: QProblem, order: int, *, zeros: bool = False, n_starts: int = 4,
            max_refinements: int = 3, solver_options: dict | None = None,
            lower: QDesign | None = None, monotone: bool = True) -> QDesign:
    """The Q of ``order`` solving ``problem`` (see :func:`synthesize_q` for the arguments)."""
    key = _memo_key(problem, order, zeros, n_starts, max_refinements, solver_options, lower, monotone)
    if key in _MEMO:
        hit = _MEMO[key]
        if monotone and order > 2 and lower is None:
            # the order n-1 design this one started from (a memo hit too): its warnings come
            # first, as when it was computed, so a second run warns as the first did
            solve_q(problem, order - 1, zeros=zeros, n_starts=n_starts,
                    max_refinements=max_refinements, solver_options=solver_options)
        for d in hit.diagnostics:
            warn(d, QBoundWarning)
        return hit
    lbx, ubx = box_bounds(order, zeros)
    if problem.objective == "bandwidth":
        lbx.append(math.log(1e-4))
        ubx.append(math.log(1e3))
    starts = _starts(order, zeros, problem.objective, n_starts)
    emb = None
    if monotone and order > 2:
        if lower is None:
            lower = solve_q(problem, order - 1, zeros=zeros, n_starts=n_starts,
                            max_refinements=max_refinements, solver_options=solver_options)
        if lower.order != order - 1:
            raise ConfigError(f"lower: an order-{lower.order} Q given for order {order}; expected "
                              f"order {order - 1}")
        emb = _embedded(problem, lower, order)
        if emb is not None:
            x_emb = list(emb[0]) + ([math.log(emb[3] / problem.w_ref)]
                                    if problem.objective == "bandwidth" else [])
            starts.insert(0, [min(max(v, lo), hi) for v, lo, hi in zip(x_emb, lbx, ubx)])
    if problem.objective == "band" and not zeros:
        # |1 - Q|^2 has a plateau (Q ~ 0 in the band) that IPOPT walks into from poor starts;
        # start from the bandwidth-optimal Q instead (feasible, near the useful region)
        try:
            p = problem
            bw = QProblem.state(p.weight, p.frfs, margin_db=p.margin_db, grid=p.grid, nominal=p.nominal,
                                max_q_peak_db=p.max_q_peak_db, passband_ripple_db=p.passband_ripple_db)
            bw_q = solve_q(bw, order, n_starts=n_starts, max_refinements=max_refinements,
                           solver_options=solver_options)
            starts.insert(0, x_from_den(bw_q.den, order, problem.w_ref))
        except SynthesisError:
            pass
    run = _exchange_rounds(problem, order, starts, lbx, ubx, max_refinements, solver_options)
    out = _design(problem, order, run, emb, lbx, ubx, n_starts)
    if len(_MEMO) >= 32:
        _MEMO.pop(next(iter(_MEMO)))
    _MEMO[key] = out
    return out


def _starts(order: int, zeros: bool, objective: str, n_starts: int) -> list[list[float]]:
    """The multistart points: scaled pole frequencies, three dampings, random numerators."""
    rng = np.random.default_rng(12345)
    starts = []
    for j in range(n_starts):
        scales = [0.5, 1.0, 0.3, 1.5, 0.7, 1.2] if objective == "bandwidth" else [0.2, 0.35, 0.5, 0.8, 0.1, 1.0]
        scale = scales[j % 6] * (1 + 0.1 * (j // 6))
        x0 = []
        for kind in sections(order):
            x0 += [math.log(scale)] + ([math.log([0.7, 1.0, 0.5][j % 3])] if kind == 2 else [])
        x0 += list(0.1 * rng.standard_normal(order - 1)) if (j % 2 and zeros) else [0.0] * (order - 1)
        if objective == "bandwidth":
            x0.append(math.log(0.3 * scale))
        starts.append(x0)
    return starts


def _embedded(problem: QProblem, lower: QDesign, order: int):
    """(x, num, den, objective) of the lower optimum embedded in ``order`` (None: it does not
    fit the bounds); for the bandwidth, the largest w_b whose passband floors hold."""
    emb = embed_lower(lower, order, problem.w_ref)
    if emb is None:
        return None
    value = float(lower.stats.objective)
    if problem.objective == "bandwidth" and not passband_ok(emb[1], emb[2], value, problem.ripple):
        lo, hi = 0.0, value          # the largest w_b whose passband floors hold
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if passband_ok(emb[1], emb[2], mid, problem.ripple) else (lo, mid)
        value = lo
    return emb[0], emb[1], emb[2], value


def _new_points(problem: QProblem, num_c, den_c):
    """Constraint points to add after a round: the local maxima of |W Q| above the level and
    of |Q| above the peak cap on the verification grid (frequencies, log |W|^2 there)."""
    wdense, mdense = problem.w_dense, problem.m_dense
    qmag = np.abs(q_response(num_c, den_c, wdense))
    new_w, new_l = [], []
    if mdense is not None:
        prod = mdense * qmag
        viol = np.flatnonzero((prod > problem.level * (1 + 1e-4)) & (prod >= np.r_[0, prod[:-1]])
                              & (prod >= np.r_[prod[1:], 0]))
        new_w.append(wdense[viol])
        new_l.append(2 * np.log(mdense[viol]))
    vpk = np.flatnonzero((qmag > problem.peak * (1 + 1e-4)) & (qmag >= np.r_[0, qmag[:-1]])
                         & (qmag >= np.r_[qmag[1:], 0]))
    new_w.append(wdense[vpk])
    new_l.append(np.full(len(vpk), -700.0))
    return np.concatenate(new_w), np.concatenate(new_l)


def _exchange_rounds(problem: QProblem, order, starts, lbx, ubx, max_refinements, solver_options):
    """Solve on the grid, check on the 10x denser verification grid, add the violating local
    maxima (and passband dips) to the constraint points, solve again from the optimum."""
    p = problem
    nu_all, logw2_all = p.nu_con, p.logw2_con
    best, n_ok, status, rounds = None, 0, "", 0
    fractions = PASSBAND_FRACTIONS.copy()
    kept, best_x = None, None
    t0 = time.perf_counter()
    for rounds in range(1, max_refinements + 2):
        opts = dict(solver_options or {})
        if p.objective == "band" and rounds == 1:
            # the exact Hessian of log mean |1 - Q|^2 is indefinite far from the optimum and
            # IPOPT then walks to a flat Q ~ 0; L-BFGS converges reliably from the starts (the
            # exchange rounds start at the optimum, where L-BFGS's first step is too long)
            opts = {"ipopt.hessian_approximation": "limited-memory", **opts}
        if rounds > 1:
            opts = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-4, **opts}
        solver, nx, ng = build_solver(order, nu_all, logw2_all, p.nu_band, p.level, p.peak,
                                      p.objective, opts, p.ripple, fractions)
        best, n_round = None, 0
        # progress: the multi-start solves of the first round (an exchange round is one solve)
        round_starts = (progress.iterate(starts, f"Q synthesis, order {order}", unit="start")
                        if rounds == 1 else [list(best_x)])
        for x0 in round_starts:
            sol = call_solver(solver, x0=x0, lbx=lbx, ubx=ubx, lbg=-np.inf, ubg=0.0)
            st = solver.stats()
            status = st["return_status"]
            g = np.asarray(sol["g"]).ravel()
            ok = st["success"] or status == "Solved_To_Acceptable_Level"
            if ok and np.max(g) <= 1e-6:
                n_round += 1
                if best is None or float(sol["f"]) < best[1]:
                    best = (np.asarray(sol["x"]).ravel()[:nx], float(sol["f"]), status)
                    best_x = np.asarray(sol["x"]).ravel()
        if rounds == 1:
            n_ok = n_round
        if best is None:
            best, best_x = kept if kept is not None else (None, None)
            break
        kept = (best, best_x)
        num_c, den_c = q_from_x(best[0], order, p.w_ref)
        new_w, new_l = _new_points(p, num_c, den_c)
        new_r = (passband_violations(num_c, den_c, float(np.exp(best_x[nx]) * p.w_ref), p.ripple)
                 if p.objective == "bandwidth" else np.zeros(0))
        if len(new_w) == 0 and len(new_r) == 0:
            break
        fractions = np.concatenate([fractions, new_r])
        nu_all = np.concatenate([nu_all, new_w / p.w_ref])
        logw2_all = np.concatenate([logw2_all, new_l])
    return best, best_x, n_ok, status, rounds, nx, ng, time.perf_counter() - t0


def _design(problem: QProblem, order, run, emb, lbx, ubx, n_starts) -> QDesign:
    """The QDesign of the rounds' optimum (or of the embedded lower one, when it is better or
    nothing converged), with its diagnostics warned."""
    best, best_x, n_ok, status, rounds, nx, ng, elapsed = run
    objective, w_ref = problem.objective, problem.w_ref
    from_lower = best is None and emb is not None
    if from_lower:
        # no start converged: the lower order's optimum, embedded, is feasible (|Q| only drops)
        x_e = list(emb[0]) + ([math.log(emb[3] / w_ref)] if objective == "bandwidth" else [])
        best_x = np.asarray(x_e)
        best = (best_x[:nx], -math.log(emb[3] / w_ref) if objective == "bandwidth"
                else math.log(emb[3]), status)
    if best is None:
        raise SynthesisError(
            f"Q synthesis (order {order}, margin {problem.margin_db:g} dB): none of {n_starts} starts "
            f"converged to a Q meeting the margin (last IPOPT status: {status}); try a lower "
            f"margin, another order or more starts")
    num, den = q_from_x(best[0], order, w_ref)
    obj = float(np.exp(-best[1]) * w_ref) if objective == "bandwidth" else float(np.exp(best[1]))
    status_out, x_out = best[2], list(best[0])
    w_b = float(np.exp(best_x[nx]) * w_ref) if objective == "bandwidth" else math.nan
    diagnostics = []
    if objective == "bandwidth":
        bad_r = passband_violations(num, den, w_b, problem.ripple)
        if bad_r.size:
            diagnostics.append(
                f"order {order}: after {rounds} exchange round(s) |Q| still dips below the passband "
                f"floor at {bad_r.size} point(s) below w_b = {w_b:.4g} rad/s (first at "
                f"{w_b * bad_r[0]:.4g} rad/s); its -3 dB bandwidth is {bandwidth_3db(num, den):.4g} rad/s")
    if emb is not None:
        if objective == "bandwidth":
            new_v, low_v = bandwidth_3db(num, den), bandwidth_3db(emb[1], emb[2])
            worse = new_v < low_v
        else:
            new_v, low_v = obj, emb[3]
            worse = new_v > low_v
        if worse or from_lower:
            diagnostics.append(
                f"order {order}: none of {n_starts} starts converged to a feasible Q; the "
                f"order-{order - 1} optimum is kept, with a far real pole added" if from_lower else
                f"order {order}: no start did better than the order-{order - 1} optimum "
                f"({'-3 dB bandwidth' if objective == 'bandwidth' else 'objective'} {new_v:.6g} "
                f"against {low_v:.6g}); that Q is kept, with a far real pole added")
            num, den, obj = emb[1], emb[2], emb[3]
            status_out, x_out, w_b = "lower order kept", list(emb[0]), emb[3]
    notes = _active_bounds(problem, x_out, lbx, ubx, order, num, den, w_b)
    if notes:
        diagnostics.append(f"order {order}: bound(s) active at the optimum: " + "; ".join(notes))
    for d in diagnostics:
        warn(d, QBoundWarning)
    stats = SolveStats(solver="ipopt", solve_time_s=elapsed, n_starts=n_starts, n_success=n_ok,
                       status=status_out, objective=obj, grid_points=ng, rounds=rounds)
    return QDesign(num=tuple(num), den=tuple(den), order=order,
                   margin_target_db=float(problem.margin_db), stats=stats,
                   diagnostics=tuple(diagnostics))


def _active_bounds(problem: QProblem, x, lbx, ubx, order, num, den, w_b) -> list[str]:
    """What bounds the optimum touches: box bounds of x, the |Q| peak cap, the ripple floor."""
    notes = []
    for i, name in enumerate(bound_names(order)):
        lo, hi = lbx[i], ubx[i]
        if lo == hi:
            continue
        tol = 1e-4 * max(1.0, hi - lo)
        if x[i] <= lo + tol:
            notes.append(f"the {name} is at its lower bound")
        elif x[i] >= hi - tol:
            notes.append(f"the {name} is at its upper bound")
    wd, peak_db = problem.w_dense, problem.max_q_peak_db
    mag_db = units.db(q_response(num, den, wd))
    i = int(np.argmax(mag_db))
    if mag_db[i] >= peak_db - 0.01:
        notes.append(f"the peak cap on |Q| is active: {mag_db[i]:.3f} dB at {wd[i]:.4g} rad/s against "
                     f"max_q_peak_db {peak_db:g} dB (a higher cap trades peaking for bandwidth)")
    if problem.objective == "bandwidth" and np.isfinite(w_b):
        r = PASSBAND_FRACTIONS[PASSBAND_FRACTIONS <= 0.5]
        low = units.db(q_response(num, den, w_b * r))
        j = int(np.argmin(low))
        if low[j] <= -problem.passband_ripple_db + 0.01:
            notes.append(f"the passband ripple floor is active: |Q| = {low[j]:.3f} dB at "
                         f"{w_b * r[j]:.4g} rad/s (-{problem.passband_ripple_db:g} dB allowed up to half the bandwidth)")
    return notes

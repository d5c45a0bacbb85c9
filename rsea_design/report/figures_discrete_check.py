"""Figure of the discrete closed-loop check (draws from a DiscreteCheck; never designs)."""

from __future__ import annotations

from .mplfig import finish, subplots


def fig_pole_modulus(chk, ax=None):
    """Largest closed-loop |z| against the worm friction mu, the nominal plant marked.

    >>> from rsea_design.analysis.discrete import DiscreteCheck
    >>> c = DiscreteCheck(ts_s=1e-3, with_q=True, nominal_mu=0.2, nominal_max_pole_abs=0.99,
    ...                   nominal_stable=True, mu_grid=(0.2, 0.3), max_pole_abs=(0.99, 0.991),
    ...                   all_stable=True, stable_mu_min=0.2, stable_mu_max=0.3, ie_scale=1.0)
    >>> len(fig_pole_modulus(c).axes)
    1
    """
    own = ax is None
    fig, ax = subplots(ax, column="half", height=3.4)
    ax.plot(chk.mu_grid, chk.max_pole_abs, "b.-", label="max |z| over the range")
    ax.plot([chk.nominal_mu], [chk.nominal_max_pole_abs], "r*", ms=12,
            label=f"nominal plant, mu = {chk.nominal_mu:.4g}: |z| = {chk.nominal_max_pole_abs:.4f}")
    ax.axhline(1.0, color="k", ls="--", lw=1, label="|z| = 1 (stability limit)")
    ax.set_xlabel("worm friction mu [1]")
    ax.set_ylabel("largest closed-loop |z| [1]")
    ax.set_title(f"Discrete closed loop at T = {chk.ts_s * 1e3:g} ms, linearized bench "
                 f"({'PID + Q' if chk.with_q else 'PID only'})")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return finish(fig, own)

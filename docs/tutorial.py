# %% [markdown]
# # Tutorial: from bench logs to a firmware header, in Python
#
# The same pipeline as `rsea-design run studies/kong2012_crsea.yaml`, one stage a cell, on the
# logs shipped in `data/logs` (the compact RSEA of [TMECH12] on the virtual bench):
# logs -> FRFs -> uncertainty weight W(s) -> Q(s) -> Bode plot -> C header.
# Every stage is one import away and returns a frozen result with a short `repr`; in Jupyter
# (and on this page) a result shows as a table: value +- standard error and unit a row, its
# transfer functions written out, its verdict when it has one. `result.plot()` draws the
# report's figure of it; the controller hands out named python-control systems. This file is a script
# in percent format (`# %%` cells): open it in VS Code, Spyder or JupyterLab (jupytext) as a
# notebook, or run it with `python docs/tutorial.py`; `make test` runs it
# (`tests/test_tutorial.py`).

# %%
import json
from pathlib import Path

import control
from matplotlib.figure import Figure

import rsea_design
from rsea_design.errors import ExportError
from rsea_design.export import export_results
from rsea_design.identify import sine_dwell_frf
from rsea_design.io import read_log
from rsea_design.synthesis import design_torque_controller
from rsea_design.uncertainty import fit_weight


def find_logs() -> Path:
    """data/logs of this checkout (or of ``rsea-design examples DIR`` copied into the cwd)."""
    here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
    for root in (here.parent, here, Path.cwd()):
        if (root / "data" / "logs" / "closed_loop_frf_0.2Nm.csv").is_file():
            return root / "data" / "logs"
    raise FileNotFoundError("data/logs not found: run from the repository root, or copy the "
                            "examples with `rsea-design examples DIR` and run from DIR")


LOGS = find_logs()
print(rsea_design.__version__, LOGS.name)

# %% [markdown]
# ## 1. Logs -> FRFs
# Five sine-dwell logs of the PID torque loop (tau_d -> tau_o, 0.2 to 1.0 N m, [TMECH12]
# Fig. 9). `sine_dwell_frf` reads the dwell frequencies and windows from each log's metadata.
# An `Frf` converts to a `control.FRD` (and back with `Frf.from_frd`); every stage below takes
# either.

# %%
logs = [read_log(p) for p in sorted(LOGS.glob("closed_loop_frf_*Nm.csv"))]
frfs = [sine_dwell_frf(log) for log in logs]
frds = [f.to_frd() for f in frfs]
print(frfs[0])
print(f"|G| at {frds[0].omega[-1]:.0f} rad/s: {abs(frds[0].frdata[0, 0, -1]):.3f}")

# %% [markdown]
# ## 2. FRFs -> uncertainty weight W(s)
# W(s) over-bounds |G_i(jw)/G_nom - 1| with G_nom = 1 (the paper's W Delta = G_RO - 1), as a
# convex fit of a stable, minimum-phase W. Here of order 2, from the FRDs.

# %%
W = fit_weight(frds, order=2)
print(f"W(s) of order {W.order}, max violation {W.max_violation_db:.2g} dB")
W      # a notebook shows the result as a table (its _repr_html_ / _repr_markdown_)

# %% [markdown]
# ## 3. W -> Q(s), verified and discretized
# Q(s) of order 2 with the largest -3 dB bandwidth under |W Q| <= -15 dB (and, pointwise, under
# the measured |G_i - 1| |Q|), the PID of [TMECH12] (poles 10, 10 rad/s, K_P = 5), Q(z) by
# pole-zero matching at 1 kHz. The call checks the sampled loop on the parameter set's drive
# (`params.drive`: its delay and current lag) and warns here, a `DesignWarning` pointing at this
# line: at 1 kHz on the ideal worm this PID is unstable (section 5).

# %%
tc = design_torque_controller(W, frds, order=2, margin_db=15.0, n_starts=2, ts=1e-3,
                              params="kong2012_crsea")
print(f"margin {tc.margin_db:.2f} dB (target {tc.margin_target_db:g} dB), "
      f"Q bandwidth {tc.q_bandwidth_rad_s:.1f} rad/s")
Q, Qz, C = tc.q_tf(), tc.q_z(), tc.pid_tf()
print(Qz.dt, C)
loop = tc.loop("kong2012_crsea", mu=0.2)       # tau_d, tau_h -> tau_o, worm friction 0.2
print(loop.input_labels, "->", loop.output_labels)
tc

# %% [markdown]
# Q(z) in second-order sections, SciPy's layout (b0, b1, b2, 1, a1, a2): `scipy.signal.sosfilt`
# runs them as they are (here the step response of Q(z), which settles at Q(1) = 1).

# %%
import numpy as np  # noqa: E402
import scipy.signal  # noqa: E402

step = scipy.signal.sosfilt(tc.discrete.q_sos, np.ones(200))
print(np.shape(tc.discrete.q_sos), f"Q(z) step after 0.2 s: {step[-1]:.4f}")

# %% [markdown]
# ## 4. Bode plots, into axes you give
# `tc.plot()` is the report's margin figure (`fig_margin`); like every result's `.plot()` it
# draws into the `ax` you pass (here the top two axes); python-control's responses of the
# named loop go into the third. In a notebook, `fig, axes = plt.subplots(3, 1)` works the
# same; a `Figure` made directly needs no backend. `control.bode_plot([Q, W.tf(), C])` labels
# its lines with the systems' names: Q, W, PID.

# %%
fig = Figure(figsize=(8, 9))
axes = fig.subplots(3, 1, sharex=True)
tc.plot(frfs=frfs, ax=axes[:2])
for i, f in enumerate(frfs):
    axes[2].semilogx(f.w_rad_s, control.mag2db(abs(f.response)), ".", color="0.6", ms=3,
                     label="measured G_i (saturation, sampling)" if i == 0 else None)
for mu in (0.0, 0.2):
    resp = tc.loop(mu=mu)[0, 0].frequency_response(frds[0].omega)
    axes[2].semilogx(resp.omega, control.mag2db(resp.magnitude.ravel()), label=f"G*_DO, mu = {mu:g}")
axes[2].set_ylabel("|tau_o / tau_d| [dB]")
axes[2].set_xlabel("frequency [rad/s]")
axes[1].set_xlabel("")
axes[2].legend(fontsize=7)
fig.savefig("tutorial-bode.png", dpi=80, bbox_inches="tight")

named = Figure(figsize=(8, 5))
bode = control.bode_plot([Q, W.tf(), C], omega=np.logspace(-1, 3.5, 300),
                         ax=named.subplots(2, 1, squeeze=False))
named.savefig("tutorial-named.png", dpi=80, bbox_inches="tight")
print(sorted(p.name for p in Path.cwd().glob("tutorial-*.png")),
      [t.get_text() for t in bode.legend.flat[0].get_texts()])

# %% [markdown]
# ## 5. The firmware header
# As a user would: the design written as the JSON `rsea-design synthesize --out` writes (a
# TorqueController declaring its kind), then `export_results`. The export checks the sampled loop
# first, and with the ideal worm (mu = 0) the paper's PID (K_P = 5) is unstable at 1 kHz
# (the bench's worm friction, mu near 0.2, is what stabilizes it), so it refuses:

# %%
Path("synthesis.json").write_text(json.dumps({"kind": tc.kind, **tc.to_dict()}))
try:
    export_results("synthesis.json", "rsea_gains.h")
except ExportError as err:
    print("refused:", str(err)[:200], "...")

# %% [markdown]
# The route that exports is a study: its plant stage identifies the worm friction from the
# open-loop inertia log, and the export checks the loop at that mu and over the Monte Carlo
# range. The same run as the CLI's, in memory, here on a copy of the shipped study without the
# slow stages (friction map, Monte Carlo, report):

# %%
import yaml  # noqa: E402

from rsea_design.study import run_study  # noqa: E402

study = yaml.safe_load((LOGS.parents[1] / "studies" / "kong2012_crsea.yaml").read_text())
for key in ("analysis", "report"):
    study.pop(key)
study["identify"].pop("friction")
study["identify"]["inertia"]["log"] = str(LOGS / "inertia.csv")
study["identify"]["spring"]["log"] = str(LOGS / "spring.csv")
study["identify"]["frf"]["logs"] = [str(p) for p in sorted(LOGS.glob("closed_loop_frf_*Nm.csv"))]
study["synthesis"]["q_filter"].update(order=2, starts=2)
study["synthesis"]["compare_paper_q"] = False
Path("study.yaml").write_text(yaml.safe_dump(study))
run = run_study("study.yaml", "out", quiet=True)
print(run.results["plant"])
print([p.name for p in run.exported])
print(next(line for line in (Path("out") / "rsea_gains.h").read_text().splitlines()
           if line.startswith("#define RSEA_PID_KP")))

"""rsea-design: identification, uncertainty, synthesis and firmware export for rotary SEAs.

The pipeline, one subpackage a stage::

    io -> identify -> uncertainty -> synthesis / smc -> analysis -> report / export

Models and equations follow Kong, Bae & Tomizuka [JMD11], [TMECH12].
"""

__version__ = "0.1.0"

import importlib  # noqa: E402
import sys  # noqa: E402

from .errors import RseaError  # noqa: E402

#: the main entry point of each stage, importable as ``rsea_design.<name>`` (loaded on first
#: use, so that ``import rsea_design`` stays light for worker processes and for the console
#: script, which handles Ctrl-C from its first line: rsea_design/console.py): name -> module
ENTRY_POINTS = {
    "load_params": "params",
    "read_log": "io", "read_frf": "io", "Frf": "io", "Log": "io",
    "identify_friction": "identify", "identify_inertia": "identify", "identify_spring": "identify",
    "sine_dwell_frf": "identify", "h1_frf": "identify",
    "uncertainty_envelope": "uncertainty", "fit_weight": "uncertainty",
    "design_torque_controller": "synthesis", "synthesize_q": "synthesis", "verify_q": "synthesis",
    "pid_from_poles": "synthesis", "joint_design": "synthesis",
    "design_smc": "smc", "load_smc_config": "smc",
    "discrete_check": "analysis", "discrete_loop": "analysis", "monte_carlo": "analysis",
    "load_study": "study", "run_study": "study", "run_jobs": "study",
    "build_report": "report", "collect_figures": "report",
    "export_design": "export", "export_results": "export", "load_design": "export",
}

__all__ = ["__version__", "RseaError", *ENTRY_POINTS]


def lazy_names(package: str, names: dict[str, str]):
    """``(__getattr__, __dir__)`` of a package whose public names load on first use (PEP 562):
    ``names`` maps each name to the submodule of ``package`` that defines it. Importing the
    package imports none of them; ``from package import name`` works as before."""

    def __getattr__(name):
        mod = names.get(name)
        if mod is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{mod}"), name)

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(names))

    return __getattr__, __dir__


__getattr__, __dir__ = lazy_names(__name__, ENTRY_POINTS)

"""rsea-design: identification, uncertainty, synthesis and firmware export for rotary SEAs.

The pipeline, one subpackage a stage::

    io -> identify -> uncertainty -> synthesis / smc -> analysis -> report / export

Models and equations follow Kong, Bae & Tomizuka [JMD11], [TMECH12].
"""

__version__ = "0.1.0"

import importlib  # noqa: E402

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
    "design_smc": "smc",
    "discrete_check": "analysis", "discrete_loop": "analysis", "monte_carlo": "analysis",
    "load_study": "study", "run_study": "study", "run_jobs": "study",
    "build_report": "report", "collect_figures": "report",
    "export_design": "export", "export_results": "export", "load_design": "export",
}

__all__ = ["__version__", "RseaError", *ENTRY_POINTS]


def lazy_names(namespace: dict, names: dict[str, str]):
    """``(__all__, __getattr__, __dir__)`` of a package (its ``globals()``) whose names load on first
    use (PEP 562): ``names`` maps names (space-separated) to the submodule defining them; importing
    the package imports none of them, ``from package import name`` works as before."""
    package, where = namespace["__name__"], {n: mod for key, mod in names.items() for n in key.split()}

    def __getattr__(name):
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{where[name]}"), name)

    __getattr__.names = where        # name -> submodule (tests/test_import_order.py reads it)
    return list(where), __getattr__, lambda: sorted({*namespace, *where})


class LazyModule:
    """A heavy third-party module imported on its first attribute use (``control =
    LazyModule("control")`` at a module's top, where ``import control`` stood): python-control
    takes 1.5 s to import (scipy.signal, scipy.stats, matplotlib.pyplot), which a study that uses
    no transfer function (the SMC of [JMD11]) need not pay. The import is Python's own
    (``importlib.import_module``, under the import lock: safe from threads)."""

    def __init__(self, name: str):
        self._name = name

    def __getattr__(self, attr: str):
        value = getattr(importlib.import_module(self._name), attr)
        setattr(self, attr, value)
        return value


_, __getattr__, __dir__ = lazy_names(globals(), ENTRY_POINTS)

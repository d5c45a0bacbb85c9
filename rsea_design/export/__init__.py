"""Firmware export: C header and controller step from a design, verified against Python.

- :func:`design_from_results`: typed stage results -> TorqueLoopDesign or SlidingModeDesign;
  :func:`load_design`: the same from a document of a declared kind (a study ``results.json``,
  synthesize's JSON, an SmcDesign);
- :func:`check_design`: the refusals (non-finite numbers, unstable discrete loop, margin);
- :func:`render_files`: the C files from the jinja2 templates (``templates/``);
- :func:`verify_design`, :func:`verify_files`: compile with the machine's C compiler and
  compare with :mod:`rsea_design.controller` over trajectories;
- :func:`export_design`, :func:`export_results`: all of it, then write atomically.
"""

from .adapter import design_from_results, load_design, provenance_of
from .checks import DesignCheck, check_design, discrete_closed_loop
from .render import as_exported, c_literal, render_files
from .sos import check_sos, tf_to_sos
from .verify import (TrajectoryCheck, VerifyReport, builtin_trajectories, sine_trajectory,
                     trajectory_from_log, verify_design, verify_files, walking_trajectory)
from .writer import DEFAULT_HEADER, DEFAULT_SOURCE, ExportReport, export_design, export_results

__all__ = ["DEFAULT_HEADER", "DEFAULT_SOURCE", "DesignCheck", "ExportReport",
           "TrajectoryCheck", "VerifyReport", "as_exported", "builtin_trajectories", "c_literal",
           "check_design", "check_sos", "design_from_results", "discrete_closed_loop",
           "export_design", "export_results", "load_design", "provenance_of", "render_files",
           "sine_trajectory", "tf_to_sos", "trajectory_from_log", "verify_design", "verify_files",
           "walking_trajectory"]

"""Log and FRF formats: read, validate, write (atomically); importers of foreign formats."""

from ..atomic import atomic_write
from .logs import FRF_COLUMNS, LOG_COLUMNS, Frf, Log, as_frf, as_frfs, write_frf, write_log
from .read import read_frf, read_log
from .validate import FileReport, frf_problems, log_problems, validate_table

__all__ = ["atomic_write", "FRF_COLUMNS", "LOG_COLUMNS", "FileReport", "Frf", "Log", "as_frf", "as_frfs",
           "frf_problems", "log_problems", "read_frf", "read_log", "validate_table",
           "write_frf", "write_log"]

"""Log and FRF formats: read, validate, write (atomically); importers of foreign formats."""

from .. import lazy_names
from ..atomic import atomic_write

__all__, __getattr__, __dir__ = lazy_names(globals(), {
    "FRF_COLUMNS LOG_COLUMNS Frf Log as_frf as_frfs write_frf write_log": "logs",
    "read_frf read_log": "read", "FileReport frf_problems log_problems validate_table": "validate"})
__all__ = ["atomic_write", *__all__]

"""The ``rsea-design`` command line: argument parsing only.

Each subcommand lives in a module ``rsea_design/cli/cmd_<name>.py`` that defines

- ``ORDER`` (int): its place in ``--help``,
- ``register(subparsers)``: adds its parser and sets ``func`` on it,

and whose ``func(args) -> int`` calls the package's API and prints. Modules are
discovered, so adding a command touches no other file. An
:class:`~rsea_design.errors.RseaError` becomes one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import json
import os
import pkgutil
import sys

from .. import __version__, progress
from ..errors import RseaError


def _command_modules():
    mods = [importlib.import_module(f"{__name__}.{info.name}")
            for info in pkgutil.iter_modules(__path__) if info.name.startswith("cmd_")]
    return sorted(mods, key=lambda m: (getattr(m, "ORDER", 100), m.__name__))


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr (``<prog>: error: <message>``,
    e.g. ``rsea-design run: error: the following arguments are required: STUDY.yaml``),
    exit 2, without the usage lines (``--help`` shows them). Subcommand parsers are of this
    class too (argparse makes them with their parent's class)."""

    def error(self, message: str):
        msg = " ".join(part.strip() for part in str(message).splitlines() if part.strip())
        self.exit(2, f"{self.prog}: error: {msg}\n")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every discovered subcommand."""
    parser = OneLineParser(
        prog="rsea-design",
        description="From logged bench data of a rotary series elastic actuator to tuned, "
                    "verified controller gains in its firmware.",
    )
    parser.add_argument("--version", action="version", version=f"rsea-design {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in _command_modules():
        mod.register(sub)
    return parser


def add_progress_flags(parser: argparse.ArgumentParser) -> None:
    """``--progress`` (plain progress lines) and ``--quiet`` (none) of a long-running command.

    Without either, progress follows :mod:`rsea_design.progress` (on a terminal only: tqdm
    bars when tqdm is installed, plain lines without it).
    """
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--progress", action="store_true",
                   help="progress as plain lines on stderr (also when stderr is not a terminal)")
    g.add_argument("--quiet", action="store_true", help="no progress output")


def _progress_mode(args) -> str:
    if getattr(args, "quiet", False):
        return "off"
    if getattr(args, "progress", False):
        return "lines"
    return progress.mode()


def print_json(data) -> None:
    """Print JSON data (standard JSON: no NaN) on stdout."""
    from ..results import to_jsonable      # NumPy: not loaded by building the parser
    print(json.dumps(to_jsonable(data), indent=2, allow_nan=False))


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        with progress.using(_progress_mode(args)):
            code = int(args.func(args) or 0)
        sys.stdout.flush()         # a full disk under stdout fails here, not at exit
        return code
    except RseaError as err:
        # one line, whatever the message holds (e.g. a parser's multi-line context)
        msg = " ".join(part.strip() for part in str(err).splitlines() if part.strip())
        print(f"rsea-design {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rsea-design: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of our output went away (`rsea-design ... --json | head`): stop quietly, as
        # a Unix filter does; stdout is pointed at /dev/null so the interpreter's final flush
        # does not raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as err:
        # the system refused a file or folder (no space, not a directory, permission, a
        # directory where a file was expected): one line, as a user error
        print(f"rsea-design {args.command}: error: {os_error_line(err)}", file=sys.stderr)
        if err.errno == errno.ENOSPC:   # stdout itself may be the full device
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 2


def os_error_line(err: OSError) -> str:
    """One line for an OSError: the file, what the system said, what was expected.

    >>> os_error_line(NotADirectoryError(20, "Not a directory", "/dev/null/x/logs"))
    '/dev/null/x/logs: Not a directory (errno ENOTDIR); expected a path this command can read, or create and write'
    >>> os_error_line(OSError(28, "No space left on device"))
    'the output: No space left on device (errno ENOSPC); expected a device with room to write'
    """
    name = errno.errorcode.get(err.errno, str(err.errno)) if err.errno else type(err).__name__
    what = err.strerror or str(err)
    if err.errno == errno.ENOSPC:
        return (f"{err.filename or 'the output'}: {what} (errno {name}); expected a device "
                f"with room to write")
    where = f"{err.filename}" + (f" -> {err.filename2}" if err.filename2 else "") \
        if err.filename else "a file or folder"
    return f"{where}: {what} (errno {name}); expected a path this command can read, or create and write"

"""Files that ship inside the package, and the examples a user can copy.

- :func:`data_file`: package data under ``rsea_design/data/`` (the parameter sets, the gait
  record the bench replays and the export verifies on, the bench walking log the Monte Carlo
  and export use), read with :mod:`importlib.resources`, so a wheel carries them.
- :func:`examples_root`: the folder holding ``studies/`` and the ``data/`` they read. A wheel
  carries them as ``rsea_design/examples/`` (``setup.py`` copies :data:`EXAMPLE_PATHS`); in a
  checkout (editable install) it is the checkout itself.

``setup.py`` reads :data:`EXAMPLE_PATHS` from this file's syntax tree (it does not import
it: the package's dependencies need not be installed at build time).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from importlib import resources as _resources
from pathlib import Path

from .atomic import current_umask, atomic_write, check_outputs
from .errors import InputError, OutputError

#: what ``rsea-design examples`` copies (and the wheel carries), relative to the checkout:
#: the shipped studies and every file they read, with the licence and source notes of the data
EXAMPLE_PATHS = (
    "studies",
    "data/logs",
    "data/real/README.md",
    "data/real/gait/gaitprint",
    "data/real/friction/tro2021",
)

#: folder of the examples inside an installed wheel
EXAMPLES_PACKAGE_DIR = "examples"


def package_root() -> Path:
    """The installed ``rsea_design`` package folder (a real folder: not a zip import)."""
    root = _resources.files("rsea_design")
    if not isinstance(root, Path):
        raise InputError(f"rsea_design is imported from {root}, not from a folder; install it "
                         "unpacked (pip install) to read its data files")
    return root


def data_file(*parts: str) -> Path:
    """The path of a package data file, e.g. ``data_file("params", "bae2011_rsea.yaml")``."""
    return package_root().joinpath("data", *parts)


def examples_root() -> Path:
    """The folder with ``studies/`` and ``data/`` (wheel: inside the package; else the checkout)."""
    packaged = package_root() / EXAMPLES_PACKAGE_DIR
    if (packaged / "studies").is_dir():
        return packaged
    checkout = package_root().parent
    if (checkout / "studies").is_dir() and (checkout / "data").is_dir():
        return checkout
    raise InputError(f"no shipped examples: neither {packaged} nor {checkout} holds studies/ "
                     "and data/; expected an installed wheel of rsea-design or its checkout")


def copy_examples(dest: str | Path, force: bool = False) -> list[Path]:
    """Copy the shipped studies and their data (:data:`EXAMPLE_PATHS`) into ``dest``.

    A new or empty ``dest`` is filled atomically: the copy is made in a temporary folder beside
    it, then renamed. A non-empty ``dest`` is refused unless ``force``; then each example file is
    replaced atomically and other files in ``dest`` are kept. Either way, no file to write may
    be a shipped example itself, a link, or below a link in ``dest``
    (:func:`~rsea_design.atomic.check_outputs`; checked before anything is written). Returns the
    studies copied.
    """
    src_root, dest = examples_root(), Path(dest).expanduser()
    if dest.is_dir() and any(dest.iterdir()) and not force:
        raise OutputError(f"{dest}: folder is not empty; expected a new or empty folder "
                          "(--force replaces the example files in it and keeps the others)")
    files = []
    for rel in EXAMPLE_PATHS:
        p = src_root / rel
        if p.is_dir():
            files += [f for f in sorted(p.rglob("*")) if f.is_file() and "__pycache__" not in f.parts]
        elif p.is_file():
            files.append(p)
        else:
            raise OutputError(f"{p}: a shipped example path is missing from this installation")
    check_outputs([dest / f.relative_to(src_root) for f in files], files, root=dest)
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
        if not dest.is_dir() or not any(dest.iterdir()):
            tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent))
            try:
                for f in files:
                    out = tmp / f.relative_to(src_root)
                    out.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(f, out)
                os.chmod(tmp, 0o777 & ~current_umask())
                if dest.is_dir():
                    dest.rmdir()                  # empty: replaced by the finished copy
                os.replace(tmp, dest)
            except BaseException:
                shutil.rmtree(tmp, ignore_errors=True)
                raise
        else:
            for f in files:
                atomic_write(dest / f.relative_to(src_root), f.read_bytes(), root=dest)
    except OSError as err:
        if isinstance(err, OutputError):
            raise
        raise OutputError(f"{dest}: cannot copy the examples ({err.strerror or err}); expected "
                          "a writable folder") from err
    return sorted(dest / f.relative_to(src_root) for f in files
                  if f.relative_to(src_root).parts[0] == "studies" and f.suffix == ".yaml")

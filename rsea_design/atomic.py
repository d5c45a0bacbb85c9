"""Atomic file writes, and the one rule for the paths a command writes.

- :func:`atomic_write`: a file is either written whole or not at all.
- :func:`check_outputs`: an output is never a link, never one of the command's inputs, and
  never outside the command's output folder (no link on the way); commands call it before
  anything is written, and every writer calls it again.
- :func:`output_folder`: the subfolders a command writes into are created by it, level by
  level, never followed through a link.
- :func:`child_path`: a toolkit-made file name holds no folder part.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import OutputError


def current_umask() -> int:
    """The process's umask (read by setting and restoring it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike, data: str | bytes, *,
                 root: str | os.PathLike | None = None) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename).

    Parent folders are created; with ``root`` (the command's output folder) they are created
    by :func:`output_folder`, and ``path`` must lie inside ``root`` without a link on the way.
    ``path`` must not be a symbolic link (:func:`check_outputs`). Text is written as UTF-8
    with ``\\n`` line ends, so the same data gives byte-identical files on every platform.
    """
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    check_outputs([path], root=root)
    if root is not None:
        output_folder(root, *Path(os.path.relpath(os.path.abspath(path.parent),
                                                  os.path.abspath(root))).parts)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as err:
        raise OutputError(f"{path}: cannot write ({err.strerror or err}); "
                          "expected a path in a writable folder") from err
    try:
        os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes 0600; give the usual file mode
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as err:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(err, OSError) and not isinstance(err, OutputError):
            raise OutputError(f"{path}: cannot write ({err.strerror or err}); "
                              "expected a writable file path") from err
        raise
    return path


def _same_file(a: Path, b: Path) -> bool:
    """True when two paths name one file (hard or symbolic links, ``..``, relative paths);
    False for a name that cannot be a path (too long, NUL)."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return os.path.realpath(a) == os.path.realpath(b)
    except (OSError, ValueError):
        return False


def _as_list(paths) -> list[Path]:
    if paths is None or isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    return [Path(p) for p in paths if p is not None]


def _inside(root: Path, path: Path, label: str) -> list[Path]:
    """The folders from ``root`` (exclusive) down to ``path``'s parent; refuses a path that
    leaves ``root`` (``..``, an absolute name) or a component below ``root`` that is a link
    or not a folder."""
    rel = os.path.relpath(os.path.abspath(path), os.path.abspath(root))
    if rel == os.curdir or rel == os.pardir or rel.startswith(os.pardir + os.sep):
        raise OutputError(f"{label}: is outside the output folder {root}; expected a path "
                          "inside it")
    folders, cur = [], Path(root)
    for part in Path(rel).parts[:-1]:
        cur = cur / part
        if os.path.islink(cur):
            raise OutputError(f"{label}: {cur} is a symbolic link inside the output folder "
                              f"{root}; expected a folder the command creates itself (remove "
                              "the link)")
        if cur.exists() and not cur.is_dir():
            raise OutputError(f"{label}: {cur} is a file; expected a folder")
        folders.append(cur)
    return folders


def check_outputs(outputs, inputs=(), *, root=None, flag: str | None = None) -> list[Path]:
    """The one rule for the paths a command writes; raise :class:`OutputError` (one line)
    before anything is written.

    Each output (a file, or a folder the command fills) is refused when

    - it is a symbolic link (a link is never written through, nor replaced),
    - it names (after following links, ``..``, hard links) one of the command's ``inputs``
      (they would be overwritten),
    - ``root`` (the command's output folder) is given and the output is not inside it, or a
      folder between ``root`` and it is a link or a file (writes would land outside).

    ``root`` itself may be a link (it is the folder the user named); it must not be a file.
    ``flag`` names the option the outputs came from in the message. Returns the outputs.

    >>> check_outputs("out.csv", ["in.csv"])
    [PosixPath('out.csv')]
    >>> check_outputs("a/../in.csv", ["in.csv"], flag="--out")
    Traceback (most recent call last):
    ...
    rsea_design.errors.OutputError: --out a/../in.csv: is the input in.csv; expected an output path that is not one of the inputs (they would be overwritten)
    >>> check_outputs("out/../x.csv", root="out")
    Traceback (most recent call last):
    ...
    rsea_design.errors.OutputError: out/../x.csv: is outside the output folder out; expected a path inside it
    """
    outs, ins = _as_list(outputs), _as_list(inputs)
    if root is not None:
        head = f"{flag} {root}" if flag else str(root)
        for i in ins:
            if _same_file(Path(root), i):
                raise OutputError(f"{head}: is the input {i}; expected an output folder that is "
                                  "not one of the inputs (they would be overwritten)")
        if Path(root).exists() and not Path(root).is_dir():
            raise OutputError(f"{head}: is a file; expected a folder")
    for o in outs:
        label = f"{flag} {o}" if flag else str(o)
        if root is not None:
            _inside(Path(root), o, label)
        if os.path.islink(o):
            raise OutputError(f"{label}: is a symbolic link (to {os.readlink(o)}); expected a "
                              "new path or a regular file (outputs are never written through "
                              "a link)")
        for i in ins:
            if _same_file(o, i):
                raise OutputError(f"{label}: is the input {i}; expected an output path that "
                                  "is not one of the inputs (they would be overwritten)")
    return outs


def output_folder(root: str | os.PathLike, *parts: str) -> Path:
    """``root / parts``, created here one level at a time (``root`` too, when missing); a
    level that is a link or a file is refused (:func:`check_outputs`), so that nothing the
    command writes into it lands outside ``root``.

    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> output_folder(d, "figures").is_dir()
    True
    >>> (d / "elsewhere").symlink_to(tempfile.mkdtemp())
    >>> output_folder(d, "elsewhere")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    rsea_design.errors.OutputError: .../elsewhere: is a symbolic link (to ...); expected a new path or a regular file (outputs are never written through a link)
    """
    root = Path(root)
    target = root.joinpath(*parts)
    rel = Path(os.path.relpath(os.path.abspath(target), os.path.abspath(root)))
    if parts:
        check_outputs([target], root=root)
    try:
        root.mkdir(parents=True, exist_ok=True)
        cur = root
        for part in rel.parts if parts else ():
            cur = cur / part
            try:
                cur.mkdir()
            except FileExistsError:
                pass
            check_outputs([cur])
            if not cur.is_dir():
                raise OutputError(f"{cur}: is a file; expected a folder")
    except OutputError:
        raise
    except OSError as err:
        raise OutputError(f"{target}: cannot create the folder ({err.strerror or err}); "
                          "expected a path in a writable folder") from err
    return target


def child_path(folder: str | os.PathLike, name: str) -> Path:
    """``folder / name`` for a plain file name, refusing anything that leaves ``folder``.

    Output names are built by the toolkit (from an input's own file name and an
    index), never from data; this is the last check that a name holds no folder part.

    >>> child_path("out", "run_frf.csv").as_posix()
    'out/run_frf.csv'
    >>> child_path("out", "../x.csv")
    Traceback (most recent call last):
    ...
    rsea_design.errors.OutputError: out: output name '../x.csv' is not a plain file name; expected a name without folders
    """
    folder = Path(folder)
    bad = (not name or name in (".", "..") or "/" in name or "\\" in name or "\x00" in name
           or Path(name).name != name)
    if bad:
        raise OutputError(f"{folder}: output name {name!r} is not a plain file name; expected a "
                          "name without folders")
    return folder / name

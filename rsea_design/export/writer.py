"""Export a design: check, render, optionally verify, then write the files atomically.

:func:`export_results` is what ``rsea-design export`` and a study's ``export``
section run. Nothing is written unless every check passes (and, with
``verify=True``, unless the compiled C step matches the Python reference within
tolerance); each file is written atomically.
"""

from __future__ import annotations

import dataclasses
import os
import re
import tempfile
from pathlib import Path
from typing import Mapping

from ..atomic import check_outputs
from ..controller.design import ControllerDesign, TorqueLoopDesign
from ..document import results_path
from ..errors import ExportError, OutputError, RseaError
from ..limits import load_json_file
from ..results import Result
from .adapter import load_design
from .checks import DesignCheck, check_design
from .ctext import c_text
from .render import as_exported, render_files
from .target import Target, TargetReport, verify_on_target
from .verify import Trajectory, VerifyReport, builtin_trajectories, verify_files

DEFAULT_HEADER = "rsea_gains.h"
DEFAULT_SOURCE = "rsea_controller.c"


@dataclasses.dataclass(frozen=True)
class ExportReport(Result):
    """What an export wrote and verified."""

    kind = "export_report"
    #: the controller exported (torque_loop: PID + Q; smc: sliding mode)
    controller: str
    #: the C floating-point type of the exported step (float or double)
    precision: str
    files: tuple[str, ...]
    check: DesignCheck
    verify: VerifyReport | None = None
    target: TargetReport | None = None


def write_all(texts: Mapping[Path, str], inputs=()) -> list[Path]:
    """Write the files of one export all or nothing.

    Every target is checked first (:func:`rsea_design.atomic.check_outputs`: not a link, not
    one of ``inputs``); a refusal writes none of them.

    Each text goes to a temporary file beside its target (same folder, so the rename is
    atomic); only when every one is written and flushed are they renamed over the targets.
    A failure while writing any of them removes the temporaries and leaves every old file
    untouched. (Between the renames a reader could see a new header with the old source for
    microseconds; a crash exactly there is the one window left, as with any set of files.)
    """
    check_outputs(list(texts), inputs)
    tmps: list[tuple[Path, Path]] = []
    try:
        for path, text in texts.items():
            path = Path(path)
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            tmps.append((Path(tmp), path))
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
                _write_text(fh, text)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, 0o666 & ~_umask())   # mkstemp makes 0600; the usual file mode
        for tmp, path in tmps:
            os.replace(tmp, path)
    except OSError as err:
        for tmp, _ in tmps:
            try:
                tmp.unlink()
            except OSError:
                pass
        raise OutputError(f"{err.filename or 'export'}: cannot write the exported files "
                          f"({err.strerror or err}); the old files are left as they were") from None
    except BaseException:
        for tmp, _ in tmps:
            try:
                tmp.unlink()
            except OSError:
                pass
        raise
    return [p for _, p in tmps]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_text(fh, text: str) -> None:
    """Write one file's text (a seam for the all-or-nothing test)."""
    fh.write(text)


def export_design(design: ControllerDesign, header: str | Path = DEFAULT_HEADER,
                  source: str | Path | None = None, precision: str = "float",
                  verify: bool = False, trajectories: list[Trajectory] | None = None,
                  mu_values=(), write_source: bool = True, inputs=(),
                  target: Target | None = None, force: bool = True,
                  study: str = "", study_header: str | Path | None = None) -> ExportReport:
    """Check ``design`` (and its float-rounded form), render, verify if asked, write.

    Parameters
    ----------
    design : ControllerDesign
    header : path
        The constants header (``#define``s, Q(z) sections).
    source : path, optional
        The controller step ``.c`` (its ``.h`` is written beside it); default
        ``rsea_controller.c`` next to the header, written only when ``source`` is given
        or ``write_source`` is true.
    precision : {"float", "double"}
    verify : bool
        Compile and compare with the Python reference first (:mod:`.verify`).
    trajectories : list of Trajectory, optional
        For the verification (default: the built-in sine and walk).
    mu_values : sequence of float
        Worm friction coefficients at which the torque loop must also be stable (default
        a TorqueLoopDesign's ``plant_mu_range``: the study's plant range).
    inputs : sequence of path
        Files the export read (results, parameter set, logs): no file written may be one.
    target : Target, optional
        With ``verify``: also run the files on this target, emulated (:mod:`.target`), and
        refuse when its verdict is ``refuse``.
    force, study, study_header : bool, str, path
        Without ``force``, an existing file is replaced only as :func:`replaceable` allows
        (an export of the same ``study``, or the same text; ``study_header``: the study's own
        header in the output folder, whose provenance vouches for the set beside it).
    """
    header = Path(header)
    mu_values = tuple(mu_values) or (tuple(design.plant_mu_range)
                                     if isinstance(design, TorqueLoopDesign) else ())
    src = Path(source) if source is not None else header.parent / DEFAULT_SOURCE
    chk = check_design(design, mu_values)
    if precision == "float":
        try:
            check_design(as_exported(design, "float"), mu_values)
        except ExportError as err:
            raise ExportError(f"rounded to float: {err}; export in double (--precision double)") \
                from None
    files = render_files(design, precision, header.name, src.name)
    rep = trep = None
    if target is not None and not verify:
        raise ExportError("--target: needs --verify (the target runs the verify trajectories)")
    if verify and target is not None and trajectories is None:
        trajectories = builtin_trajectories(design)     # built once, run on host and target
    if verify:
        rep = verify_files(design, files, precision, trajectories)
        if not rep.passed:
            err = ExportError(rep.failure())
            err.report = rep        # the CLI prints its table
            raise err
    if target is not None:
        trep = verify_on_target(design, files, precision, target, trajectories)
        if not trep.passed:
            err = ExportError(f"--target {target.core}: {trep.messages[0]}; nothing written")
            err.report = trep
            raise err
    paths = {header.name: header}
    if source is not None or write_source:
        paths[src.name] = src
        paths[src.name[:-2] + ".h"] = src.with_suffix(".h")
        # the step's generated law (rsea_smc_law.c / .h, or rsea_torque_law.c / .h) goes
        # beside it
        for name in files:
            if name not in paths and name not in (header.name,):
                paths[name] = src.parent / name
    texts = {p: files[n] for n, p in paths.items()}
    replaceable(texts, [header] + ([Path(study_header)] if study_header else []), study, force)
    written = [str(p) for p in write_all(texts, inputs)]
    return ExportReport(controller=design.controller, precision=precision, files=tuple(written),
                        check=chk, verify=rep, target=trep)


def study_export_names(results: str | Path | Mapping) -> tuple[str | None, str | None]:
    """The header and source file names a study's ``results.json`` records
    (``config.export.header``/``source``), each only when it is a plain ``.h``/``.c`` file
    name (a name, never a path: it is written inside the output folder); else None."""
    doc = results
    if not isinstance(results, Mapping):
        try:
            doc = load_json_file(results_path(results), "a results.json")
        except (RseaError, OSError):
            return None, None
    cfg = doc.get("config") if isinstance(doc, Mapping) else None
    sec = cfg.get("export") if isinstance(cfg, Mapping) else None
    if not isinstance(sec, Mapping):
        return None, None

    def name(key: str, suffix: str) -> str | None:
        v = sec.get(key)
        ok = isinstance(v, str) and v.endswith(suffix) and _PLAIN_NAME.fullmatch(v) is not None
        return v if ok else None

    return name("header", ".h"), name("source", ".c")


#: a file name the export accepts from a results file: letters, digits, _ . - only
_PLAIN_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")


def export_results(results: str | Path | Mapping, header: str | Path | None = None,
                   source: str | Path | None = None, precision: str = "float",
                   verify: bool = False, *, params: str | None = None,
                   controller: str | None = None, min_margin_db: float | None = None,
                   trajectories: list[Trajectory] | None = None,
                   write_source: bool | None = None, inputs=(),
                   target: Target | None = None, out_dir: str | Path | None = None,
                   force: bool = False) -> ExportReport:
    """Export from a study ``results.json`` (or a synthesis / SMC JSON, or its parsed dict).

    Every file goes into one folder, ``out_dir`` (default: the results file's folder, the
    study's): the header ``header`` (default the study's ``export.header``, else
    ``rsea_gains.h``), and the step ``source`` (default the study's ``export.source``) with its
    ``.h`` and the law's generated C beside it. A relative ``header``/``source`` is inside
    ``out_dir``. The step is written when a source name is known or ``write_source`` is true.
    An existing file is replaced only when ``force``, when it holds what would be written,
    or when the folder's existing header is an export of the same study (:func:`replaceable`).
    The torque loop is also checked at the end points of the study's Monte Carlo
    worm-friction range. No file written may be the results file or one of ``inputs``. See
    :func:`export_design` for the rest.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from rsea_design.export.examples import paper_results
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> rep = export_results(paper_results(kp=2.0), out / "rsea_gains.h", precision="double")
    >>> [pathlib.Path(f).name for f in rep.files]
    ['rsea_gains.h']
    """
    if isinstance(results, Mapping):
        base = Path(".")
    else:
        p = Path(results)
        base = p if p.is_dir() else p.parent
        inputs = [results_path(p), *inputs]
    out = Path(out_dir) if out_dir is not None else base
    study_header, study_source = study_export_names(results)
    design = load_design(results, params=params, controller=controller, min_margin_db=min_margin_db)
    hdr = out / (header if header is not None else study_header or DEFAULT_HEADER)
    src_name = source if source is not None else study_source
    src = None if src_name is None else out / src_name
    return export_design(design, hdr, src, precision, verify, trajectories,
                         write_source=bool(write_source), inputs=inputs, target=target,
                         force=force, study=_study_name(design),
                         study_header=out / study_header if study_header else None)


def _study_name(design: ControllerDesign) -> str:
    """The study as the header's provenance writes it (the same escaping, :func:`~.ctext.c_text`)."""
    return str(c_text(design.study_name, "study")) if design.study_name else ""


#: the line of a header's provenance that names its study (rsea_gains.h.j2)
_STUDY_LINE = re.compile(r"^ \*   study +: (.*)$", re.M)


def replaceable(texts: Mapping[Path, str], headers, study: str, force: bool) -> None:
    """Refuse (OutputError, one line, nothing written) to replace an existing file unless
    ``force``, or it already holds what would be written, or one of the folder's existing
    ``headers`` (the one written, the study's own ``export.header``) is rsea-design's export of
    the same ``study`` (then the whole set is this export's)."""
    if force:
        return
    for header in [headers] if isinstance(headers, (str, Path)) else headers:
        if study and Path(header).is_file():
            try:
                head = Path(header).read_text(encoding="utf-8", errors="replace")[:4000]
            except OSError:
                head = ""
            m = _STUDY_LINE.search(head)
            if "Generated by rsea-design" in head and m is not None and m.group(1).strip() == study:
                return
    for path, text in texts.items():
        path = Path(path)
        if not path.exists() or path.is_dir():
            continue
        try:
            if path.read_text(encoding="utf-8", errors="replace") == text:
                continue
        except OSError:
            pass
        raise OutputError(f"{path}: exists and is not {'an export of study ' + repr(study) if study else 'this export'}"
                          f"; expected a new file: pass --force to replace it, or write into "
                          f"another folder (--out DIR); nothing written")

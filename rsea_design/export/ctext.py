"""What may reach the C files: numbers, checked identifiers and file names, escaped text.

Every value a template prints goes through one of three doors, and the templates'
``finalize`` hook (:func:`finalize`) refuses anything else (a plain ``str``, a float, a
dict read from ``results.json``):

- :class:`CNum`: a number formatted by the exporter (:func:`rsea_design.export.render.c_literal`
  refuses NaN and infinities), or a small ``int`` the exporter computed;
- :class:`CIdent` / :class:`CName`: an identifier checked against
  ``[A-Za-z_][A-Za-z0-9_]*`` (include guards) or a file name checked against
  ``[A-Za-z0-9_][A-Za-z0-9_.-]*`` (what ``#include "..."`` names); anything else is refused;
- :class:`CText`: free text (study name, config hash, toolkit version, parameter set and its
  citation, discretization method, where the plant's mu comes from), passed through
  :func:`c_text`, the one escaper.

The escaper **escapes, it does not refuse** (a study called ``knee "v2" (test) */`` still
exports, its name readable in the comment): the result is printable ASCII only; every
character outside ``0x20..0x7E`` (newlines, NUL and other control characters, bidi controls
such as U+202E, any non-ASCII letter) and the backslash are written as ``<U+XXXX>``; ``"``
becomes ``'``; ``*/``, ``/*`` and ``//`` are split by a space (``* /``, ``/ *``, ``/ /``) and
``??`` becomes ``? ?`` (no trigraph); the text is cut to :data:`MAX_TEXT` characters
(``...`` marks a cut). The output is then inert inside a ``/* */`` comment and inside a
``"..."`` literal alike: it cannot close either, start a line, splice lines or form a
directive.
"""

from __future__ import annotations

import re

from ..errors import ExportError

#: longest free text written (characters of the input, before escaping)
MAX_TEXT = 200
IDENT_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*\Z")


class CText(str):
    """Text already through :func:`c_text` (safe in a C comment or string literal)."""

    __slots__ = ()


class CNum(str):
    """A C numeric literal (or a list of them) formatted by the exporter."""

    __slots__ = ()


class CIdent(str):
    """A C identifier checked against ``[A-Za-z_][A-Za-z0-9_]*``."""

    __slots__ = ()


class CCode(str):
    """C statements the exporter built from its own numbers and names (:mod:`.qfixed`)."""

    __slots__ = ()


class CName(str):
    """A file name checked against ``[A-Za-z0-9_][A-Za-z0-9_.-]*`` (for ``#include "..."``)."""

    __slots__ = ()


def _split_pairs(s: str) -> str:
    prev = None
    while prev != s:
        prev = s
        s = s.replace("*/", "* /").replace("/*", "/ *").replace("//", "/ /").replace("??", "? ?")
    return s


def c_text(value, field: str = "text") -> CText:
    """``value`` as text that is inert in a C comment or string literal (see the module doc).

    >>> c_text('x */ #include "/etc/passwd" /* \\u202e')
    "x * / #include '/etc/passwd' / * <U+202E>"
    >>> c_text("a\\nb\\x00c\\\\")
    'a<U+000A>b<U+0000>c<U+005C>'
    >>> c_text("??/ ??=")
    '? ?/ ? ?='
    """
    if value is None:
        value = ""
    if not isinstance(value, str):
        raise ExportError(f"{field}: found {type(value).__name__} {value!r:.60}, expected text")
    cut = len(value) > MAX_TEXT
    s = value[:MAX_TEXT]
    out = []
    for ch in s:
        o = ord(ch)
        if ch == "\\" or not 0x20 <= o <= 0x7E:
            out.append(f"<U+{o:04X}>")
        elif ch == '"':
            out.append("'")
        else:
            out.append(ch)
    text = _split_pairs("".join(out))
    if cut:
        text = _split_pairs(text + "...")
    return CText(text)


def c_ident(value, field: str = "identifier") -> CIdent:
    """``value`` if it is a C identifier, else ExportError naming ``field``.

    >>> c_ident("RSEA_GAINS_H")
    'RSEA_GAINS_H'
    """
    if not isinstance(value, str) or not IDENT_RE.match(value):
        raise ExportError(f"{field}: found {value!r:.80}, expected a C identifier "
                          "([A-Za-z_][A-Za-z0-9_]*)")
    return CIdent(value)


def c_name(value, field: str = "file name", suffix: str = "") -> CName:
    """``value`` if it is a plain file name (letters, digits, ``_``, ``.``, ``-``; no folder,
    no quote or space) ending in ``suffix``, else ExportError naming ``field``.

    >>> c_name("rsea_gains.h", "header", ".h")
    'rsea_gains.h'
    """
    if not isinstance(value, str) or not NAME_RE.match(value) or not value.endswith(suffix) \
            or len(value) > 100 or value in (".", ".."):
        raise ExportError(f"{field}: found {value!r:.80}, expected a file name"
                          f"{' ending in ' + suffix + ',' if suffix else ''} of letters, digits, "
                          "'_', '.' and '-' (it is written into #include \"...\")")
    return CName(value)


SAFE_TYPES = (CText, CNum, CIdent, CName, CCode)


def finalize(value):
    """The templates' ``finalize``: only the exporter's own types (and ints) are printed."""
    if isinstance(value, SAFE_TYPES):
        return value
    if isinstance(value, int) and not isinstance(value, bool):
        return CNum(str(value))
    raise ExportError(f"internal: a template printed a {type(value).__name__} ({value!r:.60}); "
                      "only numbers formatted by the exporter, checked names and escaped text "
                      "may reach the C files")


def strip_comments(text: str) -> str:
    """The C code of ``text`` without its comments (a small lexer: ``/* */``, ``//``, and
    ``"..."`` / ``'...'`` kept whole); used to check that text fields never reach code
    (:func:`rsea_design.export.render.render_files`)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            i = n if j < 0 else j + 2
            out.append(" ")
        elif text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            out.append(text[i:j + 1])
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)

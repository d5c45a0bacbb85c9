"""Sphinx roles in the docstrings rendered as cross-references (a griffe extension, and the
function the reference pages' hook uses on the text it takes from the code).

The code's docstrings write ``:func:`name```, ``:class:`~pkg.mod.Name```, ``:meth:`.loop``` and
so on (numpydoc, read in a terminal and by ``help()``). On the site each becomes a
mkdocs-autorefs cross-reference: a link to the object's entry when the site documents it, else
the name as code (an *optional* reference: no warning, so ``mkdocs build --strict`` stays
strict about the links the pages write themselves). Names are resolved as Sphinx does: a
leading ``~`` shows the last component only, a leading ``.`` is relative to the object's module
(or searched), a bare name is looked up in the object's scope.
"""

from __future__ import annotations

import html
import re

import griffe

#: a Sphinx role with its target: :func:`x`, :py:class:`~a.B`, :meth:`B.m <a.B.m>`
ROLE = re.compile(r":(?:py:)?(?P<role>func|class|meth|mod|data|attr|exc|obj|const|ref|term):"
                  r"`(?P<target>[^`]+)`")


def _reference(identifier: str, title: str) -> str:
    return (f'<autoref identifier="{html.escape(identifier, quote=True)}" optional>'
            f"<code>{html.escape(title)}</code></autoref>")


def convert(text: str, resolve=None) -> str:
    """``text`` with every Sphinx role a cross-reference; ``resolve(name)``: the full path of a
    relative or bare name (None: leave it as written).

    >>> convert("see :func:`~rsea_design.io.read_log` and :class:`Frf`")
    'see <autoref identifier="rsea_design.io.read_log" optional><code>read_log</code></autoref> \
and <autoref identifier="Frf" optional><code>Frf</code></autoref>'
    """

    def one(m: re.Match) -> str:
        target = m["target"].strip()
        explicit = re.fullmatch(r"(?P<title>.+?)\s*<(?P<path>[^>]+)>", target)
        if explicit:
            title, target = explicit["title"], explicit["path"]
        short = target.startswith("~")
        name = target.lstrip("~")
        full = (resolve(name) if resolve else None) or name.lstrip(".")
        if not explicit:
            title = name.rpartition(".")[2] if short else name.lstrip(".")
        return _reference(full, title)

    return ROLE.sub(one, text)


def convert_markdown(text: str) -> str:
    r""":func:`convert` on a Markdown page outside its fenced code blocks (code is shown as is).

    >>> convert_markdown("a :data:`x`\n```json\n\":func:`y`\"\n```\n")
    'a <autoref identifier="x" optional><code>x</code></autoref>\n```json\n":func:`y`"\n```\n'
    """
    out, fenced = [], False
    for line in text.splitlines(keepends=True):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        out.append(line if fenced or line.lstrip().startswith("```") else convert(line))
    return "".join(out)


def _resolver(obj: griffe.Object):
    def resolve(name: str) -> str | None:
        scope = obj
        if name.startswith("."):
            module = obj.module
            # .x: a name in this module or package (Sphinx searches; the module is the first place)
            for base in (module, module.parent):
                if base is None:
                    continue
                try:
                    return base.resolve(name.lstrip("."))
                except (griffe.NameResolutionError, AttributeError, KeyError):
                    pass
                path = f"{base.path}.{name.lstrip('.')}"
                try:
                    obj.modules_collection.get_member(path)   # type: ignore[union-attr]
                    return path
                except (KeyError, AttributeError, ValueError):
                    pass
            return None
        head, _, rest = name.partition(".")
        try:
            path = scope.resolve(head)
        except (griffe.NameResolutionError, AttributeError, KeyError):
            return None
        return f"{path}.{rest}" if rest else path
    return resolve


class RstRoles(griffe.Extension):
    """Convert the roles of every docstring griffe loads (see the module docstring)."""

    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:  # noqa: D102
        if obj.docstring is not None and ":" in obj.docstring.value:
            obj.docstring.value = convert(obj.docstring.value, _resolver(obj))

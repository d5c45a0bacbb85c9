"""MkDocs hook: the reference pages, generated at build time from the code itself.

- ``reference/cli.md`` from the argparse parser of ``rsea-design`` (every subcommand, flag,
  default and epilog),
- ``reference/study-yaml.md`` from the pydantic models that validate study files and SMC configs
  (every key, type, default, bound and description), with the JSON Schema that
  ``rsea-design schema`` prints,
- ``findings.md`` from ``docs/findings.json`` (written by ``make findings`` from the demo's
  studies: the same rows and computed verdicts as each report's papers' table), followed by the
  notes in ``docs/_partials/findings_notes.md``,
- ``reference/results.md`` from the frozen result dataclasses (every JSON key of every stage
  result, its type and unit as the field name states it).

Nothing on these pages is typed by hand, so they cannot drift from the code.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import typing

from mkdocs.structure.files import File

from rsea_design.cli import build_parser
from rsea_design.results import Result
from rsea_design.smc.config import SmcConfig
from rsea_design.study.json_schema import smc_schema, study_schema
from rsea_design.study.schema import StudyConfig


def _md_escape(text: str) -> str:
    return str(text).replace("|", "\\|").replace("<", "&lt;").replace(">", "&gt;").replace("\n", " ")


# --------------------------------------------------------------------------------------------
# CLI

def _subparsers(parser: argparse.ArgumentParser):
    for action in parser._actions:  # argparse has no public accessor for its subparsers
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.items()


def _flags(parser: argparse.ArgumentParser) -> list[str]:
    rows = ["| argument | default | help |", "|---|---|---|"]
    for act in parser._actions:
        if isinstance(act, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        name = ", ".join(act.option_strings) or (act.metavar or act.dest)
        if act.option_strings and act.nargs != 0:
            meta = act.metavar or act.dest.upper()
            name += f" {meta if isinstance(meta, str) else ' '.join(meta)}"
        default = "" if act.default in (None, argparse.SUPPRESS, False) else f"`{act.default}`"
        help_text = act.help or ""
        if act.choices and not isinstance(act.choices, dict):
            help_text += f" (one of: {', '.join(map(str, act.choices))})"
        rows.append(f"| `{_md_escape(name)}` | {_md_escape(default)} | {_md_escape(help_text)} |")
    return rows


def _command(name: str, parser: argparse.ArgumentParser, depth: int) -> list[str]:
    out = [f"{'#' * depth} `{name}`", ""]
    if parser.description:
        out += [parser.description, ""]
    out += ["```text", parser.format_usage().strip(), "```", ""]
    out += _flags(parser) + [""]
    if parser.epilog:
        out += ["```text", parser.epilog.rstrip(), "```", ""]
    for sub_name, sub in _subparsers(parser):
        out += _command(f"{name} {sub_name}", sub, depth + 1)
    return out


def cli_page() -> str:
    parser = build_parser()
    out = ["# Command-line reference", "",
           "Generated from the `rsea-design` argument parser at docs build time. Every command "
           "exits 0 on success, 2 on a user error (one line on stderr that names the file, key "
           "or column) and 130 when interrupted.", ""]
    for name, sub in _subparsers(parser):
        out += _command(f"rsea-design {name}", sub, 2)
    return "\n".join(out)


# --------------------------------------------------------------------------------------------
# YAML

def _type_name(tp: typing.Any) -> str:
    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        return _type_name(typing.get_args(tp)[0])
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in typing.get_args(tp))
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        return " | ".join(_type_name(a) for a in typing.get_args(tp))
    if origin is not None:
        args = ", ".join("..." if a is Ellipsis else _type_name(a) for a in typing.get_args(tp))
        return f"{getattr(origin, '__name__', str(origin))}[{args}]"
    if tp is type(None):
        return "null"
    return getattr(tp, "__name__", str(tp))


def _models_in(tp: typing.Any):
    if inspect.isclass(tp) and hasattr(tp, "model_fields"):
        yield tp
        return
    for arg in typing.get_args(tp):
        yield from _models_in(arg)


def _bounds(info) -> str:
    parts = []
    for meta in info.metadata:
        for attr, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            val = getattr(meta, attr, None)
            if val is not None:
                parts.append(f"{sym} {val}")
    return ", ".join(parts)


def _model_rows(model, prefix: str, seen: set) -> list[str]:
    rows = []
    nested = []
    for name, info in model.model_fields.items():
        key = f"{prefix}{name}"
        default = "required" if info.is_required() else f"`{info.get_default(call_default_factory=True)!r}`"
        desc = info.description or ""
        bounds = _bounds(info)
        if bounds:
            desc = f"{desc} ({bounds})" if desc else bounds
        rows.append(f"| `{key}` | {_md_escape(_type_name(info.annotation))} | "
                    f"{_md_escape(default)} | {_md_escape(desc)} |")
        for sub in _models_in(info.annotation):
            if sub not in seen:
                nested.append((sub, f"{key}."))
    for sub, pre in nested:
        seen.add(sub)
        rows += _model_rows(sub, pre, seen)
    return rows


def _model_table(model, prefix: str) -> list[str]:
    doc = inspect.getdoc(model) or ""
    head = ["| key | type | default | meaning |", "|---|---|---|---|"]
    return [doc.split("\n\n")[0], ""] + head + _model_rows(model, prefix, {model}) + [""]


def yaml_page() -> str:
    out = ["# Study and SMC config reference", "",
           "Generated from the pydantic models that validate the files (`rsea_design.study.schema."
           "StudyConfig` and `rsea_design.smc.config.SmcConfig`). Unknown keys are errors with a "
           "close-match suggestion. `rsea-design schema` prints the same as a JSON Schema for YAML "
           "editors.", "", "## Study file (`rsea-design run`)", ""]
    out += _model_table(StudyConfig, "")
    out += ["## `smc` section and SMC config (`rsea-design smc`)", ""]
    out += _model_table(SmcConfig, "smc.")
    out += ["## JSON Schema", "", "<details><summary>rsea-design schema study</summary>", "",
            "```json", json.dumps(study_schema(), indent=1), "```", "", "</details>", "",
            "<details><summary>rsea-design schema smc</summary>", "", "```json",
            json.dumps(smc_schema(), indent=1), "```", "", "</details>", ""]
    return "\n".join(out)


# --------------------------------------------------------------------------------------------
# Results

def _result_classes():
    import importlib
    import pkgutil

    import rsea_design

    for info in pkgutil.walk_packages(rsea_design.__path__, "rsea_design."):
        if ".cli" in info.name or ".report" in info.name or info.name.endswith("__main__"):
            continue
        importlib.import_module(info.name)
    seen = {}

    def walk(cls):
        for sub in cls.__subclasses__():
            if dataclasses.is_dataclass(sub) and not sub.__name__.startswith("_"):
                seen.setdefault(f"{sub.__module__}.{sub.__qualname__}", sub)
            walk(sub)

    walk(Result)
    return [seen[k] for k in sorted(seen)]


def _field_docs(cls) -> dict[str, str]:
    """Descriptions of fields from the numpydoc ``Parameters``/``Attributes`` of a class."""
    lines = (inspect.getdoc(cls) or "").splitlines()
    docs, name, in_section = {}, None, False
    for i, line in enumerate(lines):
        if line.strip() in ("Parameters", "Attributes") and i + 1 < len(lines) \
                and set(lines[i + 1].strip()) == {"-"}:
            in_section, name = True, None
            continue
        if not in_section or set(line.strip()) == {"-"}:
            continue
        if line and not line.startswith(" "):
            if i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}:
                in_section = False
                continue
            name = line.split(":")[0].strip()
            for part in name.split(","):
                docs.setdefault(part.strip(), "")
        elif name and line.strip():
            for part in name.split(","):
                key = part.strip()
                docs[key] = f"{docs[key]} {line.strip()}".strip()
    return docs


def results_page() -> str:
    out = ["# Result JSON contracts", "",
           "Every stage returns a frozen dataclass that serializes to JSON and back without loss "
           "(`to_dict` / `from_dict`); `results.json` holds one per stage, under "
           "`stages.<stage>.result`. Generated from the dataclasses: the keys are the field names, "
           "with their units in the name (`_rad_s`, `_Nm`, `_kg_m2`, `_db`).", ""]
    for cls in _result_classes():
        doc = (inspect.getdoc(cls) or "").split("\n\n")[0]
        out += [f"## `{cls.__qualname__}`", "", f"`{cls.__module__}.{cls.__qualname__}`", ""]
        if doc:
            out += [doc, ""]
        hints = typing.get_type_hints(cls)
        fdocs = _field_docs(cls)
        out += ["| key | type | meaning |", "|---|---|---|"]
        for f in dataclasses.fields(cls):
            out.append(f"| `{f.name}` | {_md_escape(_type_name(hints.get(f.name, f.type)))} | "
                       f"{_md_escape(fdocs.get(f.name, ''))} |")
        out.append("")
    return "\n".join(out)


# --------------------------------------------------------------------------------------------

def findings_page() -> str:
    from pathlib import Path

    from rsea_design.report.findings import definitions_markdown, findings_markdown, rig_markdown

    docs = Path(__file__).resolve().parents[1]
    doc = json.loads((docs / "findings.json").read_text(encoding="utf-8"))
    notes = (docs / "_partials" / "findings_notes.md").read_text(encoding="utf-8")
    studies = ", ".join(f"`{s['study']}`" for s in doc["studies"])
    out = ["# What it reproduces, and what it compares", "",
           f"The papers' numbers beside ours on the demo's studies ({studies}; rsea-design "
           f"{doc['toolkit_version']}), each with the verdict the report computes from the numbers "
           "and a stated tolerance. Written by `make findings` into `docs/findings.json`; nothing "
           "in this table is typed by hand. Each verdict says what was compared:", "",
           definitions_markdown(), "", findings_markdown(doc), "",
           "## The cRSEA bench against [TMECH12]'s printed figures", "",
           "The same table as on the [data page](data.md):", "", rig_markdown(doc), "", notes]
    return "\n".join(out)


PAGES = {"findings.md": findings_page, "reference/cli.md": cli_page, "reference/study-yaml.md": yaml_page,
         "reference/results.md": results_page}


def on_files(files, config):
    """Add the generated pages to the site."""
    for uri, make in PAGES.items():
        files.append(File.generated(config, uri, content=make()))
    return files

"""The documentation builds without warnings, and its generated references match the code."""

from __future__ import annotations

import ast
import html as html_lib
import importlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest
import yaml

from rsea_design.cli import main
from rsea_design.study.json_schema import smc_schema, study_schema

ROOT = Path(__file__).resolve().parents[1]


def test_docs_build_strict(tmp_path):
    # mkdocs --strict turns every warning (broken link, missing page, docstring reference that
    # does not resolve) into a failure; the reference pages are generated during the build
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                           str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True,
                          env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    cli = (tmp_path / "site" / "reference" / "cli" / "index.html").read_text()
    # every subcommand of the parser is on the generated CLI page
    from rsea_design.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    for name in sub.choices:
        assert f"rsea-design {name}" in cli, name
    yaml_ref = (tmp_path / "site" / "reference" / "study-yaml" / "index.html").read_text()
    assert "synthesis.q_filter" in yaml_ref and "smc.layers" in yaml_ref
    # no Sphinx role shows raw (":func:" before a name): each is a link, or the name as code
    # (the JSON Schema's code block shows the schema's text as it is)
    raw = []
    for page in (tmp_path / "site").rglob("*.html"):
        text = re.sub(r"<pre.*?</pre>", "", page.read_text(encoding="utf-8"), flags=re.S)
        raw += [f"{page.relative_to(tmp_path / 'site')}: {m.group(0)}" for m in ROLE.finditer(text)]
    assert raw == [], raw[:10]
    api = (tmp_path / "site" / "reference" / "api" / "index.html").read_text(encoding="utf-8")
    assert 'href="#rsea_design.identify.frf.sine_dwell_frf"' in api     # a role became a link
    # the tutorial page as a notebook shows it: the cells' printed output, tables and figures,
    # run at build time (docs/hooks/tutorial.py)
    tut = (tmp_path / "site" / "tutorial" / "index.html").read_text(encoding="utf-8")
    assert "margin 15.00 dB (target 15 dB)" in tut and "max_violation_db" in tut
    assert "Q(s) = (" in tut and "DesignWarning" in tut and "refused:" in tut
    assert 'src="../images/tutorial-bode.png"' in tut and str(ROOT) not in tut
    assert (tmp_path / "site" / "images" / "tutorial-bode.png").stat().st_size > 10_000
    # the guide pages show the report's figures
    for page, fig in (("identify", "fig_friction_law"), ("uncertainty", "fig_uncertainty_weight"),
                      ("synthesize", "fig_margin")):
        html = (tmp_path / "site" / "guide" / page / "index.html").read_text(encoding="utf-8")
        assert f'src="../images/{fig}.png"' in html, page
        assert (tmp_path / "site" / "guide" / "images" / f"{fig}.png").stat().st_size > 10_000

    _code_blocks_fit(tmp_path / "site")


#: measures each code block in the page: its text's width against the block's
_FIT_PROBE = """<script>window.addEventListener("load", function () {
  var over = [];
  document.querySelectorAll("pre > code").forEach(function (c) {
    if (c.scrollWidth > c.clientWidth + 1) over.push(c.textContent.slice(0, 60));
  });
  var p = document.createElement("pre"); p.id = "fit-probe";
  p.textContent = JSON.stringify(over); document.body.appendChild(p);
});</script>"""


def _code_blocks_fit(site: Path) -> None:
    """No code block is cut off (wider than its box) at 1280 and 800 px, in headless Chromium
    (skipped without it): long lines wrap inside the block (docs/stylesheets/extra.css)."""
    from rsea_design.report.browser import find_chromium

    binary = find_chromium()
    if binary is None:
        return
    for page in ("index.html", "guide/studies/index.html", "guide/synthesize/index.html",
                 "tutorial/index.html"):
        src = site / page
        probe = src.with_name("fit-probe.html")
        probe.write_text(src.read_text(encoding="utf-8").replace("</head>", _FIT_PROBE + "</head>"),
                         encoding="utf-8")
        for width in (1280, 800):
            out = subprocess.run([binary, "--headless", "--no-sandbox", "--disable-gpu",
                                  f"--window-size={width},900", "--virtual-time-budget=5000",
                                  f"--user-data-dir={site / '.chromium'}", "--dump-dom",
                                  probe.as_uri()], capture_output=True, text=True, timeout=120)
            m = re.search(r'<pre id="fit-probe">(.*?)</pre>', out.stdout, re.S)
            assert m, (page, width, out.stderr[-500:])
            assert json.loads(html_lib.unescape(m.group(1))) == [], (page, width)


#: a Sphinx role as it shows when nothing renders it
ROLE = re.compile(r":(?:func|class|meth|mod|data|attr|exc|obj):(?:<code>|`)")


def _api_objects() -> set[int]:
    """id() of every object the API page documents (``::: path`` and its listed members)."""
    lines = (ROOT / "docs" / "reference" / "api.md").read_text(encoding="utf-8").splitlines()
    found = set()
    for i, line in enumerate(lines):
        if not line.startswith("::: "):
            continue
        path = line[4:].strip()
        try:
            obj = importlib.import_module(path)
        except ImportError:
            mod, _, name = path.rpartition(".")
            obj = getattr(importlib.import_module(mod), name)
        found.add(id(obj))
        for opt in lines[i + 1:i + 4]:
            m = re.match(r"\s+members: \[(.*)\]", opt)
            if m:
                found |= {id(getattr(obj, n.strip())) for n in m.group(1).split(",")}
    return found


def _imported_names(code: str) -> list[tuple[str, str]]:
    """(module, name) of every ``from rsea_design... import name`` in ``code``."""
    return [(node.module, a.name) for node in ast.walk(ast.parse(code))
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("rsea_design")
            for a in node.names]


def test_api_reference_covers_what_the_readme_and_the_tutorial_use():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    (block,) = re.findall(r"```python\n(.*?)```", readme, re.S)
    tutorial = (ROOT / "docs" / "tutorial.py").read_text(encoding="utf-8")
    names = _imported_names(block) + _imported_names(tutorial)
    assert ("rsea_design.io", "read_log") in names and len(names) >= 10
    documented = _api_objects()
    missing = [f"{m}.{n}" for m, n in names
               if id(getattr(importlib.import_module(m), n)) not in documented]
    # and the classes whose methods they call (an Frf's to_frd, a result's plot and tables)
    from rsea_design.io import Frf
    from rsea_design.results import Result
    from rsea_design.synthesis import TorqueController
    from rsea_design.uncertainty.weight import UncertaintyWeight

    missing += [c.__name__ for c in (Frf, Result, TorqueController, UncertaintyWeight)
                if id(c) not in documented]
    assert missing == [], missing


@pytest.mark.parametrize("study", sorted((ROOT / "studies").glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_studies_validate_against_the_json_schema(study):
    jsonschema.validate(yaml.safe_load(study.read_text()), study_schema())


def test_schema_refuses_an_unknown_key():
    with pytest.raises(jsonschema.ValidationError, match="bandwith"):
        jsonschema.validate({"actuator": {"params": "kong2012_crsea", "bandwith": 1}}, study_schema())


def test_schema_command_prints_both_schemas(capsys):
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == study_schema()
    assert main(["schema", "smc"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == smc_schema()
    jsonschema.Draft202012Validator.check_schema(printed)

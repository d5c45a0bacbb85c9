"""The documentation builds without warnings, and its generated references match the code."""

from __future__ import annotations

import json
import os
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

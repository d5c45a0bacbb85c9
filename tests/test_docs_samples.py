"""The your-actuator guide's sample files: each passes `validate`, the lab sample imports with
the mapping template that `init` writes, and every snippet the page includes exists."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rsea_design.io.importers import import_file
from rsea_design.io.validate import validate_table
from rsea_design.io import read_log, write_log
from rsea_design.resources import data_file

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "guide" / "your-actuator.md"
SAMPLES = sorted(p for p in (ROOT / "docs" / "samples").glob("*.csv") if not p.name.startswith("lab_"))


def test_the_page_includes_existing_files_and_is_linked_from_the_readme():
    refs = re.findall(r'--8<-- "([^":]+)', PAGE.read_text())
    assert len(refs) >= 7
    for ref in refs:
        assert (ROOT / ref).is_file(), ref
    assert "docs/guide/your-actuator.md" in (ROOT / "README.md").read_text()
    assert "guide/your-actuator.md" in (ROOT / "mkdocs.yml").read_text()


@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: p.name)
def test_each_sample_log_passes_validate(path):
    assert not validate_table(path).problems, validate_table(path).problems


def test_the_lab_sample_imports_with_the_init_template(tmp_path):
    log = import_file("csv", ROOT / "docs" / "samples" / "lab_friction.csv",
                      mapping=data_file("templates", "import_mapping.yaml"))
    assert list(log.columns) == ["t", "tau_m", "theta_m"]
    out = write_log(tmp_path / "friction.csv", log)
    assert not validate_table(out).problems
    # the lab sample is docs/samples/friction.csv in ms, mN m and sign-flipped 4096-count
    # encoder counts (the RSEA bench's resolution): the import gives that log back
    ref = read_log(ROOT / "docs" / "samples" / "friction.csv")
    for col in ("t", "tau_m", "theta_m"):
        assert log[col] == pytest.approx(ref[col], rel=1e-6, abs=1e-9), col

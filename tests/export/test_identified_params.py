"""`rsea-design export DIR` on a study whose SMC used identified parameters.

The study writes them to ``DIR/params_identified.yaml`` and names them
``<set>+identified`` in the SMC result; exporting the folder again (as the README's
``export RESULTS`` says) must read that file instead of failing on an unknown set name.
"""

from __future__ import annotations

import json
import re
from types import SimpleNamespace

import pytest

from rsea_design.cli import main
from rsea_design.export.examples import paper_smc_results
from rsea_design.params import load_params
from rsea_design.study.stages import _params_yaml, identified_params

# a1 value of the fake identification: 2.5 N m, not the paper's (source: this test),
# so the header shows which parameter set was read (printed with 7 significant digits).
A1_IDENTIFIED_NM = 2.5


def _study_dir(tmp_path, with_yaml: bool):
    base = load_params("bae2011_rsea")
    fit = SimpleNamespace(a1_Nm=A1_IDENTIFIED_NM, a2_Nm=base.friction_a2_Nm,
                          a3_Nm_s_per_rad=base.friction_a3_Nm_s_per_rad,
                          IE_kg_m2=base.inertia_kg_m2, source="friction.csv", method="regression")
    ident = identified_params(base, fit, "test-study")
    doc = paper_smc_results()
    doc["stages"]["smc"]["result"]["params"] = ident.name  # "bae2011_rsea+identified"
    (tmp_path / "results.json").write_text(json.dumps(doc), encoding="utf-8")
    if with_yaml:
        (tmp_path / "params_identified.yaml").write_text(_params_yaml(ident), encoding="utf-8")
    return tmp_path


def test_export_folder_reads_params_identified_yaml(tmp_path, capsys):
    d = _study_dir(tmp_path, with_yaml=True)
    assert main(["export", str(d), "--header", str(d / "g.h")]) == 0
    text = (d / "g.h").read_text(encoding="utf-8")
    m = re.search(r"#define RSEA_FRICTION_A1 ([0-9.eE+-]+)f?", text)
    assert m is not None
    # the identified a1 (2.5 N m), not the paper's a1 of bae2011_rsea
    assert float(m.group(1)) == pytest.approx(A1_IDENTIFIED_NM, rel=1e-6)
    assert load_params("bae2011_rsea").friction_a1_Nm != pytest.approx(A1_IDENTIFIED_NM)


def test_export_folder_without_the_yaml_is_one_clear_error(tmp_path, capsys):
    d = _study_dir(tmp_path, with_yaml=False)
    assert main(["export", str(d), "--header", str(d / "g.h")]) == 2
    err = capsys.readouterr().err
    assert "bae2011_rsea+identified" in err and "Traceback" not in err
    assert not (d / "g.h").exists()

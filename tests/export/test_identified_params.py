"""`rsea-design export DIR` on a study whose SMC used identified parameters.

The SMC result carries the parameter set it used (its content: here identified values)
and the model vector of its law, so the export needs no file beside results.json and no
set name: the folder can move, and the export runs from any working directory.
"""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
from types import SimpleNamespace

import pytest

from rsea_design.cli import main
from rsea_design.export.examples import paper_smc_design_result, paper_results, results_doc
from rsea_design.params import load_params
from rsea_design.study.stages import identified_params

# a1 value of the fake identification: 2.5 N m, not the paper's (source: this test),
# so the header shows which parameter set was read (printed with 7 significant digits).
A1_IDENTIFIED_NM = 2.5


def _study_dir(tmp_path):
    base = load_params("bae2011_rsea")
    fit = SimpleNamespace(a1_Nm=A1_IDENTIFIED_NM, a2_Nm=base.friction_a2_Nm,
                          a3_Nm_s_per_rad=base.friction_a3_Nm_s_per_rad,
                          IE_kg_m2=base.inertia_kg_m2, source="friction.csv", method="regression")
    ident = identified_params(base, fit, "test-study")
    sd = paper_smc_design_result()
    sd = dataclasses.replace(sd, param_set=ident, params=ident.name,
                             model=(ident.friction_a1_Nm, *sd.model[1:]))
    d = tmp_path / "study_out"
    d.mkdir()
    (d / "results.json").write_text(json.dumps(results_doc("s", "h", actuator=base, smc=sd)),
                                    encoding="utf-8")
    return d


def _a1(text):
    m = re.search(r"#define RSEA_FRICTION_A1 ([0-9.eE+-]+)f?", text)
    assert m is not None
    return float(m.group(1))


def test_export_reads_the_identified_set_from_the_result(tmp_path, capsys):
    d = _study_dir(tmp_path)
    assert main(["export", str(d), "--header", str(d / "g.h")]) == 0
    # the identified a1 (2.5 N m), not the paper's a1 of bae2011_rsea
    assert _a1((d / "g.h").read_text(encoding="utf-8")) == pytest.approx(A1_IDENTIFIED_NM, rel=1e-6)
    assert load_params("bae2011_rsea").friction_a1_Nm != pytest.approx(A1_IDENTIFIED_NM)
    assert not (d / "params_identified.yaml").exists()


@pytest.mark.parametrize("controller", ["smc", "torque_loop"])
def test_export_of_a_moved_results_folder_from_another_cwd(tmp_path, monkeypatch, controller):
    """results.json moved to another folder and exported from a third working directory."""
    if controller == "smc":
        src = _study_dir(tmp_path)
    else:
        src = tmp_path / "study_out"
        src.mkdir()
        (src / "results.json").write_text(json.dumps(paper_results(kp=2.0)), encoding="utf-8")
    moved = tmp_path / "elsewhere" / "deep"
    moved.parent.mkdir()
    shutil.move(str(src), str(moved))
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    # issue 26: every file into one folder, the results' folder unless --out names another
    # (a relative --header is a name in that folder, not in the working directory)
    assert main(["export", str(moved / "results.json"), "--header", "g.h"]) == 0
    assert (moved / "g.h").is_file() and not (cwd / "g.h").exists()
    assert main(["export", str(moved / "results.json"), "--header", "g.h", "--out", "."]) == 0
    text = (cwd / "g.h").read_text(encoding="utf-8")
    if controller == "smc":
        assert _a1(text) == pytest.approx(A1_IDENTIFIED_NM, rel=1e-6)
    else:
        assert "RSEA_Q_NUM_SECTIONS 1" in text

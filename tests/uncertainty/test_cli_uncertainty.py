"""``rsea-design uncertainty``: the contract keys, nominals, files, and errors (exit 2, one line)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rsea_design.cli import main
from rsea_design.io import Frf, write_frf
from rsea_design.uncertainty import load_weight
from rsea_design.uncertainty.synthetic import tmech12_closed_loop_frfs

CONTRACT = ("num", "den", "order", "max_violation_db", "mean_excess_db", "max_excess_db", "w",
            "envelope")


@pytest.fixture()
def frf_files(tmp_path):
    paths = []
    for i, f in enumerate(tmech12_closed_loop_frfs(np.logspace(0, np.log10(500), 25))[:3]):
        p = tmp_path / f"g{i}.csv"
        write_frf(p, f)
        paths.append(str(p))
    return paths


def test_json_has_the_contract_keys(frf_files, capsys, tmp_path):
    out = tmp_path / "W.json"
    assert main(["uncertainty", *frf_files, "--order", "2", "--json", "--out", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in CONTRACT:
        assert key in data
    assert data["order"] == 2 and len(data["den"]) == 3
    assert data["max_violation_db"] <= 0
    assert len(data["w"]) == len(data["envelope"]) == 25
    # what synthesize --uncertainty reads
    W = load_weight(out)
    assert list(W.num) == data["num"]


def test_nominal_mean_and_files(frf_files, capsys, tmp_path):
    assert main(["uncertainty", *frf_files, "--nominal", "mean", "--order", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["nominal"] == "mean of the experiments"
    tf = tmp_path / "nom.json"
    tf.write_text('{"num": [1.0], "den": [0.001, 1.0]}')
    assert main(["uncertainty", *frf_files, "--nominal", str(tf), "--order", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["nominal"].startswith("transfer function")
    assert main(["uncertainty", *frf_files[:2], "--nominal", frf_files[2], "--order", "1",
                 "--margin-db", "3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["nominal"].startswith("measured FRF") and data["max_violation_db"] <= -3 + 1e-12


def test_summary_and_auto(frf_files, capsys):
    assert main(["uncertainty", *frf_files]) == 0
    out = capsys.readouterr().out
    assert "W(s) of order" in out and "order  mean excess" in out


@pytest.mark.parametrize("args, match", [
    (["--order", "9"], "order: found 9"),
    (["--order", "x"], "--order: found 'x'"),
    (["--nominal", "nope.json"], "neither 1, 'mean', a number nor an existing file"),
    (["--margin-db", "-2"], "margin_db: found -2.0"),
])
def test_errors_exit_2_with_one_line(frf_files, capsys, args, match):
    assert main(["uncertainty", *frf_files, *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("rsea-design uncertainty: error:")
    assert match in err


def test_unsorted_frequencies_in_a_file(tmp_path, capsys):
    p = tmp_path / "bad.csv"
    p.write_text("w,re,im\n1,1.0,0\n3,1.1,0\n2,1.2,0\n")
    good = tmp_path / "good.csv"
    write_frf(good, Frf(np.array([1.0, 2.0, 3.0]), np.array([1.01, 1.1, 1.3 + 0j])))
    assert main(["uncertainty", str(good), str(p), "--order", "1"]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and ("increasing" in err or "sorted" in err)


def test_help_lists_the_flags(capsys):
    with pytest.raises(SystemExit):
        main(["uncertainty", "--help"])
    out = capsys.readouterr().out
    for flag in ("--nominal", "--order", "--margin-db", "--json", "num", "max_violation_db"):
        assert flag in out

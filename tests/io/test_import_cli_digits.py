"""`rsea-design import --digits`: a precision that breaks the time column is refused."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rsea_design.cli import main
from rsea_design.io import read_log

GAIT = Path(__file__).resolve().parents[2] / "data/real/gait/gaitprint/healthy_young.csv"
pytestmark = pytest.mark.skipif(not GAIT.is_file(), reason="data/real not present")


@pytest.mark.parametrize("digits, match", [
    (0, r"--digits: found 0, expected 1 to 17"),
    # GaitPrint at 200 Hz: t = 1.000 and 1.005 s are both "1" with 3 digits; 5 digits keep
    # every t up to 49.995 s distinct (closed form: 49.995 needs 5 significant digits)
    (3, r"--digits 3: column 't' would not stay strictly increasing .*expected --digits 5"),
])
def test_too_few_digits_is_refused_and_nothing_written(tmp_path, capsys, digits, match):
    out = tmp_path / "g.csv"
    assert main(["import", "gaitprint", str(GAIT), "--out", str(out), "--digits", str(digits)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert re.search(match, err)
    assert not out.exists()


def test_enough_digits_write_a_valid_log(tmp_path):
    out = tmp_path / "g.csv"
    assert main(["import", "gaitprint", str(GAIT), "--out", str(out), "--digits", "5"]) == 0
    t = read_log(out)["t"]
    assert t.size == 10000 and (t[1:] > t[:-1]).all()

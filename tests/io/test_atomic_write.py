"""atomic_write: an output path that cannot be written is a user error (one line, exit 2)."""

from __future__ import annotations

from pathlib import Path

import pytest

from rsea_design.cli import main
from rsea_design.errors import OutputError, RseaError
from rsea_design.io import atomic_write

GAIT = Path(__file__).resolve().parents[2] / "data/real/gait/gaitprint/healthy_young.csv"


def test_writes_whole_file_and_creates_parents(tmp_path):
    p = atomic_write(tmp_path / "a" / "b.txt", "x\n")
    assert p.read_bytes() == b"x\n"
    assert [q.name for q in p.parent.iterdir()] == ["b.txt"]  # no temporary left


def test_file_in_place_of_the_folder_is_an_output_error(tmp_path):
    (tmp_path / "f").write_text("not a folder", encoding="utf-8")
    with pytest.raises(OutputError, match=r"f[/\\]out\.csv: cannot write"):
        atomic_write(tmp_path / "f" / "out.csv", "x")


def test_directory_at_the_path_is_an_output_error_and_leaves_no_temporary(tmp_path):
    (tmp_path / "out.csv").mkdir()
    with pytest.raises(OutputError, match=r"out\.csv: cannot write .*writable file path"):
        atomic_write(tmp_path / "out.csv", "x")
    assert sorted(q.name for q in tmp_path.iterdir()) == ["out.csv"]


def test_output_error_is_still_an_oserror_and_a_rsea_error():
    err = OutputError("p: cannot write")
    assert isinstance(err, OSError) and isinstance(err, RseaError)


@pytest.mark.skipif(not GAIT.is_file(), reason="data/real not present")
def test_cli_unwritable_out_is_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "f").write_text("", encoding="utf-8")
    rc = main(["import", "gaitprint", str(GAIT),
               "--out", str(tmp_path / "f" / "g.csv")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "cannot write" in err and "Traceback" not in err

"""`rsea-design bench`: writes logs, --check verifies byte-identity and catches a modified file."""

from pathlib import Path

import pytest

from rsea_design.cli import main

LOGS = Path(__file__).resolve().parents[2] / "data" / "logs"


def test_bench_write_then_check_then_tamper(tmp_path, capsys):
    assert main(["bench", "spring", "--out", str(tmp_path)]) == 0
    f = tmp_path / "spring.csv"
    assert f.exists()
    assert main(["bench", "spring", "--out", str(tmp_path), "--check"]) == 0
    text = f.read_text().splitlines()
    text[-1] = text[-1][:-1] + ("1" if text[-1][-1] != "1" else "2")
    f.write_text("\n".join(text) + "\n")
    capsys.readouterr()
    assert main(["bench", "spring", "--out", str(tmp_path), "--check"]) == 2
    err = capsys.readouterr().err
    assert "spring.csv: differs" in err


def test_bench_check_reports_missing_file(tmp_path, capsys):
    assert main(["bench", "inertia", "--out", str(tmp_path), "--check"]) == 2
    assert "inertia.csv: missing" in capsys.readouterr().err


def test_shipped_logs_are_current(capsys):
    # the shipped spring, inertia and friction logs are what the bench makes from seed 0
    for exp in ("spring", "inertia", "friction"):
        assert main(["bench", exp, "--out", str(LOGS), "--check"]) == 0, exp


def test_bench_help_lists_experiments(capsys):
    try:
        main(["bench", "--help"])
    except SystemExit as e:
        assert e.code == 0
    out = capsys.readouterr().out
    assert "closed_loop_frf" in out and "--check" in out and "--seed" in out


@pytest.mark.slow
def test_all_shipped_logs_are_current():
    # what `make demo` runs: every shipped log regenerates byte for byte from seed 0
    assert main(["bench", "all", "--out", str(LOGS), "--check"]) == 0

"""`rsea-design bench`: writes logs, --check passes a fresh log and names a missing one
(tests/bench/test_check.py: the numeric comparison and the shipped logs)."""

from rsea_design.cli import main


def test_bench_write_then_check(tmp_path, capsys):
    # a change of the last written digit of one cell (one unit in the 7th significant digit) is
    # within the tolerance; tests/bench/test_check.py changes cells beyond it
    assert main(["bench", "spring", "--out", str(tmp_path)]) == 0
    f = tmp_path / "spring.csv"
    assert f.exists()
    assert main(["bench", "spring", "--out", str(tmp_path), "--check"]) == 0
    text = f.read_text().splitlines()
    d = int(text[-1][-1])
    text[-1] = text[-1][:-1] + str(d + 1 if d < 9 else d - 1)
    f.write_text("\n".join(text) + "\n")
    capsys.readouterr()
    assert main(["bench", "spring", "--out", str(tmp_path), "--check"]) == 0
    assert "largest difference" in capsys.readouterr().err


def test_bench_check_reports_missing_file(tmp_path, capsys):
    assert main(["bench", "inertia", "--out", str(tmp_path), "--check"]) == 2
    assert "inertia.csv: missing" in capsys.readouterr().err


def test_bench_help_lists_experiments(capsys):
    try:
        main(["bench", "--help"])
    except SystemExit as e:
        assert e.code == 0
    out = capsys.readouterr().out
    assert "closed_loop_frf" in out and "--check" in out and "--seed" in out

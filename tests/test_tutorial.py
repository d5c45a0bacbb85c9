"""docs/tutorial.py (logs -> FRFs -> W -> Q -> Bode -> header) runs as a user would run it."""

from __future__ import annotations

import runpy
from pathlib import Path

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial.py"


def test_tutorial_runs_in_a_fresh_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    ns = runpy.run_path(str(TUTORIAL), run_name="__main__")
    out = capsys.readouterr().out
    # the cells' results: W from the FRDs, a Q meeting the 15 dB margin (verified on a 10x grid)
    assert ns["W"].order == 2 and ns["W"].max_violation_db <= 1e-6
    # (the exchange rounds stop at a relative excess of 1e-4 in |W Q|, i.e. 0.00087 dB)
    assert ns["tc"].margin_db >= 15.0 - 1e-3
    assert ns["Qz"].dt == 1e-3 and ns["loop"].input_labels == ["tau_d", "tau_h"]
    # the refusal is shown (paper's PID, ideal worm, 1 kHz), then the study route exports
    assert "refused: discrete closed loop unstable at nominal plant (worm mu = 0" in out
    assert (tmp_path / "tutorial-bode.png").stat().st_size > 10_000
    assert (tmp_path / "out" / "rsea_gains.h").is_file()
    assert not (tmp_path / "rsea_gains.h").exists()
    # the header holds the design's gains (K_P = 5 of [TMECH12])
    assert "#define RSEA_PID_KP" in out and "5" in out.split("#define RSEA_PID_KP")[1].splitlines()[0]


def test_tutorial_page_presents_the_script():
    page = (TUTORIAL.parent / "tutorial.md").read_text()
    assert '--8<-- "docs/tutorial.py"' in page

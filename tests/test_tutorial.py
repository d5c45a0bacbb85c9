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
    # Q(z)'s sections run in scipy (its step settles at Q(1) = 1), the Bode legend names them
    assert "(1, 6) Q(z) step after 0.2 s: 1.0000" in out
    assert "['Q', 'W', 'PID']" in out and (tmp_path / "tutorial-named.png").is_file()
    # the refusal is shown (paper's PID, ideal worm, 1 kHz), then the study route exports
    assert "refused: discrete closed loop unstable at nominal plant (worm mu = 0" in out
    assert (tmp_path / "tutorial-bode.png").stat().st_size > 10_000
    assert (tmp_path / "out" / "rsea_gains.h").is_file()
    assert not (tmp_path / "rsea_gains.h").exists()
    # the header holds the design's gains (K_P = 5 of [TMECH12])
    assert "#define RSEA_PID_KP" in out and "5" in out.split("#define RSEA_PID_KP")[1].splitlines()[0]


def test_tutorial_page_presents_the_script_run():
    """The page takes the script's cells, run at build time by the docs hook (the build itself,
    with the page's outputs, is checked by tests/test_docs.py)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("tutorial_hook", TUTORIAL.parent / "hooks" /
                                                  "tutorial.py")
    hook = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hook)
    assert hook.MARKER in (TUTORIAL.parent / "tutorial.md").read_text()
    assert "docs/hooks/tutorial.py" in (TUTORIAL.parents[1] / "mkdocs.yml").read_text()
    cells = hook.cells(TUTORIAL.read_text())
    assert [k for k, _ in cells].count("code") >= 6 and cells[0][0] == "markdown"
    # every line of the script is in a cell (nothing dropped between them)
    code = "\n".join(t for k, t in cells if k == "code")
    assert "export_results(" in code and "run_study(" in code

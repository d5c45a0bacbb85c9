"""`rsea-design synthesize` text output without --frf: no 'inf dB' pointwise margin."""

from __future__ import annotations

import json

from rsea_design.cli import main


def test_paper_q_without_frfs_says_no_frfs(tmp_path, capsys):
    # W(s) = 0.05 (s/10 + 1)/(s/1000 + 1): -26 dB at DC rising to 0 dB; only the format matters
    w = tmp_path / "W.json"
    w.write_text(json.dumps({"num": [0.005, 0.05], "den": [0.001, 1.0]}), encoding="utf-8")
    assert main(["synthesize", "--uncertainty", str(w), "--paper-q"]) == 0
    out = capsys.readouterr().out
    assert "FRFs pointwise: no FRFs given" in out
    assert "inf dB" not in out

"""End to end: the shipped studies, run as a user runs them (slow)."""

import json
import shutil
from pathlib import Path

import pytest

from rsea_design.cli import main
from rsea_design.study.runner import load_results

ROOT = Path(__file__).resolve().parents[2]


def _numbers(obj, out):
    if isinstance(obj, bool):
        return out
    if isinstance(obj, (int, float)):
        out.add(obj)
    elif isinstance(obj, dict):
        for v in obj.values():
            _numbers(v, out)
    elif isinstance(obj, list):
        for v in obj:
            _numbers(v, out)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("study", ["kong2012_crsea", "bae2011_rsea_smc"])
def test_shipped_study_runs_and_rebuilds(tmp_path, study, capsys):
    out = tmp_path / "out"
    code = main(["run", str(ROOT / "studies" / f"{study}.yaml"), "--out", str(out), "--quiet",
                 "--json"])
    printed = capsys.readouterr()
    if code != 0:
        # the one allowed failure: the export refuses the design; then results.json and the
        # report are still written, the refusal is shown in the report and no header exists
        assert code == 2 and "export refused the design, no header written" in printed.err, printed.err
        assert "refused" in (out / "report.html").read_text()
        assert not list(out.glob("*.h"))
        doc, results = load_results(out)
        assert "synthesis" in results or "smc" in results
        info = {"ran": [n for n in results if n != "export"], "cached": [], "exported": []}
    else:
        info = json.loads(printed.out)
    assert info["cached"] == [] and info["ran"]
    doc, results = load_results(out)
    if study == "kong2012_crsea":
        # identify -> model -> verify: the worm friction identified from the open-loop inertia
        # (bench truth mu = 0.2, data/logs/README.md; within 0.01) is the plant the discrete
        # check, the Monte Carlo and the export use; the paper's PID then exports (its ideal-worm
        # instability, |z| = 1.136, is a note), and every Monte Carlo sample is stable (issue 5)
        assert code == 0, printed.err
        mu = results["plant"].worm_friction_mu
        # the bench's true worm friction (default_rig('crsea'): the ideal worm), identified
        from rsea_design.bench import default_rig

        assert results["plant"].identified
        assert mu == pytest.approx(default_rig("crsea").worm_mu_true, abs=0.01)
        assert results["discrete_check"].nominal_mu == mu and results["discrete_check"].all_stable
        # the Monte Carlo on the ideal worm: 195/200 stable as measured (an I_E over-estimated
        # by more than about 10 % over-cancels the inertia: docs findings notes), a DesignWarning
        assert results["analysis"].ranges["mu"][0] == mu
        assert results["analysis"].fraction_stable == pytest.approx(0.975, abs=1e-12)
        chk = results["export"].check
        # [TMECH12]'s PID on the 4 kHz nominal bench: stable with the ideal worm, so the export
        # carries no ideal-worm note (issue 16)
        assert chk.plant_worm_mu == mu and chk.max_pole_modulus < 1 and chk.ideal_worm_stable
        assert "this design is unstable" not in (out / "report.html").read_text()
    assert doc["provenance"]["inputs"] and doc["provenance"]["config_hash"]
    assert set(info["ran"]) <= set(results)
    html = (out / "report.html").read_text()
    figs = sorted((out / "figures").glob("*.png"))
    assert figs and len(figs) == len(list((out / "figures").glob("*.svg")))
    assert html.count("<img ") == len(figs)
    for f in info["exported"]:
        assert Path(f).is_file() and Path(f).name in html
    # every number in the report's tables is a number of results.json (as shown, 4 significant
    # digits) or one of the papers' values; differences (%) are computed from the two
    import re

    from rsea_design.report.html import fmt
    from rsea_design.report.paper_values import PAPER_VALUES

    known = {fmt(v) for v in _numbers(json.loads((out / "results.json").read_text()), set())}
    known |= {fmt(float(v)) for v in _numbers(json.loads((out / "results.json").read_text()), set())}
    known |= {fmt(p.value) for p in PAPER_VALUES}
    cells = re.findall(r'<td class="num">(.*?)</td>', html, flags=re.S)
    assert cells
    for cell in cells:
        text = re.sub(r"^(at least|about|below)\s+", "", cell.strip())
        if not text or text.endswith(" %") or not re.match(r"^[\[\-0-9]", text):
            continue
        for part in [p for p in text.strip("[]").split(", ") if re.fullmatch(r"-?[0-9.]+(e[-+][0-9]+)?", p)]:
            assert part in known or part in ("inf", "-inf", "NaN"), (study, part)
    # a second run is all cache; the report is rebuilt from results.json alone
    from rsea_design.study.runner import run_study

    if code == 0:
        again = run_study(ROOT / "studies" / f"{study}.yaml", out, quiet=True)
        assert again.ran == [] and again.cached == info["ran"]
    shutil.rmtree(out / "figures")
    (out / "report.html").unlink()
    assert main(["report", str(out)]) == 0
    assert (out / "report.html").read_text() == html

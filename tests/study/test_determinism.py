"""Two identical runs of each shipped study give identical results.json apart from the
stages' ``timings``, and identical cache keys (issue 12). Slow: each study runs twice."""

import json
from pathlib import Path

import pytest

from rsea_design.study.runner import run_study

STUDIES = sorted((Path(__file__).resolve().parents[2] / "studies").glob("*.yaml"))


def _strip(doc):
    doc = json.loads(json.dumps(doc))
    for rec in doc["stages"].values():
        if isinstance(rec, dict):
            rec.pop("timings", None)
    return doc


@pytest.mark.slow
@pytest.mark.parametrize("study", STUDIES, ids=[p.stem for p in STUDIES])
def test_shipped_study_runs_are_identical_apart_from_timings(tmp_path, study):
    docs, keys = [], []
    for i in (1, 2):
        out = tmp_path / f"out{i}"
        run_study(study, out, quiet=True)
        docs.append(json.loads((out / "results.json").read_text(encoding="utf-8")))
        keys.append(sorted(p.name for p in (out / ".cache").glob("*.json")))
    assert keys[0] == keys[1]
    assert _strip(docs[0]) == _strip(docs[1])
